"""
The simulated CiA 402 drive against a bare canopen master (RemoteNode).

NMT, SDO, PDOs, physics, faults.

The drive is advanced only by the test (deterministic time); frames flow on
a virtual bus of its own in real time.
"""
import math
import time
import uuid

import can
import canopen
import numpy as np
import pytest
from robot_driver import cia402
from robot_driver.can_bus import NOTIFIER_CYCLE
from robot_driver.cia402 import State
from robot_driver.scaling import AxisScaling
from sim_plant.drive_runner import DriveRunner
from sim_plant.sim_drive import (
    EMCY_FOLLOWING_ERROR, EMCY_HEARTBEAT, MAX_SUBSTEP, SimDrive, substeps)

NODE_ID = 2
# 2048 counts/mm
SCALING = AxisScaling.lead_screw(pitch=0.002, counts_per_rev=4096, gear_ratio=1.0)
V, A, TAU = 0.005, 0.5, 0.002          # 5 mm/s (10240 counts/s), m/s^2, s


class Bench:
    def __init__(self):
        channel = 'bench-' + uuid.uuid4().hex
        self.spy = can.Bus(interface='virtual', channel=channel)
        self.drive = SimDrive(can.Bus(interface='virtual', channel=channel), NODE_ID, SCALING,
                              lag=TAU)
        self.network = canopen.Network(can.Bus(interface='virtual', channel=channel))
        self.network.NOTIFIER_CYCLE = NOTIFIER_CYCLE
        self.network.connect()
        self.node = self.network.add_node(NODE_ID, cia402.EDS_FILE)
        self.sdo = self.node.sdo

    def barrier(self) -> None:
        """Make an SDO round trip: the drive has then handled every frame sent before it."""
        self.sdo[cia402.STATUSWORD].raw

    def enable(self) -> None:
        self.sdo[cia402.MODES_OF_OPERATION].raw = cia402.PROFILE_VELOCITY_MODE
        for index in (cia402.PROFILE_ACCELERATION, cia402.PROFILE_DECELERATION,
                      cia402.QUICK_STOP_DECELERATION):
            self.sdo[index].raw = SCALING.to_counts(A)
        for word in (0x06, 0x07, 0x0F):
            self.sdo[cia402.CONTROLWORD].raw = word
        assert self.drive.state is State.OPERATION_ENABLED

    def move(self, velocity=V) -> None:
        self.enable()
        self.sdo[cia402.TARGET_VELOCITY].raw = SCALING.to_counts(velocity)
        self.drive.advance(0.05)

    def close(self) -> None:
        self.drive.close()
        self.network.disconnect()
        self.spy.shutdown()


@pytest.fixture
def bench():
    b = Bench()
    yield b
    b.close()


def frames(bus, duration):
    """(COB-ID, data) of the frames queued on ``bus`` and arriving during ``duration``."""
    out, end = [], time.monotonic() + duration
    while ((msg := bus.recv(max(0.0, end - time.monotonic()))) is not None
           or time.monotonic() < end):
        if msg is not None:
            out.append((msg.arbitration_id, bytes(msg.data)))
    return out


def lagged_ramp_position(t):
    """Shaft position at ``t``: demand ramping at A up to V, through the first-order lag."""
    def ramp(s):
        return A * (s * s / 2 - TAU * s + TAU * TAU * (1 - math.exp(-s / TAU))) if s > 0 else 0.0
    return ramp(t) - ramp(t - V / A)


def test_substeps_are_at_most_1_ms():
    assert substeps(0.0105) == (11, pytest.approx(0.0105 / 11))
    assert substeps(0.001) == (1, 0.001) and substeps(0.0) == (0, 0.0)


def test_boot_up_and_heartbeat_follow_nmt(bench):
    assert (0x702, b'\x00') in frames(bench.spy, 0.0)               # boot-up message at power on
    bench.sdo[0x1017].raw = 20
    assert {d for i, d in frames(bench.spy, 0.1) if i == 0x702} == {b'\x7f'}     # pre-operational
    bench.node.nmt.state = 'OPERATIONAL'
    frames(bench.spy, 0.03)
    beats = [d for i, d in frames(bench.spy, 0.2) if i == 0x702]
    # 20 ms period; bursts after host stalls
    assert set(beats) == {b'\x05'} and 5 <= len(beats) <= 15


