"""
sim_plant's CAN trace (``can.trace``).

Every frame on the simulated bus with its time, read back by python-can.
"""
import time

import can
from needle_experiments.node_processes import NodeProcess, wait_for
from robot_driver import cob_id
from sim_plant.can_server import free_port, listening, url
import yaml

# no CANopen object
FRAME = can.Message(arbitration_id=0x123, data=b'\x01\x02\x03', is_extended_id=False)


def _start(tmp_path, domain_id, trace):
    port = free_port()
    params = tmp_path / 'sim_plant.yaml'
    params.write_text(yaml.safe_dump(
        {'sim_plant': {'ros__parameters': {'can': {'port': port, 'trace': trace}}}}))
    node = NodeProcess('sim_plant', 'sim_plant_node', domain_id, params=params,
                       log_path=tmp_path / 'node.log')
    return node, port


def test_the_trace_holds_a_frame_a_client_sent_with_its_time_and_the_drives_boot_up(domain_id,
                                                                                    tmp_path):
    trace = tmp_path / 'can.log'
    node, port = _start(tmp_path, domain_id, str(trace))
    try:
        wait_for(lambda: listening(port), 20, what='the sim CAN server')
        bus = can.Bus(interface='remote', channel=url(port))
        before = time.time()
        bus.send(FRAME)
        after = time.time()
        time.sleep(0.3)
        bus.shutdown()
    finally:
        code = node.stop()
    assert code == 0, (tmp_path / 'node.log').read_text()
    frames = list(can.LogReader(trace))
    sent = [m for m in frames if m.arbitration_id == FRAME.arbitration_id]
    assert len(sent) == 1 and bytes(sent[0].data) == bytes(FRAME.data)
    # the time the bus took it, not when it was written
    assert before <= sent[0].timestamp <= after + 0.5
    # heartbeat frames with data 00 (boot-up), sent as each simulated drive starts
    boot_ups = {n for n in range(1, 128) for m in frames
                if m.arbitration_id == cob_id.heartbeat(n) and bytes(m.data) == b'\x00'}
    assert boot_ups == {2, 3}        # traced from before the drives started


def test_a_trace_file_python_can_cannot_write_is_refused_by_name(domain_id, tmp_path):
    node, _ = _start(tmp_path, domain_id, str(tmp_path / 'can.pcap'))
    assert node.proc.wait(30) != 0
    log = (tmp_path / 'node.log').read_text()
    assert 'can.trace' in log and '.pcap' in log, log
