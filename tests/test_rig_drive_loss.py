"""
The rig profile's driver notices a lost drive within 200 ms, against the simulated drives.

The driver runs with the installed rig profile's values, only its bus moved to
the sim plant's CAN server (``bus.interface`` remote, ``bus.channel`` the
server's URL). The sim plant's fault injection unplugs the insertion drive
(``silent``: no heartbeat, no frame). Measured on the plant's CAN trace, in
the bus's own time: from the drive's last heartbeat to the master's quick stop
(RPDO1 with controlword 0x0002), which it sends when it judges the drive lost.
Both processes get the scheduling bring-up gives them: at the rig's 150 ms of
heartbeat silence a default-scheduled driver, stalled by the host, faults the
drives during their set-up.
"""

import can
from needle_bringup import description, profiles, rig_bounds, scheduling
from needle_bringup.readiness import Readiness
from needle_common.param_files import merge
from needle_experiments.node_processes import NodeProcess, wait_for
import pytest
from robot_driver import cob_id
from robot_driver.cia402 import Command
from sim_plant.can_server import free_port, url
from std_srvs.srv import Trigger
import yaml

pytestmark = pytest.mark.slow


def params_file(path, package, params):
    path.write_text(yaml.safe_dump({package: {'ros__parameters': params}}))
    return path


def start(package, executable, domain_id, params, log_path):
    """Start the node process, scheduled as ``needle_bringup.scheduling`` schedules it on a rig."""
    node = NodeProcess(package, executable, domain_id, params=params, log_path=log_path)
    print(scheduling.apply(description.node(package), node.proc.pid))
    return node


def loss_delay(trace, lost_id, other_ids):
    """(last heartbeat of ``lost_id``, first quick stop to any drive after it) on the bus [s]."""
    frames = list(can.LogReader(str(trace)))
    last_beat = max(m.timestamp for m in frames if m.arbitration_id == cob_id.heartbeat(lost_id))
    stops = [
        m.timestamp
        for m in frames
        if m.arbitration_id in {cob_id.rpdo(1, n) for n in (lost_id, *other_ids)}
        and m.timestamp > last_beat
        and int.from_bytes(m.data[:2], 'little') == Command.QUICK_STOP.controlword
    ]
    return last_beat, min(stops)


def test_the_rig_driver_quick_stops_within_200_ms_of_a_drive_falling_silent(
    tmp_path, test_node, domain_id
):
    port, trace = free_port(), tmp_path / 'can.log'
    plant = merge(
        profiles.load('sim', 'sim_plant'),
        profiles.nest(
            {
                'can.port': port,
                'can.trace': str(trace),
                'fault.kind': 'silent',
                'fault.axis': 'insertion',
            }
        ),
    )
    driver = merge(
        profiles.load('rig', 'robot_driver'),
        {'bus': {'interface': 'remote', 'channel': url(port)}},
    )
    assert rig_bounds.violations(driver) == [
        "bus.interface = 'remote': the rig uses 'socketcan'",
        f"bus.channel = {url(port)!r}: the rig uses 'can0'",
    ]
    nodes = [
        start(
            'sim_plant',
            'sim_plant_node',
            domain_id,
            params_file(tmp_path / 'sim_plant.yaml', 'sim_plant', plant),
            tmp_path / 'sim_plant.log',
        )
    ]
    readiness = Readiness(domain_id)
    try:
        readiness.wait('can_server', plant, 20.0)
        nodes.append(
            start(
                'robot_driver',
                'driver_node',
                domain_id,
                params_file(tmp_path / 'driver.yaml', 'robot_driver', driver),
                tmp_path / 'driver.log',
            )
        )
        readiness.wait('motion_enabled', driver, 30.0, alive=lambda: all(n.alive() for n in nodes))
        client = test_node.node.create_client(Trigger, '/sim_plant/inject_fault')
        wait_for(client.service_is_ready, 20, what='the fault injection service')
        wait_for(client.call_async(Trigger.Request()).done, 10, what='the fault injection')
        wait_for(lambda: not readiness.driver.motion_enabled, 5, what='motion disabled')
        reason = readiness.driver.reason
    finally:
        readiness.close()
        for node in reversed(nodes):
            node.stop()
    last_beat, stop = loss_delay(
        trace, plant['insertion']['node_id'], (plant['rotation']['node_id'],)
    )
    expected = driver['insertion']['heartbeat_period'] * driver['bus']['heartbeat_multiplier']
    print(
        f'\nlast heartbeat -> quick stop {1e3 * (stop - last_beat):.1f} ms '
        f'(rig: lost after {1e3 * expected:.0f} ms of silence); driver status: {reason}'
    )
    assert 'heartbeat' in reason
    assert stop - last_beat <= rig_bounds.DRIVE_LOSS_LIMIT
