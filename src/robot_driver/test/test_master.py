"""
Master and simulated drives in one process, on a virtual bus: only CAN frames between them.

Timing figures are measured on the real-time bus; a trial the host disturbed
(the test loop, the master's cycle or the drives' runner more than STALL s
late) is repeated, up to ATTEMPTS times.
"""
import math
import time

import can
from needle_testing.polling import poll
from needle_testing.stalls import budget_fixture, StallLedger
import pytest
from robot_driver import cia402, cob_id
from robot_driver.cia402 import State
from robot_driver.command_shaper import stopping_speed
from robot_driver.remote_drive import DriveError

U1, U2 = 0.005, 2 * math.pi          # 5 mm/s, one turn per second
STALL = 0.015
ATTEMPTS = 5
#: Trials that host stalls may spoil in this module (each repeated, recorded and reported)
STALLS = StallLedger(budget=8)
stall_budget = budget_fixture(STALLS)


def near(values, goals, rel=0.01):
    return all(abs(v - g) <= rel * abs(g) for v, g in zip(values, goals))


def stopped(values, scale=(U1, U2), rel=0.01):
    return all(abs(v) <= rel * s for v, s in zip(values, scale))


def timed(rig, trial):
    """Run ``trial()`` -> (figures, worst gap of its own loop) until undisturbed; its figures."""
    for _ in range(ATTEMPTS):
        rig.master.cycle_lateness(), rig.sim.runner.step_lateness()
        figures, gap = trial()
        late = max(gap, rig.master.cycle_lateness(), rig.sim.runner.step_lateness())
        if late <= STALL:
            return figures
        STALLS.record(f'trial disturbed by a {late * 1000:.0f} ms host stall')
    pytest.fail(f'host too loaded: every trial stalled for more than {STALL * 1000:.0f} ms')


def received(bus, duration):
    """(COB-ID, data) of the frames queued on ``bus`` and arriving for ``duration`` s."""
    frames, end = [], time.monotonic() + duration
    while ((msg := bus.recv(max(0.0, end - time.monotonic()))) is not None
           or time.monotonic() < end):
        if msg is not None:
            frames.append((msg.arbitration_id, bytes(msg.data)))
    return frames


def test_nmt_sdo_pdo_mapping_sync_and_state_machine_there_and_back(rig_factory):
    rig = rig_factory()
    spy = can.Bus(interface='virtual', channel=rig.cfg.bus.channel)
    try:
        rig.master.enable()
        ins = rig.master.drives[0]
        js = rig.master.joint_state()
        assert js.enabled and {s.state for s in js.drives.values()} == {'OPERATION_ENABLED'}
        # from the drives' heartbeats
        assert {s.nmt for s in js.drives.values()} == {'OPERATIONAL'}
        # the drives' own view
        assert all(d.state is State.OPERATION_ENABLED for d in rig.drives)
        # SDO set-up read back from the drive by SDO
        sdo = ins.node.sdo
        assert sdo[cia402.MODES_OF_OPERATION_DISPLAY].raw == cia402.PROFILE_VELOCITY_MODE
        assert sdo[0x1017].raw == 50 and sdo[0x1016][1].raw == (1 << 16 | 200)
        assert sdo[cia402.PROFILE_ACCELERATION].raw == ins.cfg.scaling.to_counts(0.5)
        assert [sdo[0x1600][i].raw for i in range(3)] == [2, 0x60400010, 0x60FF0020]
        assert [sdo[0x1A00][i].raw for i in range(3)] == [2, 0x60410010, 0x60610008]
        assert [sdo[0x1A01][i].raw for i in range(3)] == [2, 0x60640020, 0x606C0020]
        assert (sdo[0x1400][2].raw, sdo[0x1800][2].raw, sdo[0x1801][2].raw) == (255, 255, 1)
        # unused maps disabled
        assert sdo[0x1401][1].raw & 1 << 31 and sdo[0x1802][1].raw & 1 << 31
        # the set-up on the bus: NMT pre-operational and start, SDO to and from each drive
        setup = received(spy, 0.0)
        for node_id in (2, 3):
            assert (cob_id.NMT, bytes([0x80, node_id])) in setup
            assert (cob_id.NMT, bytes([0x01, node_id])) in setup
            assert {cob_id.sdo_request(node_id), cob_id.sdo_response(node_id)} <= \
                {frame_id for frame_id, _ in setup}
        # SYNC -> TPDO2 (feedback) of both drives, every cycle; TPDO1 (statusword) only on a change

        def trial():
            start, ids = time.monotonic(), [frame_id for frame_id, _ in received(spy, 0.3)]
            return ids, time.monotonic() - start - 0.3
        spy_ids = timed(rig, trial)
        syncs = spy_ids.count(cob_id.SYNC)
        assert syncs >= 20
        for frame_id in (cob_id.tpdo(2, 2), cob_id.tpdo(2, 3)):
            assert abs(spy_ids.count(frame_id) - syncs) <= 2, hex(frame_id)
        # enabled all along: no change
        assert spy_ids.count(cob_id.tpdo(1, 2)) == spy_ids.count(cob_id.tpdo(1, 3)) == 0
        received(spy, 0.0)                                              # drop what is queued
        rig.master.disable()
        changes = [frame_id for frame_id, _ in received(spy, 0.1)]
        # enabled -> disabled
        assert 1 <= changes.count(cob_id.tpdo(1, 2)) <= 3
        assert 1 <= changes.count(cob_id.tpdo(1, 3)) <= 3
        assert {s.state
                for s in rig.master.joint_state().drives.values()} == {'SWITCH_ON_DISABLED'}
        assert all(d.state is State.SWITCH_ON_DISABLED for d in rig.drives)
    finally:
        spy.shutdown()