def test_profile_velocity_ramp_lag_and_encoder_integration(bench):
    bench.enable()
    bench.sdo[cia402.TARGET_VELOCITY].raw = SCALING.to_counts(V)
    velocities = bench.drive.advance(0.05)
    assert len(velocities) == 50
    exact = np.diff([lagged_ramp_position(k * MAX_SUBSTEP) for k in range(51)]) / MAX_SUBSTEP
    assert np.allclose(velocities, exact, rtol=0, atol=1e-12)       # exact substep means
    assert bench.drive.velocity == pytest.approx(V, rel=1e-6)
    assert bench.drive.position == pytest.approx(np.sum(velocities) * MAX_SUBSTEP, abs=1e-15)
    assert bench.drive.position == pytest.approx(V * 0.05 - V * V / (2 * A) - V * TAU, rel=1e-4)
    assert bench.sdo[cia402.VELOCITY_ACTUAL].raw == 10240
    assert bench.sdo[cia402.POSITION_ACTUAL].raw == round(SCALING.to_counts(bench.drive.position))
    bench.drive.set_blocked(True)
    assert not bench.drive.advance(0.003).any() and bench.drive.velocity == 0.0


def test_rpdo_applied_and_tpdos_sent_on_sync_only_when_operational(bench):
    rpdo, tpdo1, tpdo2 = bench.node.rpdo[1], bench.node.tpdo[1], bench.node.tpdo[2]
    for pdo_map, trans_type, objects in ((rpdo, 255, (cia402.CONTROLWORD, cia402.TARGET_VELOCITY)),
                                         (tpdo1, 1, (cia402.STATUSWORD, cia402.POSITION_ACTUAL)),
                                         (tpdo2, 2, (cia402.VELOCITY_ACTUAL,))):
        pdo_map.clear()
        for index in objects:
            pdo_map.add_variable(index)
        pdo_map.cob_id, pdo_map.trans_type, pdo_map.enabled = \
            pdo_map.predefined_cob_id, trans_type, True
        pdo_map.save()

    def send_rpdo(controlword, counts):
        rpdo[cia402.CONTROLWORD].raw = controlword
        rpdo[cia402.TARGET_VELOCITY].raw = counts
        rpdo.transmit()

    send_rpdo(0x06, 0)
    bench.network.sync.transmit()
    bench.barrier()
    # pre-operational: RPDO ignored
    assert bench.drive.state is State.SWITCH_ON_DISABLED
    assert not [i for i, _ in frames(bench.spy, 0.05) if i in (0x182, 0x282)]
    bench.node.nmt.state = 'OPERATIONAL'
    bench.enable()
    send_rpdo(0x0F, 2048)
    bench.barrier()
    bench.drive.advance(0.1)
    frames(bench.spy, 0.0)
    for _ in range(4):
        bench.network.sync.transmit()
    bench.barrier()
    sent = [i for i, _ in frames(bench.spy, 0.05)]
    # type 1: every SYNC, type 2: every 2nd
    assert sent.count(0x182) == 4 and sent.count(0x282) == 2
    assert cia402.state_of(tpdo1[cia402.STATUSWORD].raw) is State.OPERATION_ENABLED
    assert tpdo1[cia402.POSITION_ACTUAL].raw == round(SCALING.to_counts(bench.drive.position))
    assert tpdo2[cia402.VELOCITY_ACTUAL].raw == 2048                   # 1 mm/s, from the RPDO


