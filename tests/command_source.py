"""
Child process of tests/test_driver_node.py: a commander the test can kill.

Usage: command_source.py U1 U2. Publishes NeedleCommand(U1 [m/s], U2 [rad/s]) at
100 Hz once the driver subscribes; prints 'ready', then the wall time of each
command after its publish, so the last line printed is a command sent.
"""
import sys
import time

from needle_common import topics
from needle_common.conversions import sec_to_stamp
from needle_common.qos import STREAM
from needle_steering_msgs.msg import NeedleCommand
import rclpy


def main():
    u1, u2 = float(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node('command_source')
    pub = node.create_publisher(NeedleCommand, topics.NEEDLE_COMMAND, STREAM)
    while pub.get_subscription_count() == 0:
        time.sleep(0.01)
    print('ready', flush=True)
    due = time.monotonic()
    while True:
        msg = NeedleCommand(u1=u1, u2=u2)
        msg.header.stamp = sec_to_stamp(time.time())
        pub.publish(msg)
        print(repr(time.time()), flush=True)
        due += 0.01
        time.sleep(max(0.0, due - time.monotonic()))


if __name__ == '__main__':
    main()