def test_commanded_velocities_are_reached_and_reported_within_the_lag(rig):
    """
    Bound: ramp at max acceleration, 5 lag time constants (to 1 %), reporting.

    The reporting takes two SYNC periods.
    """
    cfg = rig.cfg
    bounds = [u / d.limits.max_acceleration + 5 * rig.lag + 2 * cfg.bus.sync_period + 0.005
              for u, d in zip((U1, U2), cfg.drives)]

    def trial():
        rig.hold(0.0, 0.0, 0.05)
        rig.wait_for(lambda: stopped(rig.master.joint_state().velocity), what='standstill')
        start, reached, gap, last = time.monotonic(), [None, None], 0.0, time.monotonic()
        while None in reached:
            rig.master.command(U1, U2)
            js, now = rig.master.joint_state(), time.monotonic()
            gap, last = max(gap, now - last), now
            for i, goal in enumerate((U1, U2)):
                if reached[i] is None and near([js.velocity[i]], [goal]):
                    reached[i] = now - start
            assert now - start < 1.0, f'not reached: {js}'
            time.sleep(0.001)
        return reached, gap

    reached = timed(rig, trial)
    print(f'\n5 mm/s reached and reported after {reached[0] * 1000:.1f} ms (bound '
          f'{bounds[0] * 1000:.1f}), 2 pi rad/s after {reached[1] * 1000:.1f} ms (bound '
          f'{bounds[1] * 1000:.1f})')
    assert reached[0] <= bounds[0] and reached[1] <= bounds[1]
    js = rig.master.joint_state()
    assert near(js.velocity, (U1, U2)) and near([d.velocity for d in rig.drives], (U1, U2))
    assert time.time() - js.stamp < 0.1


def test_command_watchdog_stops_both_axes_within_150_ms(rig):
    """
    The commanding process dies.

    No more commands. Time from the last command to zero reported.
    """
    def trial():
        rig.reach(U1, U2)
        last = time.monotonic()
        rig.master.command(U1, U2)
        t_stop, gap1 = poll(lambda: stopped(rig.master.joint_state().velocity), last, 1.0)
        t_zero, gap2 = poll(lambda: rig.master.joint_state().velocity == (0.0, 0.0), last, 1.0)
        return (t_stop - last, t_zero - last), max(gap1, gap2)

    t_stop, t_zero = timed(rig, trial)
    print(f'\nwatchdog: both axes below 1 % {t_stop * 1000:.1f} ms after the last command, '
          f'reported exactly 0 after {t_zero * 1000:.1f} ms (timeout '
          f'{rig.cfg.command_timeout * 1000:.0f} ms)')
    assert rig.cfg.command_timeout <= t_stop <= 0.150
    assert t_zero <= 0.150
    assert rig.master.joint_state().enabled        # the watchdog zeroes, it does not disable


