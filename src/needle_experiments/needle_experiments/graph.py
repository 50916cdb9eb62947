"""The graph of one trial: parameter files, the node processes, the recorder.

Which nodes, in which order, how each is known to be ready and how it is
scheduled come from the graph description (``needle_bringup.description``),
as for bring-up. Parameters start from the installed profile
(``needle_bringup.profiles``, sim by default) and take the experiment's
overrides (dotted or nested keys) and the trial's own values (seed, CAN port,
target coil); each trial writes its files, so a trial can be re-run from its
folder.
"""
import os
import time
from pathlib import Path

import yaml
from needle_bringup import description, profiles
from needle_bringup.launch import GraphProcesses

from .node_processes import NodeProcess

RECORDER = ('needle_experiments', 'record')
#: The processes that stand in for hardware timing (the drives, the CAN master) get a
#: higher CPU priority when permitted, as a rig gives its bus master: a stall of the host
#: then costs them less (heartbeats, SYNC).
PRIORITY = {'sim_plant': -10, 'robot_driver': -10}


def write_params(folder: Path, overrides: dict, profile: str = 'sim') -> Path:
    """The installed ``profile`` + ``overrides[PKG]`` -> folder/PKG.yaml for every node; returns folder."""
    folder.mkdir(parents=True, exist_ok=True)
    for spec in description.nodes(profile):
        pkg = spec.package
        params = profiles.merge(profiles.load(profile, pkg), profiles.nest(overrides.get(pkg, {})))
        (folder / f'{pkg}.yaml').write_text(yaml.safe_dump({pkg: {'ros__parameters': params}}, sort_keys=False))
    return folder


class Graph(GraphProcesses):
    """The description's nodes of ``profile`` as separate processes, plus an optional recorder.

    Node PKG reads ``params/PKG.yaml`` (written by :func:`write_params`); see
    :class:`needle_bringup.launch.GraphProcesses` for the start order and the
    readiness. ``nodes``: only these packages (default all of the profile).
    """

    def __init__(self, params: Path, domain_id: int, logs: Path, bag: Path = None, nodes=None,
                 profile: str = 'sim', ready_timeout: float = 60.0):
        logs.mkdir(parents=True, exist_ok=True)
        self.recorder = None
        if bag is not None:
            self.recorder = NodeProcess(*RECORDER, domain_id, args=['-o', str(bag)],
                                        log_path=logs / 'record.log')
        try:
            super().__init__(profile, domain_id, params=lambda spec: [params / f'{spec.package}.yaml'],
                             log=lambda spec: logs / f'{spec.package}.log', only=nodes,
                             ready_timeout=ready_timeout,
                             schedule=lambda spec, pid: renice(pid, PRIORITY.get(spec.package, 0)))
        except BaseException:
            if self.recorder is not None:
                self.recorder.stop()
            raise

    def stop(self) -> dict:
        """Stop the nodes (controller first, plant last), then the recorder; exit codes."""
        codes = super().stop()
        if self.recorder is not None:
            time.sleep(0.3)      # let the recorder take the last messages
            codes['record'] = self.recorder.stop()
        return codes


def _threads(pid: int):
    return [int(tid) for tid in os.listdir(f'/proc/{pid}/task')]


def renice(pid: int, niceness: int):
    """Set the niceness of every thread of ``pid`` if this user may; otherwise leave it."""
    try:
        for tid in _threads(pid):
            os.setpriority(os.PRIO_PROCESS, tid, niceness)
    except (PermissionError, FileNotFoundError, ProcessLookupError):
        pass


def run_when_idle(pid: int):
    """Every thread of ``pid`` (and those it starts later) to SCHED_IDLE: CPU time nothing else wants."""
    for tid in _threads(pid):
        os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))
