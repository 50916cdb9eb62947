"""The graph of one trial: parameter files, the four node processes, the recorder.

Parameters start from the installed sim profile (needle_bringup.profiles) and take the experiment's overrides
(dotted or nested keys) and the trial's own values (seed, CAN port, target
coil); each trial writes its files, so a trial can be re-run from its folder.
The nodes start in the order of ros2_ws/bringup_sim.sh: sim_plant first, as it
hosts the CAN server the driver connects to.
"""
import os
import time
from pathlib import Path

import yaml
from needle_bringup import profiles
from sim_plant.can_server import listening

from .node_processes import REPO, NodeProcess, wait_for

NODES = [('sim_plant', 'sim_plant_node'), ('robot_driver', 'driver_node'),
         ('needle_estimator', 'estimator_node'), ('needle_controller', 'controller_node')]
RECORDER = ('needle_experiments', 'record')
#: The processes that stand in for hardware timing (the drives, the CAN master) get a
#: higher CPU priority when permitted, as a rig gives its bus master: a stall of the host
#: then costs them less (heartbeats, SYNC).
PRIORITY = {'sim_plant': -10, 'robot_driver': -10}


def write_params(folder: Path, overrides: dict, profile: str = 'sim') -> Path:
    """The installed ``profile`` + ``overrides[PKG]`` -> folder/PKG.yaml for every node; returns folder."""
    folder.mkdir(parents=True, exist_ok=True)
    for pkg, _ in NODES:
        params = profiles.merge(profiles.load(profile, pkg), profiles.nest(overrides.get(pkg, {})))
        (folder / f'{pkg}.yaml').write_text(yaml.safe_dump({pkg: {'ros__parameters': params}}, sort_keys=False))
    return folder


class Graph:
    """The four nodes of the graph as separate processes, plus an optional recorder."""

    def __init__(self, params: Path, domain_id: int, logs: Path, bag: Path = None, can_port: int = None,
                 nodes=NODES):
        logs.mkdir(parents=True, exist_ok=True)
        self.procs = {}
        self.recorder = None
        if bag is not None:
            self.recorder = NodeProcess(*RECORDER, domain_id, args=['-o', str(bag)],
                                        log_path=logs / 'record.log')
        for pkg, exe in nodes:
            self.procs[pkg] = NodeProcess(pkg, exe, domain_id, params=params / f'{pkg}.yaml',
                                          log_path=logs / f'{pkg}.log')
            renice(self.procs[pkg].proc.pid, PRIORITY.get(pkg, 0))
            if pkg == 'sim_plant' and can_port:
                wait_for(lambda: listening(can_port), 20, what=f'the sim CAN server on 127.0.0.1:{can_port}')

    def dead(self):
        """Names of nodes that exited."""
        return [name for name, p in self.procs.items() if not p.alive()]

    def stop(self) -> dict:
        """Stop the nodes (controller first, plant last), then the recorder; exit codes."""
        codes = {name: self.procs[name].stop() for name, _ in reversed(NODES) if name in self.procs}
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