def test_check_watchdog_is_deterministic_and_zeroes_the_drive_target(rig):
    ins_drive = rig.drives[0]
    now = time.monotonic()
    rig.master.command(U1, U2, now=now)
    target = (cia402.TARGET_VELOCITY, 0)
    rig.wait_for(lambda: ins_drive._od[target] > 0, what='target on the drive')
    assert not rig.master.check_watchdog(now + 0.099)
    assert rig.master.check_watchdog(now + 0.1)
    rig.wait_for(lambda: ins_drive._od[target] == 0, what='zero target on the drive')


def test_speed_limit_is_clamped(rig):
    limited = (0.02, -4 * math.pi)
    result = rig.command_until(0.05, -30.0, lambda r: r.target == limited)
    assert result.velocity_clamped == (True, True)
    rig.wait_for(lambda: near(rig.master.joint_state().velocity, limited), command=(0.05, -30.0),
                 what='limited speed')


def test_soft_limit_stops_the_carriage_at_the_limit(rig_factory):
    rig = rig_factory(insertion={'max_position': 0.003})
    rig.master.enable()
    carriage = rig.drives[0]
    rig.wait_for(lambda: carriage.position > 0.0029 and abs(carriage.velocity) < 1e-7, timeout=3.0,
                 command=(U1, 0.0), what='carriage stopped at the limit')
    print(f'\ncarriage stopped {(carriage.position - 0.003) * 1e6:+.1f} um from the 3 mm limit')
    assert 0.003 - 50e-6 <= carriage.position <= 0.003 + 20e-6
    # Further into the limit: no faster than can still stop in the room left (zero at the limit).
    # The fed-back position, read first: the master's, if newer, is nearer and caps lower.
    position = rig.master.joint_state().position[0]
    result = rig.master.command(U1, 0.0)
    room = 0.003 - position
    cap = stopping_speed(room, rig.cfg.drives[0].limits.max_acceleration, rig.cfg.bus.sync_period)
    assert result.soft_limited[0] and 0.0 <= result.target[0] <= cap + 1e-12, (room, result)
    assert result.target[0] < 0.05 * U1
    # away from it: moves
    rig.command_until(-U1, 0.0, lambda r: r.target[0] == pytest.approx(-U1))
    rig.wait_for(lambda: carriage.velocity < -0.99 * U1, command=(-U1, 0.0), what='moving back')


def test_emcy_fault_stops_both_axes_is_reported_and_recovered(rig):
    rig.reach(U1, U2)
    insertion, rotation = rig.drives
    insertion.inject_fault(0x2310)
    rig.wait_for(lambda: rig.master.joint_state().fault, what='fault report')
    rig.wait_for(lambda: rotation.state is State.QUICK_STOP_ACTIVE, what='rotation halted')
    rig.wait_for(lambda: stopped([insertion.velocity, rotation.velocity]),
                 what='both axes stopped')
    result = rig.hold(U1, U2, 0.05)
    assert not result.enabled and result.target == (0.0, 0.0)
    js = rig.master.joint_state()
    assert 'EMCY' in js.drives['insertion'].fault and js.drives['insertion'].emcy == (0x2310,)
    assert (js.drives['insertion'].state == 'FAULT'
            and js.drives['rotation'].state == 'QUICK_STOP_ACTIVE')
    with pytest.raises(DriveError, match='recover'):
        rig.master.enable()
    rig.master.recover()
    js = rig.master.joint_state()
    assert js.enabled and not js.fault and js.drives['insertion'].emcy == ()
    rig.reach(U1, U2)


