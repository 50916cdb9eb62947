"""
An rclpy node in its own context and DDS domain, spun by a background thread.

For programs that are not nodes of the graph but talk to it: the experiment
runner and the tests. In the graph's namespace, the relative names resolve as
the graph's nodes resolve them.
"""
import threading
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter


def wait_future(future, timeout, what, period=0.02):
    """Return ``future``'s result once done; TimeoutError naming ``what`` after ``timeout`` s."""
    end = time.monotonic() + timeout
    while not future.done():
        if time.monotonic() > end:
            raise TimeoutError(f'no {what} within {timeout} s')
        time.sleep(period)
    return future.result()


class BackgroundNode:
    """
    ``self.node`` spins in a daemon thread until :meth:`close`.

    With ``use_sim_time`` its clock follows /clock.
    """

    def __init__(self, name, domain_id, namespace='/', use_sim_time=False):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(
            name, context=self.context, namespace=namespace,
            parameter_overrides=[Parameter('use_sim_time', value=use_sim_time)])
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:   # the context closed while waiting
                break

    def in_spin_thread(self, fn, *args, timeout=5.0):
        """
        Run ``fn(*args)`` in the spinning thread; return its result.

        rclpy's clients are not thread-safe: a reply the spinning thread takes while
        another thread is still registering its request (``ActionClient.send_goal_async``
        between its dictionary and ``add_future``) raises there or is lost.
        """
        return wait_future(self.executor.create_task(fn, *args), timeout,
                           f'run of {fn!r} by the spinning thread', period=0.001)

    def close(self):
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(2)
