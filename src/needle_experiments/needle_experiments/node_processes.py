"""Start graph nodes as separate processes, ros2-run style, and stop them cleanly.

Each node runs through ``ros2_ws/run_node.sh`` (``ros2 run`` on a real Jazzy
install, the colcon-installed executable here) with loopback DDS discovery and
the caller's ``ROS_DOMAIN_ID``. No ROS import: tests and the experiment runner
share it.
"""
import os
import signal
import subprocess
import time
from pathlib import Path

REPO = Path(os.environ.get('NEEDLE_REPO', Path(__file__).resolve().parents[3]))
RUN_NODE = REPO / 'ros2_ws' / 'run_node.sh'


def ros_env(domain_id: int, base=None) -> dict:
    """Environment for a node process: its domain, LOCALHOST discovery."""
    env = dict(os.environ if base is None else base)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.setdefault('PYTHONUNBUFFERED', '1')
    return env


class NodeProcess:
    """One node process; output goes to ``log_path`` (or is captured)."""

    def __init__(self, package, executable, domain_id, params=None, args=(), log_path=None, env=None):
        self.name = f'{package}/{executable}'
        cmd = [str(RUN_NODE), package, executable]
        if params is not None:
            cmd.append(str(params))
        if args:
            cmd += ['--', *args]
        self._log = open(log_path, 'wb') if log_path else None
        self.proc = subprocess.Popen(
            cmd, env=ros_env(domain_id, env), stdin=subprocess.DEVNULL,
            stdout=self._log or subprocess.PIPE, stderr=subprocess.STDOUT)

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
        """Captured output (only when no log_path was given and the process ended)."""
        return self.proc.stdout.read().decode(errors='replace') if self.proc.stdout else ''


def wait_for(predicate, timeout, period=0.02, what='condition'):
    """Poll ``predicate`` until true; raise TimeoutError naming ``what``."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(period)
    raise TimeoutError(f'timed out after {timeout} s waiting for {what}')