def test_event_driven_tpdo_sends_the_statusword_on_each_change_only(bench):
    tpdo1 = bench.node.tpdo[1]
    tpdo1.clear()
    tpdo1.add_variable(cia402.STATUSWORD)
    tpdo1.cob_id, tpdo1.trans_type, tpdo1.enabled = tpdo1.predefined_cob_id, 255, True
    tpdo1.save()
    bench.node.nmt.state = 'OPERATIONAL'
    bench.barrier()
    sent = [d for i, d in frames(bench.spy, 0.05) if i == 0x182]
    assert ([cia402.state_of(int.from_bytes(d, 'little')) for d in sent]
            == [State.SWITCH_ON_DISABLED])  # on start
    bench.enable()                                     # three controlwords, three new states
    bench.drive.advance(0.05)
    for _ in range(3):
        bench.network.sync.transmit()
    bench.barrier()
    sent = [cia402.state_of(int.from_bytes(d, 'little')) for i, d in frames(bench.spy, 0.05)
            if i == 0x182]
    assert sent == [State.READY_TO_SWITCH_ON, State.SWITCHED_ON, State.OPERATION_ENABLED]
    bench.drive.inject_fault(0x2310)                   # at once, not at the next step
    assert [i for i, _ in frames(bench.spy, 0.05) if i == 0x182] == [0x182]
    bench.drive.advance(0.01)                          # standing: the stop ends in FAULT at once
    sent = [cia402.state_of(int.from_bytes(d, 'little')) for i, d in frames(bench.spy, 0.05)
            if i == 0x182]
    assert sent == [State.FAULT]


def test_lost_master_heartbeat_faults_and_stops_the_drive(bench):
    bench.sdo[0x1016][1].raw = 1 << 16 | 100          # master node 1, 100 ms
    bench.move()
    bench.drive.advance(0.5)
    assert bench.drive.state is State.OPERATION_ENABLED   # watching starts at the first heartbeat
    bench.network.send_message(0x701, [0x05])
    bench.barrier()
    bench.drive.advance(0.099)
    assert bench.drive.state is State.OPERATION_ENABLED
    bench.drive.advance(0.002)
    assert bench.drive.state is State.FAULT_REACTION_ACTIVE
    assert bench.node.emcy.wait(EMCY_HEARTBEAT, timeout=1.0) is not None
    bench.drive.advance(V / A + 10 * TAU)               # quick stop ramp, then the lag
    assert bench.drive.state is State.FAULT and abs(bench.drive.velocity) < 1e-7
    assert bench.sdo[cia402.ERROR_CODE].raw == EMCY_HEARTBEAT


def test_injected_fault_sends_emcy_ramps_to_zero_and_resets_on_the_edge_of_bit_7(bench):
    bench.move()
    bench.drive.inject_fault(0x2310)
    assert bench.node.emcy.wait(0x2310, timeout=1.0) is not None
    assert bench.drive.state is State.FAULT_REACTION_ACTIVE
    bench.drive.advance(0.5 * V / A)
    assert bench.drive.state is State.FAULT_REACTION_ACTIVE and bench.drive.velocity > 0
    bench.drive.advance(0.5 * V / A + 10 * TAU)
    assert bench.drive.state is State.FAULT and abs(bench.drive.velocity) < 1e-7
    assert bench.sdo[0x1001].raw == 1 and bench.sdo[cia402.ERROR_CODE].raw == 0x2310
    bench.sdo[cia402.CONTROLWORD].raw = 0x0F                 # ignored in FAULT
    assert bench.drive.state is State.FAULT
    bench.sdo[cia402.CONTROLWORD].raw = 0x80                 # rising edge of bit 7
    assert bench.drive.state is State.SWITCH_ON_DISABLED
    end = time.monotonic() + 1.0
    while bench.node.emcy.active:                            # the EMCY 'error reset' clears them
        assert time.monotonic() < end
        time.sleep(0.005)
    assert bench.sdo[cia402.ERROR_CODE].raw == 0


def test_blocked_shaft_faults_on_following_error(bench):
    bench.move()
    bench.drive.set_blocked(True)
    # window 4096 counts = 2 mm; the position demand runs away at 5 mm/s; then the 50 ms time out
    bench.drive.advance(0.002 / V + 0.045)
    assert bench.drive.state is State.OPERATION_ENABLED
    bench.drive.advance(0.01)
    assert bench.drive.state is State.FAULT_REACTION_ACTIVE
    assert bench.node.emcy.wait(EMCY_FOLLOWING_ERROR, timeout=1.0) is not None


