"""
CPU of an rclpy executor whose one task awaits a Future for 3 s, with nothing else to do.

``python docs/snippets/await_cpu.py events`` (rclpy's EventsExecutor) or ``single``
(SingleThreadedExecutor), in the project's environment (``source ros2_ws/env.sh``).
Why the controller's Steer action has an executor of its own (docs/figures.md).
"""
import sys
import threading
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.task import Future


def main():
    rclpy.init()
    node = rclpy.create_node('await_cpu')
    kind = sys.argv[1] if len(sys.argv) > 1 else 'events'
    executor = EventsExecutor() if kind == 'events' else SingleThreadedExecutor()
    executor.add_node(node)
    future, resumed, set_at = Future(), [], []

    async def waiter():
        await future
        resumed.append(time.monotonic())

    def setter():
        time.sleep(3.0)
        set_at.append(time.monotonic())
        future.set_result(True)

    executor.create_task(waiter)
    threading.Thread(target=setter, daemon=True).start()
    cpu0, t0 = time.process_time(), time.monotonic()
    while time.monotonic() - t0 < 4.0:
        executor.spin_once(timeout_sec=0.1)
    cpu = (time.process_time() - cpu0) / (time.monotonic() - t0)
    after = f'{(resumed[0] - set_at[0]) * 1e3:.2f} ms after the result' if resumed else 'never'
    print(f'{kind}: {cpu * 100:.1f} % of a core; the task resumed {after}')
    node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main()
