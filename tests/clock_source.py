"""
Child process of tests/test_sim_time.py: the simulator's /clock.

Usage: clock_source.py START PERIOD. Publishes rosgraph_msgs/Clock every PERIOD [s] at real
rate, START [s] since the epoch at its start; prints 'ready' once it publishes. A process of
its own, so that the test can run it at the priority of the hardware the sim plant stands
for: a clock that stalls with the test process would jump, and every node would see it jump
at a different moment.
"""
import sys
import time

from needle_common.conversions import sec_to_stamp
import rclpy
from rosgraph_msgs.msg import Clock


def main():
    start, period = float(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node('clock_source')
    pub = node.create_publisher(Clock, '/clock', 1)
    t0 = due = time.monotonic()
    print('ready', flush=True)
    while True:
        pub.publish(Clock(clock=sec_to_stamp(start + time.monotonic() - t0)))
        due += period
        time.sleep(max(0.0, due - time.monotonic()))


if __name__ == '__main__':
    main()
