"""
Start the described graph as separate node processes, wait until it is ready, stop it.

Bring-up and the experiment runner's graph both use :class:`GraphProcesses`,
so both start exactly the nodes of ``description.nodes(profile)``, in its
order, with its readiness checks.
"""

from typing import Callable, Dict, Iterable, List, Optional

from needle_common import topics
from needle_common.param_files import merge

from . import description, scheduling
from .processes import INHERIT, NodeProcess
from .profiles import file_params
from .readiness import Readiness


class GraphProcesses:
    """
    The nodes of ``profile`` (or of ``only``, a subset of its packages) as processes.

    ``params(spec)`` gives the parameter files of a node in the order it reads
    them; ``log(spec)`` its log file (default INHERIT: this process's output);
    ``schedule(spec, pid)`` may set the process's CPU scheduling and returns a
    line for the log; ``schedule_ready(spec, pid)`` likewise, once every node is
    ready (not called when ``ready_timeout`` is None). Every node starts in
    ``namespace`` (its topics, services and action under it); its parameter
    files need sections for it there (``profiles.node_file``).
    Construction returns once every node is ready, unless ``ready_timeout`` is
    None (only the gates are waited for); it raises TimeoutError or
    RuntimeError (a node died) after stopping the nodes it started.
    """

    def __init__(
        self,
        profile: str,
        domain_id: int,
        params: Callable,
        log: Callable = lambda spec: INHERIT,
        only: Optional[Iterable[str]] = None,
        ready_timeout: Optional[float] = 60.0,
        schedule: Callable = lambda spec, pid: '',
        schedule_ready: Callable = lambda spec, pid: '',
        say: Callable = lambda line: None,
        namespace: str = '/',
    ):
        self.profile = profile
        self.namespace = topics.namespace(namespace)
        self.specs = [s for s in description.nodes(profile) if only is None or s.package in only]
        self.procs: Dict[str, NodeProcess] = {}
        self.files: Dict[str, List] = {}
        readiness = Readiness(domain_id, self.namespace)
        try:
            self._start(params, log, ready_timeout, schedule, say, domain_id, readiness)
            if ready_timeout is not None:
                self._schedule_ready(schedule_ready, say)
        except BaseException:
            self.stop()  # no half graph left behind
            raise
        finally:
            readiness.close()

    def _start(self, params, log, ready_timeout, schedule, say, domain_id, readiness):
        """Start the nodes in order, waiting for the gates, then for every node."""
        for spec in self.specs:
            self.files[spec.package] = list(params(spec))
            proc = NodeProcess(
                spec.package,
                spec.executable,
                domain_id,
                params=self.files[spec.package],
                log_path=log(spec),
                namespace=self.namespace,
            )
            self.procs[spec.package] = proc
            say(f'started {spec.package}/{spec.executable} (pid {proc.proc.pid})')
            line = schedule(spec, proc.proc.pid)
            if line:
                say(line)
            if spec.gate:
                self._wait(readiness, spec, 20.0 if ready_timeout is None else ready_timeout, say)
        if ready_timeout is not None:
            for spec in self.specs:
                self._wait(readiness, spec, ready_timeout, say)

    def _schedule_ready(self, schedule_ready, say):
        for spec in self.specs:
            line = schedule_ready(spec, self.procs[spec.package].proc.pid)
            if line:
                say(line)

    def node_params(self, package: str) -> dict:
        """Return the merged nested parameters the node of ``package`` was started with."""
        out = {}
        for path in self.files[package]:
            out = merge(out, file_params(path, package, self.namespace))
        return out

    def _wait(self, readiness, spec, timeout, say):
        check = spec.ready_check(self.profile)
        try:
            readiness.wait(check, self.node_params(spec.package), timeout,
                           alive=lambda: not self.dead())
        except TimeoutError as exc:
            raise TimeoutError(f'{spec.package}: {exc}; ' + self.census()) from None
        say(f'{spec.package} ready: {description.READY_CHECKS[check]}')

    def census(self) -> str:
        """Say what the threads of every running node do (``scheduling.census``)."""
        return '; '.join(f'{name} (pid {p.proc.pid}): {scheduling.census(p.proc.pid)}'
                         for name, p in self.procs.items() if p.alive())

    def dead(self) -> List[str]:
        """List the packages whose node exited."""
        return [name for name, p in self.procs.items() if not p.alive()]

    def stop(self) -> Dict[str, int]:
        """Stop the nodes in reverse start order (controller first); their exit codes."""
        return {
            s.package: self.procs[s.package].stop()
            for s in reversed(self.specs)
            if s.package in self.procs
        }
