"""A custom message published by one process reaches a subscriber in another (DDS, loopback)."""
import subprocess
import sys
import time

from needle_experiments.node_processes import ros_env, wait_for
from needle_steering_msgs.msg import TipState

PUBLISHER = r"""
import sys, time, rclpy
from needle_steering_msgs.msg import TipState
rclpy.init()
node = rclpy.create_node('cross_process_publisher')
pub = node.create_publisher(TipState, '/test/tip_state', 10)
end = time.monotonic() + 20
while pub.get_subscription_count() == 0 and time.monotonic() < end:
    time.sleep(0.05)
if pub.get_subscription_count() == 0:
    sys.exit('no subscriber matched')
for i in range(5):
    msg = TipState(insertion_depth=0.001 * i, theta=-1.5 * i, curvature=7.8125, valid=True)
    msg.covariance[7] = 1e-6 * i
    msg.pose.position.z = 0.085
    pub.publish(msg)
    time.sleep(0.05)
time.sleep(0.5)
node.destroy_node(); rclpy.shutdown()
"""


def test_tip_state_crosses_processes(test_node, domain_id):
    got = []
    test_node.node.create_subscription(TipState, '/test/tip_state', got.append, 10)
    proc = subprocess.Popen([sys.executable, '-c', PUBLISHER], env=ros_env(domain_id),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        wait_for(lambda: len(got) >= 5, timeout=25, what='5 TipState messages')
    finally:
        out = proc.communicate(timeout=10)[0].decode()
    assert proc.returncode == 0, out
    assert [m.insertion_depth for m in got] == [0.001 * i for i in range(5)]
    assert got[3].theta == -4.5 and got[3].covariance[7] == 3e-6 and got[3].valid
    assert got[0].pose.position.z == 0.085


def test_other_domain_does_not_receive(test_node, domain_id):
    """The domain isolation the tests rely on: a publisher on another domain is not seen."""
    got = []
    test_node.node.create_subscription(TipState, '/test/tip_state', got.append, 10)
    proc = subprocess.Popen([sys.executable, '-c', PUBLISHER], env=ros_env(domain_id + 1),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    out = proc.communicate(timeout=40)[0].decode()
    time.sleep(0.2)
    assert 'no subscriber matched' in out and got == []