def test_blocked_shaft_halts_both_axes_on_the_masters_following_monitor(rig):
    """The master's monitor (0.1 s) trips before the drive's own following error (about 0.45 s)."""
    rig.reach(U1, U2)
    blocked = time.monotonic()
    rig.drives[0].set_blocked(True)
    rig.wait_for(lambda: 'following error' in rig.master.joint_state().drives['insertion'].fault,
                 timeout=3.0, what='following error', command=(U1, U2))
    tripped = time.monotonic() - blocked
    rig.wait_for(lambda: rig.drives[1].state is State.QUICK_STOP_ACTIVE, what='rotation halted')
    assert tripped < 0.4 and rig.drives[0].state is not State.FAULT
    rig.drives[0].set_blocked(False)
    rig.master.recover()
    rig.reach(U1, U2)


def test_silent_drive_is_lost_halts_the_other_axis_and_stops_by_itself(rig):
    """
    Lost after heartbeat_multiplier drive heartbeat periods.

    The drive stops on the master's loss.
    """
    rig.reach(U1, U2)
    insertion, rotation = rig.drives
    silenced = time.monotonic()
    rotation.set_silent(True)
    rig.wait_for(lambda: 'heartbeat lost' in rig.master.joint_state().drives['rotation'].fault,
                 what='loss')
    limit = rig.cfg.bus.heartbeat_multiplier * rig.cfg.rotation.heartbeat_period
    assert (limit - 2 * rig.cfg.rotation.heartbeat_period <= time.monotonic() - silenced
            <= limit + 0.2)
    rig.wait_for(lambda: insertion.state is State.QUICK_STOP_ACTIVE, what='insertion halted')
    # the drives' clock is a thread of this process: a stall of it delays their consumer heartbeat
    rig.wait_for(lambda: rotation.state is State.FAULT, timeout=5.0,
                 what='rotation stopped on the lost master heartbeat')
    rig.wait_for(lambda: stopped([insertion.velocity, rotation.velocity]),
                 what='both axes stopped')
    with pytest.raises(DriveError, match='no heartbeat'):
        rig.master.recover()
    rotation.set_silent(False)
    rig.wait_for(lambda: rig.master.joint_state().drives['rotation'].heartbeat_ok,
                 what='heartbeat back')
    rig.master.recover()
    rig.reach(U1, U2)


def test_no_drive_is_enabled_before_it_watches_the_masters_heartbeat(rig_factory):
    """
    A drive watches from the first master heartbeat after 0x1016 is written.

    The set-up waits for it.
    """
    rig = rig_factory()
    for _ in range(3):
        rig.master.enable()
        assert [d.watching_master for d in rig.drives] == [True, True]
        rig.master.recover()
        assert [d.watching_master for d in rig.drives] == [True, True]
        rig.master.disable()


def test_close_stops_then_disables_and_releases_the_drives(rig):
    rig.reach(U1, U2)
    rig.master.close()
    assert all(d.state is State.SWITCH_ON_DISABLED for d in rig.drives)
    assert stopped([d.velocity for d in rig.drives])
    time.sleep(2 * rig.cfg.insertion.consumer_heartbeat_timeout)
    # no fault on the master's absence
    assert all(d.state is State.SWITCH_ON_DISABLED for d in rig.drives)


def test_soft_limit_overrun_at_the_highest_speed_is_within_50_um(rig_factory):
    rig = rig_factory(insertion={'max_position': 0.01})
    rig.master.enable()
    carriage = rig.drives[0]
    top = rig.cfg.insertion.limits.max_velocity
    rig.wait_for(lambda: carriage.position > 0.005 and abs(carriage.velocity) < 1e-7, timeout=5.0,
                 command=(top, 0.0), what='carriage stopped at the limit')
    print(f'\nat {top * 1000:.0f} mm/s the carriage stopped '
          f'{(carriage.position - 0.01) * 1e6:+.1f} um from the 10 mm limit')
    assert 0.01 - 100e-6 <= carriage.position <= 0.01 + 50e-6


