"""
The graph of one trial: parameter files, the node processes, the recorder.

Which nodes, in which order, how each is known to be ready and how it is
scheduled come from the graph description (``needle_bringup.description``),
as for bring-up. Parameters start from the installed profile
(``needle_bringup.profiles``, sim by default) and take the experiment's
overrides (dotted or nested keys) and the trial's own values (seed, CAN port,
target coil); each trial writes its files, so a trial can be re-run from its
folder.
"""
from pathlib import Path
import time

from needle_bringup import description, profiles, scheduling
from needle_bringup.launch import GraphProcesses
from needle_common.param_files import merge
from needle_common.topics import qualified

from .node_processes import NodeProcess

RECORDER = ('needle_bag_tools', 'record')


def aurora_link(folder: Path) -> dict:
    """
    Return the sim plant's Aurora link in ``folder``, for the plant and the tracker node.

    Each graph has its own, so that graphs side by side do not share one device.
    """
    link = str(folder.resolve() / 'aurora')
    return {'sim_plant': {'aurora.device': link}, 'needle_tracker': {'device': link}}


def write_params(folder: Path, overrides: dict, profile: str = 'sim',
                 namespace: str = '/') -> Path:
    """
    Write the installed ``profile`` + ``overrides[PKG]`` to folder/PKG.yaml per node.

    Return folder.

    In the sim profile the Aurora link is ``folder/aurora`` (:func:`aurora_link`) unless
    ``overrides`` name one. The sections are for the nodes in ``namespace``.
    """
    folder.mkdir(parents=True, exist_ok=True)
    links = aurora_link(folder) if profile == 'sim' else {}
    for spec in description.nodes(profile):
        pkg = spec.package
        params = merge(profiles.load(profile, pkg), profiles.nest(links.get(pkg, {})))
        profiles.node_file(folder, pkg, merge(params, profiles.nest(overrides.get(pkg, {}))),
                           namespace)
    return folder


class Graph(GraphProcesses):
    """
    The description's nodes of ``profile`` as separate processes, plus an optional recorder.

    Node PKG reads ``params/PKG.yaml`` (written by :func:`write_params`); see
    :class:`needle_bringup.launch.GraphProcesses` for the start order and the
    readiness, ``needle_bringup.scheduling`` for the CPU priorities; the start log
    (starts, scheduling, readiness) is kept in :attr:`log_lines`. ``nodes``: only these
    packages (default all of the profile). In a ``namespace`` other than the root (files
    written for it) the recorder is there too and records that namespace's topics only.
    """

    def __init__(self, params: Path, domain_id: int, logs: Path, bag: Path = None, nodes=None,
                 profile: str = 'sim', ready_timeout: float = 60.0, namespace: str = '/'):
        logs.mkdir(parents=True, exist_ok=True)
        self.recorder = None
        self.log_lines = []
        if bag is not None:
            only = ['-e', '^' + qualified('', namespace)] if namespace.strip('/') else []
            self.recorder = NodeProcess(*RECORDER, domain_id, args=['-o', str(bag), *only],
                                        log_path=logs / 'record.log', namespace=namespace)
        try:
            super().__init__(profile, domain_id,
                             params=lambda spec: [params / f'{spec.package}.yaml'],
                             log=lambda spec: logs / f'{spec.package}.log', only=nodes,
                             ready_timeout=ready_timeout, say=self.log_lines.append,
                             schedule=scheduling.apply,
                             schedule_ready=scheduling.apply_ready, namespace=namespace)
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