def test_silent_drive_neither_answers_nor_sends(bench):
    bench.sdo[0x1017].raw = 10
    bench.sdo.RESPONSE_TIMEOUT = 0.05
    bench.drive.set_silent(True)
    frames(bench.spy, 0.02)
    assert not frames(bench.spy, 0.1)
    with pytest.raises(canopen.SdoCommunicationError):
        bench.sdo[cia402.STATUSWORD].raw
    bench.drive.set_silent(False)
    assert cia402.state_of(bench.sdo[cia402.STATUSWORD].raw) is State.SWITCH_ON_DISABLED
    assert [i for i, _ in frames(bench.spy, 0.1)].count(0x702) >= 5


def test_runner_steps_drives_in_real_time_with_the_same_substeps(bench):
    bench.move()
    start = bench.drive.position
    steps = []
    runner = DriveRunner([bench.drive], on_step=lambda dt, v: steps.append((dt, v[0])))
    runner.start()
    time.sleep(0.2)
    runner.stop()
    travelled = sum(dt / len(v) * v.sum() for dt, v in steps if len(v))
    assert bench.drive.position - start == pytest.approx(travelled, abs=1e-12)
    assert all(len(v) == substeps(dt)[0] for dt, v in steps)
    assert 0.1 < sum(dt for dt, _ in steps) <= 0.2 + 0.01


def _map_rpdo1(bench):
    rpdo = bench.node.rpdo[1]
    rpdo.clear()
    rpdo.add_variable(cia402.CONTROLWORD)
    rpdo.add_variable(cia402.TARGET_VELOCITY)
    rpdo.cob_id, rpdo.trans_type, rpdo.enabled = rpdo.predefined_cob_id, 255, True
    rpdo.save()
    bench.node.nmt.state = 'OPERATIONAL'
    return rpdo


def test_dropped_rpdos_are_ignored_for_the_window_only(bench):
    rpdo = _map_rpdo1(bench)
    bench.enable()
    target = (cia402.TARGET_VELOCITY, 0)

    def send(counts):
        rpdo[cia402.CONTROLWORD].raw = 0x0F
        rpdo[cia402.TARGET_VELOCITY].raw = counts
        rpdo.transmit()
        bench.barrier()

    send(1000)
    assert bench.drive._od[target] == 1000
    end = bench.drive.drop_rpdos(0.1)
    send(2000)
    assert bench.drive._od[target] == 1000 and len(bench.drive.rpdos_dropped) == 1
    time.sleep(max(0.0, end - time.monotonic()) + 0.005)
    send(3000)
    assert bench.drive._od[target] == 3000
    stamp, applied_at, values = bench.drive.rpdos_applied[-1]
    assert applied_at >= end and values[(cia402.TARGET_VELOCITY, 0)] == 3000


def test_sdo_answers_come_late_by_the_delay_set(bench):
    bench.sdo.RESPONSE_TIMEOUT = 1.0
    bench.drive.set_sdo_delay(0.2)
    t0 = time.monotonic()
    bench.sdo[cia402.STATUSWORD].raw
    late = time.monotonic() - t0
    bench.drive.set_sdo_delay(0.0)
    t1 = time.monotonic()
    bench.sdo[cia402.STATUSWORD].raw
    assert 0.2 <= late < 0.35 and time.monotonic() - t1 < 0.1


def test_mode_switched_by_the_drive_shows_in_the_display_and_stops_the_shaft(bench):
    bench.move()
    assert bench.drive.velocity == pytest.approx(V, rel=1e-3)
    bench.drive.set_mode(1)
    assert bench.sdo[cia402.MODES_OF_OPERATION_DISPLAY].raw == 1
    bench.drive.advance(V / A + 10 * TAU)
    assert abs(bench.drive.velocity) < 1e-7 and bench.drive.state is State.OPERATION_ENABLED


def test_persistent_fault_ignores_the_fault_reset(bench):
    bench.move()
    bench.drive.set_fault_persistent(True)
    bench.drive.inject_fault(0x2310)
    bench.drive.advance(V / A + 10 * TAU)
    for word in (0x00, 0x80):
        bench.sdo[cia402.CONTROLWORD].raw = word
    assert bench.drive.state is State.FAULT
    bench.drive.set_fault_persistent(False)
    for word in (0x00, 0x80):
        bench.sdo[cia402.CONTROLWORD].raw = word
    assert bench.drive.state is State.SWITCH_ON_DISABLED
