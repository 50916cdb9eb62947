"""
The one description of the graph: nodes, executables, start order, readiness, scheduling.

Bring-up (``bringup``), the experiment runner's graph
(``needle_experiments.graph``) and the tests all read :data:`NODES`. A node
starts only in the profiles it names, in the order listed; a ``gate`` node
must be ready before the next one starts (the driver connects to the sim
plant's CAN server), the others start at once and bring-up then waits until
every node is ready, in order. Readiness is observed (``needle_bringup.readiness``),
never slept for.
"""

from dataclasses import dataclass
from typing import Tuple

from .profiles import PROFILES

#: Readiness checks by name, as ``needle_bringup.readiness.Readiness`` evaluates them.
READY_CHECKS = {
    'can_server': "the sim plant's CAN server listens on 127.0.0.1:can.port",
    'motion_enabled': 'robot/driver_status says motion_enabled (node active, every drive '
    'OPERATION_ENABLED)',
    'tracker_sampling': 'the tracker publishes raw samples on tracker/raw_sample (its link to '
    'the Aurora is up)',
    'tip_state_valid': 'estimator/tip_state says valid (the tracker delivers samples the '
    'filter fuses)',
    'estimator_listening': 'the estimator subscribes to tracker/tip_sample and the joints, '
    'each with a publisher (its samples come once the tracker is registered)',
    'controller_matched': "the controller's Steer action server is up and it subscribes to the "
    'tip state, the joints and the driver status, each with a publisher',
    'markers_advertised': 'the markers node publishes visualization/markers',
}


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph."""

    package: str
    executable: str
    profiles: Tuple[str, ...]
    ready: str  # a key of READY_CHECKS
    gate: bool = False  # the next node starts only once this one is ready
    latency_path: bool = False  # on the tracker sample -> CAN frame path: raised priority
    stands_for_hardware: bool = False  # simulates hardware timing: real time, above the path
    # its heartbeat keeps the drives enabled: above the rest of the path
    guards_motion: bool = False
    # reads a device frame by frame (the tracker): above the nodes that wait for its samples
    reads_device: bool = False
    lifecycle: str = ''  # how the node reaches its working state
    rig_ready: str = ''  # the readiness check on the rig, where it differs from ``ready``

    def ready_check(self, profile: str) -> str:
        """Return the key of READY_CHECKS that shows this node ready in ``profile``."""
        return self.rig_ready if profile == 'rig' and self.rig_ready else self.ready


NODES = (
    NodeSpec(
        'sim_plant', 'sim_plant_node', ('sim',), 'can_server', gate=True, stands_for_hardware=True
    ),
    NodeSpec('needle_tracker', 'tracker_node', PROFILES, 'tracker_sampling', latency_path=True,
             reads_device=True),
    NodeSpec(
        'robot_driver',
        'driver_node',
        PROFILES,
        'motion_enabled',
        latency_path=True,
        guards_motion=True,
        lifecycle='lifecycle node with autostart: configures and activates itself, '
        'retrying every second until active',
    ),
    # on the rig the estimator's samples wait for the operator's registration (tracker ~/register)
    NodeSpec('needle_estimator', 'estimator_node', PROFILES, 'tip_state_valid', latency_path=True,
             rig_ready='estimator_listening'),
    NodeSpec(
        'needle_controller', 'controller_node', PROFILES, 'controller_matched', latency_path=True
    ),
    # for a viewer (RViz): last, off the latency path, at the default priority
    NodeSpec('needle_visualization', 'markers_node', PROFILES, 'markers_advertised'),
)


def nodes(profile: str) -> Tuple[NodeSpec, ...]:
    """Return the nodes of ``profile`` in start order."""
    if profile not in PROFILES:
        raise ValueError(f'profile {profile!r}: one of {", ".join(PROFILES)}')
    return tuple(n for n in NODES if profile in n.profiles)


def node(package: str) -> NodeSpec:
    """Return the description of the node of ``package``."""
    return next(n for n in NODES if n.package == package)
