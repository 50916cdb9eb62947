"""
Start graph nodes as separate processes, ros2-run style, and stop them cleanly.

Each node runs as ``ros2 run PKG EXE`` where ros2cli exists (a real Jazzy
install), else as the installed executable ``lib/PKG/EXE`` that the ament
index names (where ``ros2 run`` looks), with loopback DDS discovery and the
caller's ``ROS_DOMAIN_ID`` and one BLAS thread (:data:`ONE_BLAS_THREAD`);
parameter files are passed in the order given, as
ROS merges them, and a namespace other than the root as ``-r __ns:=NS``, as
ROS starts a node in a namespace. Nothing is found through the checkout. No
rclpy import: tests and the experiment runner share it.
"""

import os
import shutil
import signal
import subprocess
import time

from .profiles import executable


#: The nodes' linear algebra runs on the calling thread only. Their matrices are 3x3 to
#: 15x15, too small to gain from BLAS worker threads; and a BLAS call waits for its workers
#: spinning: with the process at SCHED_FIFO on one core (``scheduling.own_core``) a worker
#: of the same priority never runs, and the process hangs for good. OpenBLAS (numpy's and
#: scipy's wheels) reads the first, an OpenMP build the second, before it starts its threads.
ONE_BLAS_THREAD = {'OPENBLAS_NUM_THREADS': '1', 'OMP_NUM_THREADS': '1'}


def ros_env(domain_id: int, base=None) -> dict:
    """Environment for a node process: its domain, LOCALHOST discovery, one BLAS thread."""
    env = dict(os.environ if base is None else base)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.update(ONE_BLAS_THREAD)
    env.setdefault('PYTHONUNBUFFERED', '1')
    return env


def command(package, name, params=None, args=(), namespace='/') -> list:
    """Build the command line of node ``package``/``name``: files ``params``, ``namespace``."""
    files = (
        []
        if params is None
        else [params] if isinstance(params, (str, os.PathLike)) else list(params)
    )
    rules = [a for f in files for a in ('--params-file', str(f))]
    if namespace.strip('/'):
        rules += ['-r', f"__ns:=/{namespace.strip('/')}"]
    ros_args = ['--ros-args', *rules] if rules else []
    if shutil.which('ros2'):
        return ['ros2', 'run', package, name, *args, *ros_args]
    return [str(executable(package, name)), *args, *ros_args]


#: ``log_path`` that leaves the node's output on this process's stdout.
INHERIT = '-'


class NodeProcess:
    """One node process; output goes to ``log_path`` (or is captured, or inherited: INHERIT)."""

    def __init__(
        self, package, executable, domain_id, params=None, args=(), log_path=None, env=None,
        namespace='/',
    ):
        """Start ``package``/``executable`` with ``params`` (a file, a list of files, or None)."""
        self.name = f'{package}/{executable}'
        cmd = command(package, executable, params, args, namespace)
        inherit = log_path == INHERIT
        self._log = open(log_path, 'wb') if log_path and not inherit else None
        self.proc = subprocess.Popen(
            cmd,
            env=ros_env(domain_id, env),
            stdin=subprocess.DEVNULL,
            stdout=None if inherit else self._log or subprocess.PIPE,
            stderr=subprocess.STDOUT,
        )

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, sig=signal.SIGINT, timeout=10.0) -> int:
        """Send ``sig``, wait, escalate to SIGKILL after ``timeout``; return the exit code."""
        if self.alive():
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self._log:
            self._log.close()
        return self.proc.returncode

    def kill(self) -> int:
        """SIGKILL: the process gets no chance to clean up (crash test)."""
        return self.stop(signal.SIGKILL)

    def output(self) -> str:
        """Return what the process printed (only without log_path, once it ended)."""
        return self.proc.stdout.read().decode(errors='replace') if self.proc.stdout else ''


def wait_for(predicate, timeout, period=0.02, what='condition'):
    """Poll ``predicate`` until true; raise TimeoutError naming ``what``."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(period)
    raise TimeoutError(f'timed out after {timeout} s waiting for {what}')