def test_rpdo1_goes_to_each_drive_on_every_cycle_while_the_target_stands(rig):
    spy = can.Bus(interface='virtual', channel=rig.cfg.bus.channel)
    try:
        rig.hold(0.0, 0.0, 0.05)

        def trial():
            received(spy, 0.0)
            start, ids = time.monotonic(), [frame_id for frame_id, _ in received(spy, 0.3)]
            return ids, time.monotonic() - start - 0.3
        ids = timed(rig, trial)
        syncs = ids.count(cob_id.SYNC)
        assert syncs >= 20
        assert ids.count(cob_id.rpdo(1, 2)) >= syncs - 1
        assert ids.count(cob_id.rpdo(1, 3)) >= syncs - 1
    finally:
        spy.shutdown()


def test_mode_of_operation_left_by_the_drive_halts_both_axes(rig):
    rig.reach(U1, U2)
    rig.drives[1].set_mode(1)
    rig.wait_for(
        lambda: 'mode of operation 1' in rig.master.joint_state().drives['rotation'].fault,
        what='mode fault')
    rig.wait_for(lambda: rig.drives[0].state is State.QUICK_STOP_ACTIVE, what='insertion halted')
    assert not rig.master.joint_state().enabled
    rig.master.recover()                        # the set-up writes profile velocity mode again
    rig.reach(U1, U2)


def test_fault_reset_edge_is_sent_at_most_every_half_second(rig):
    rig.reach(U1, U2)
    insertion = rig.drives[0]
    insertion.set_fault_persistent(True)
    insertion.inject_fault(0x2310)
    rig.wait_for(lambda: insertion.state is State.FAULT, what='fault')
    edges = []
    insertion.network.subscribe(cob_id.rpdo(1, 2),
                                lambda can_id, data, stamp: edges.append(data[0] & 0x80))
    with pytest.raises(DriveError):
        rig.master.recover()                    # the drive stays in FAULT
    rises = sum(1 for a, b in zip(edges, edges[1:]) if b and not a) + bool(edges and edges[0])
    print(f'\n{rises} fault reset edges in a 2 s walk to OPERATION_ENABLED ({len(edges)} RPDOs)')
    assert 1 <= rises <= 5
    insertion.set_fault_persistent(False)
    rig.master.recover()
    rig.reach(U1, U2)


def test_identity_mismatch_fails_the_set_up_stops_the_drive_and_closes_it(rig_factory):
    rig = rig_factory(insertion={'vendor_id': 0x1234})
    with pytest.raises(DriveError, match='vendor id'):
        rig.master.enable()
    js = rig.master.joint_state()
    assert 'vendor id' in js.setup_error and 'vendor id' in js.drives['insertion'].setup
    # The NMT stop is a frame on the bus: the drive acts on it when its bus thread reads it.
    rig.wait_for(lambda: rig.drives[0].node.nmt.state == 'STOPPED', what='insertion NMT stopped')
    assert rig.drives[1].state is State.SWITCH_ON_DISABLED
    rig.master.close()
    time.sleep(2 * rig.cfg.insertion.consumer_heartbeat_timeout)
    assert all(d.state is State.SWITCH_ON_DISABLED for d in rig.drives)   # released: no fault


def test_set_up_with_late_sdo_answers_runs_beside_the_caller_and_reports_progress(rig_factory):
    rig = rig_factory()
    for d in rig.drives:
        d.set_sdo_delay(0.05)
    t0 = time.monotonic()
    assert rig.master.start_setup() is None
    assert time.monotonic() - t0 < 0.05
    assert rig.master.start_setup() == 'a set-up is already running'
    rig.wait_for(lambda: 'step 3/' in rig.master.joint_state().drives['insertion'].setup,
                 what='progress')
    assert rig.master.wait_setup() == ''
    took = time.monotonic() - t0
    print(f'\nset-up with SDO answers 50 ms late: {took:.2f} s')
    assert rig.master.joint_state().enabled
