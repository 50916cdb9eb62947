"""
The driver node as its own process, on a real python-can bus, against simulated CiA 402 drives.

A python-can-remote server (a subprocess, virtual channel, 127.0.0.1, a free
port) carries the CAN frames; the two simulated drives (SimDrive + DriveRunner)
live in the test process on their own remote connections, the driver node in
a process of its own with a parameters file naming the port. The test process
publishes the commands (or a child process does, where it is killed) and
watches the joint states, diagnostics and the drives themselves.

Timing figures are printed. Where they can, they are taken on clocks a stall
of this process does not shift: the frames' bus timestamps (set by the CAN
server) and the simulated drives' own time. Otherwise a trial the host
disturbed (the test's loop, the drives' runner, the command's RPDO or the
joint-state stream more than STALL late; the driver's SYNC) is repeated, as in
src/robot_driver/test, and a fault a host stall caused (a heartbeat judged lost)
before a trial is recovered with ~/recover; each is recorded against the
module's stall budget (``needle_testing.stalls``) and reported at its end.
"""
import contextlib
import math
from pathlib import Path
import signal
import socket
import subprocess
import sys
import threading
import time
import uuid

import can
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from needle_bringup import profiles
from needle_common import topics
from needle_common.conversions import sec_to_stamp, stamp_to_sec
from needle_common.param_files import merge
from needle_common.qos import STREAM
from needle_experiments.node_processes import NodeProcess, ros_env, wait_for
from needle_steering_msgs.msg import DriverStatus, NeedleCommand
from needle_testing.polling import poll
from needle_testing.stalls import budget_fixture, StallLedger
import pytest
from robot_driver import bus_config, cob_id
from robot_driver.can_bus import open_bus
from robot_driver.cia402 import State
from sensor_msgs.msg import JointState
from sim_plant.can_server import free_port, serve, server_process
from sim_plant.can_server import url as url_of
from sim_plant.drive_runner import DriveRunner
from sim_plant.sim_drive import EMCY_HEARTBEAT, SimDrive
from std_srvs.srv import Trigger
import yaml

U1, U2 = 0.005, 2 * math.pi          # 5 mm/s, one turn per second
LAG = 0.002                          # simulated shaft velocity lag [s]
STALL = 0.015                        # a host stall longer than this spoils a timing trial [s]
# joint states 100 Hz: a gap longer than this means the driver stalled [s]
JS_STALL = 0.03
ATTEMPTS = 4
#: Trials that host stalls may spoil in this module (each repeated, recorded and reported)
STALLS = StallLedger(budget=8)
stall_budget = budget_fixture(STALLS)
DDS_SLACK = 0.015                    # DDS and executor delivery, command in + joint state out [s]
#: Where a test is not about heartbeats: drives judged lost after 10 periods (not 3), and the
#: drives stop on 0.5 s (not 0.2 s) of master silence, so that a loaded 2-core host does not fault
#: them.
#: The following monitor judges after 0.3 s (not 0.1 s): a stall of the drives' runner in this
#: process
#: leaves their velocity behind the target during a ramp.
TOLERANT = {'bus': {'heartbeat_multiplier': 10.0},
            'insertion': {'consumer_heartbeat_timeout': 0.5, 'following_time': 0.3},
            'rotation': {'consumer_heartbeat_timeout': 0.5, 'following_time': 0.3}}
DRIVER = 'robot_driver'

COMMANDER = Path(__file__).with_name('command_source.py')


def near(values, goals, rel=0.01):
    return all(abs(v - g) <= rel * abs(g) for v, g in zip(values, goals))


def stopped(values, scale=(U1, U2), rel=0.01):
    return all(abs(v) <= rel * s for v, s in zip(values, scale))


@pytest.fixture
def can_url():
    """
    Yield the ws:// URL of a python-can-remote server, killed afterwards.

    The server: virtual channel, 127.0.0.1, free port.
    """
    with server_process('driver-node-' + uuid.uuid4().hex) as url:
        yield url


class Rig:
    """Simulated drives on the server, the driver node process, and the test's ROS side."""

    def __init__(self, test_node, domain_id, tmp_path, url, drive_bus=None, **overrides):
        """``drive_bus``: (interface, channel) the drives open instead of the remote ``url``."""
        raw = profiles.load('sim', DRIVER)
        self.params = merge(raw, merge({'bus': {'channel': url}}, overrides))
        self.cfg = bus_config.load({k: v for k, v in self.params.items() if k != 'autostart'})
        self.domain_id, self.tmp_path = domain_id, tmp_path
        b = self.cfg.bus
        interface, channel = drive_bus or ('remote', url)
        self.drives = [SimDrive(open_bus(interface, channel, b.bitrate), d.node_id, d.scaling, LAG)
                       for d in self.cfg.drives]
        self.runner = DriveRunner(self.drives).start()
        self.node = test_node.node
        self.joint_states = []           # (receipt time, JointState)
        self.diagnostics = []            # (receipt time, DiagnosticArray)
        self.driver_status = []          # (receipt time, DriverStatus)
        self.node.create_subscription(DriverStatus, topics.DRIVER_STATUS,
                                      lambda m: self.driver_status.append((time.monotonic(), m)),
                                      STREAM)
        self.node.create_subscription(JointState, topics.JOINT_STATES,
                                      lambda m: self.joint_states.append((time.monotonic(), m)),
                                      STREAM)
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS,
                                      lambda m: self.diagnostics.append((time.monotonic(), m)),
                                      STREAM)
        self.cmd_pub = self.node.create_publisher(NeedleCommand, topics.NEEDLE_COMMAND, STREAM)
        self._clients = {}
        self._command = None             # (u1, u2) the commanding thread sends, None: silent
        self.sent = []                   # (monotonic, wall clock) times of the thread's commands
        self._closing = False
        self._commander = threading.Thread(target=self._command_loop, daemon=True)
        self._commander.start()
        self.proc = None
        self.log = tmp_path / 'driver.log'

    # --- the driver process ---------------------------------------------------
    def start(self, wait_active=True):
        path = self.tmp_path / 'robot_driver.yaml'
        path.write_text(yaml.safe_dump({DRIVER: {'ros__parameters': self.params}}))
        self.proc = NodeProcess(DRIVER, 'driver_node', self.domain_id, params=path,
                                log_path=self.log)
        wait_for(lambda: self.cmd_pub.get_subscription_count() > 0 or not self.proc.alive(), 20,
                 what='driver command subscription')
        assert self.proc.alive(), self.log_text()
        if wait_active:
            end = time.monotonic() + 15
            while not all(d.state is State.OPERATION_ENABLED for d in self.drives):
                if any(d.state is State.FAULT for d in self.drives):     # a host stall at start-up
                    print(f'drive fault at start-up (host stall?): {self.drive_view()}; '
                          f'~/recover: {self.recover().message}')
                assert time.monotonic() < end, \
                    f'drives not enabled: {self.drive_view()}\n{self.log_text()}'
                time.sleep(0.01)
            self.wait(lambda: len(self.joint_states) > 10, 5, 'joint states')
        return self

    def log_text(self):
        return self.log.read_text(errors='replace') if self.log.exists() else ''

    def close(self):
        self._closing = True
        self._commander.join(1.0)
        code = self.proc.stop() if self.proc is not None else None
        self.runner.stop()
        for d in self.drives:
            d.close()
        return code

    # --- commands, services, waiting --------------------------------------------
    def command(self, u1, u2, stamp_offset=0.0):
        """
        Publish (u1, u2) at 100 Hz from now on (None: stop publishing).

        Each is stamped ``stamp_offset`` s after the time it is sent.
        """
        self._command = None if u1 is None else (u1, u2, stamp_offset)

    def _command_loop(self):
        due = time.monotonic()
        while not self._closing:
            cmd = self._command
            if cmd is not None:
                msg = NeedleCommand(u1=float(cmd[0]), u2=float(cmd[1]))
                msg.header.stamp = sec_to_stamp(time.time() + cmd[2])
                self.cmd_pub.publish(msg)
                self.sent.append((time.monotonic(), stamp_to_sec(msg.header.stamp)))
            due += 0.01
            time.sleep(max(0.0, due - time.monotonic()))

    def call(self, srv_type, name, request=None, timeout=10.0):
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.node.create_client(srv_type, name)
        assert client.wait_for_service(timeout_sec=20), f'no service {name}'
        future = client.call_async(request if request is not None else srv_type.Request())
        wait_for(future.done, timeout, what=f'{name} response')
        return future.result()

    def trigger(self, service):
        return self.call(Trigger, f'/{DRIVER}/{service}')

    def recover(self, attempts=3):
        """
        Call ``~/recover``; return its outcome, (success, message).

        The service answers at once; the set-up runs beside it. Repeated when the SDO set-up timed
        out (a stall of this host).
        """
        for _ in range(attempts):
            since = time.monotonic()
            res = self.trigger('recover')
            if not res.success:
                return res
            outcome = self.setup_outcome(since)
            if outcome.success or 'SDO' not in outcome.message:
                return outcome
            STALLS.record(f'~/recover: {outcome.message} (host stall?)')
        return outcome

    def setup_outcome(self, since, timeout=20.0):
        """
        Return the outcome of the set-up started at ``since``, from DriverStatus.

        Motion enabled, or the set-up failed.
        """
        def done():
            # the driver publishes 'set-up running' as a set-up starts; anything before it, even
            # received after ``since``, is an older outcome (a status sent just before the call)
            started = False
            for t, m in list(self.driver_status):
                if t < since:
                    continue
                started = started or 'set-up running' in m.reason
                if started and (m.motion_enabled or 'set-up failed' in m.reason and
                                'set-up running' not in m.reason):
                    return m
            return None
        self.wait(lambda: done() is not None, timeout, 'set-up outcome on DriverStatus')
        m = done()
        return Trigger.Response(success=m.motion_enabled, message=m.reason or 'motion enabled')

    def lifecycle_state(self):
        return self.call(GetState, f'/{DRIVER}/get_state').current_state.label

    def change_state(self, transition_id):
        return self.call(ChangeState, f'/{DRIVER}/change_state',
                         ChangeState.Request(transition=Transition(id=transition_id))).success

    def wait(self, predicate, timeout, what):
        try:
            wait_for(predicate, timeout, period=0.002, what=what)
        except TimeoutError:
            pytest.fail(f'timed out waiting for {what}; drives '
                        f'{self.drive_view()}\n{self.log_text()[-3000:]}')

    def drive_view(self):
        return [(d.state.name, round(d.velocity, 6)) for d in self.drives]

    def velocities(self):
        return [d.velocity for d in self.drives]

    def reported(self):
        """Velocities of the latest joint state."""
        return tuple(self.joint_states[-1][1].velocity) if self.joint_states else (math.nan,
                                                                                   math.nan)

    def move(self, u1=U1, u2=U2, timeout=5.0):
        """
        Command (u1, u2) until the drives run at it.

        A fault the host caused on the way is recovered.
        """
        self.command(u1, u2)
        self.wait_moving(u1, u2, timeout)

    def wait_moving(self, u1=U1, u2=U2, timeout=5.0):
        """
        Wait until the drives run at (u1, u2).

        A fault a host stall caused (lost heartbeat) is recovered on the way.
        """
        end = time.monotonic() + timeout
        while not near(self.velocities(), (u1, u2)):
            if any(d.state in (State.FAULT, State.QUICK_STOP_ACTIVE) for d in self.drives):
                STALLS.record('drives faulted or halted before the trial (host stall?): '
                              f'{self.drive_view()}; recovered')
                res = self.recover()
                assert res.success, res.message
            assert time.monotonic() < end, f'not moving at ({u1}, {u2}): {self.drive_view()}'
            time.sleep(0.005)

    def halt_here(self):
        """Stop commanding and wait for standstill (the watchdog)."""
        self.command(None, None)
        self.wait(lambda: stopped(self.velocities()), 2.0, 'standstill')

    def status(self, name, since=-math.inf):
        """Return the newest diagnostics status ``robot_driver: name`` received after ``since``."""
        for t, arr in reversed(list(self.diagnostics)):
            if t < since:
                break
            for s in arr.status:
                if s.name == f'robot_driver: {name}':
                    return s
        return None

    def wait_status(self, name, predicate, timeout=3.0, since=-math.inf):
        def ok():
            s = self.status(name, since)
            return s is not None and predicate(s)
        self.wait(ok, timeout, f'diagnostics {name!r}')
        return self.status(name, since)

    def js_gap(self, t0, t1):
        """Longest gap between joint states received in [t0, t1] (inf if fewer than two)."""
        times = [t for t, _ in list(self.joint_states) if t0 <= t <= t1]
        return max((b - a for a, b in zip(times, times[1:])), default=math.inf)

    def send_gap(self, t0, t1):
        times = [t for t, _ in list(self.sent) if t0 <= t <= t1]
        return max((b - a for a, b in zip(times, times[1:])), default=0.0)


def values(status):
    return {kv.key: kv.value for kv in status.values}


@pytest.fixture
def rig(test_node, domain_id, tmp_path, can_url):
    """
    Provide a factory of rigs: drives on the bus and the driver node, not started yet.

    ``rig(**param_overrides)``.
    """
    made = []

    def make(url=None, **overrides):
        made.append(Rig(test_node, domain_id, tmp_path, url or can_url, **overrides))
        return made[-1]
    yield make
    for r in made:
        code = r.close()
        print(r.log_text()[-2500:])
        assert code in (0, None, -signal.SIGKILL), f'driver exited with {code}'


def timed(rig, trial):
    """
    Run ``trial()`` -> (figures, worst gap of its own loop, (t0, t1)) until undisturbed.

    Return its figures. A gap in the joint states received in [t0, t1] (the driver or DDS
    stalled) also spoils the trial.
    """
    for _ in range(ATTEMPTS):
        rig.runner.step_lateness()
        figures, gap, (t0, t1) = trial()
        late = max(gap, rig.runner.step_lateness(), rig.send_gap(t0, t1) - 0.01)
        js_gap = rig.js_gap(t0, t1)
        if late <= STALL and js_gap <= JS_STALL:
            return figures
        STALLS.record(f'trial disturbed (host stall: {late * 1000:.0f} ms here, joint states '
                      f'{js_gap * 1000:.0f} ms apart)')
    pytest.fail('host too loaded: every trial stalled')


# --- tests ---------------------------------------------------------------------
def insertion_targets(r):
    """Return a list that gets (bus time, target counts) of every insertion RPDO1 on the bus."""
    rpdos = []
    r.drives[0].network.subscribe(
        cob_id.rpdo(1, r.cfg.insertion.node_id),
        lambda can_id, data, stamp: rpdos.append(
            (stamp, int.from_bytes(bytes(data[2:6]), 'little', signed=True))))
    return rpdos


def test_starts_active_with_both_drives_enabled_and_reports_it(rig):
    r = rig(**TOLERANT).start()
    assert r.lifecycle_state() == 'active'
    assert all(d.state is State.OPERATION_ENABLED for d in r.drives)
    ok = r.wait_status('command path', lambda s: s.level == DiagnosticStatus.OK,
                       since=time.monotonic())
    assert values(ok)['lifecycle'] == 'active' and values(ok)['motion_enabled'] == 'True'
    for name in ('insertion drive', 'rotation drive'):
        drive = r.status(name)
        assert drive.level == DiagnosticStatus.OK and values(drive)['state'] == 'OPERATION_ENABLED'
        assert values(drive)['nmt'] == 'OPERATIONAL' and values(drive)['heartbeat_ok'] == 'True'


def test_one_joint_state_per_sync_at_the_sync_rate_in_order(rig):
    """
    Joint states and the rotation drive's feedback TPDO2s, both counted by bus time.

    A stall of this process does not shift bus time.
    """
    r = rig(**TOLERANT).start()
    tpdos = []
    r.drives[0].network.subscribe(cob_id.tpdo(2, r.cfg.rotation.node_id),
                                  lambda can_id, data, stamp: tpdos.append(stamp))

    def window():
        t0 = time.time() + 0.05
        t1 = t0 + 1.0
        r.wait(lambda: r.joint_states
               and stamp_to_sec(r.joint_states[-1][1].header.stamp) > t1 + 0.05, 5.0,
               'a second of joint states')
        received = [(t, m) for t, m in list(r.joint_states)
                    if t0 <= stamp_to_sec(m.header.stamp) < t1]
        n_tpdo = len([s for s in tpdos if t0 <= s < t1])
        # one joint state per SYNC
        assert abs(len(received) - n_tpdo) <= 2, (len(received), n_tpdo)
        return received
    # the SYNC rate is the master's: a host that starves it spoils a window
    for _ in range(ATTEMPTS):
        received = window()
        if len(received) >= 90:
            break
        STALLS.record(f'SYNC at {len(received)} Hz: the host starved the master')
    rate = len(received)
    t_rx, js = r.joint_states[-1]
    age = time.time() - stamp_to_sec(js.header.stamp) - (time.monotonic() - t_rx)
    print(f'\njoint states at {rate:.1f} Hz by bus time, one per SYNC (nominal '
          f'{1 / r.cfg.bus.sync_period:.0f} Hz); the latest stamped {age * 1000:.1f} ms before '
          'receipt')
    assert 90 <= rate <= 105
    stamps = [stamp_to_sec(m.header.stamp) for _, m in received]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))


def test_reaches_the_commanded_speed_within_the_acceleration_bound(rig):
    r = rig(**TOLERANT).start()
    rpdos = insertion_targets(r)
    bounds = [u / d.limits.max_acceleration + 5 * LAG + 2 * r.cfg.bus.sync_period + DDS_SLACK
              for u, d in zip((U1, U2), r.cfg.drives)]

    def trial():
        r.halt_here()
        r.runner.step_lateness()                    # judged from here on
        n, n_sent = len(r.joint_states), len(r.sent)
        begin = time.monotonic()
        r.command(U1, U2)
        reached = [None, None]

        def there():
            for t, m in r.joint_states[n:]:
                for i, goal in enumerate((U1, U2)):
                    if reached[i] is None and near([m.velocity[i]], [goal]):
                        reached[i] = t
            return None not in reached
        end, gap = poll(there, begin, 2.0)
        start, wall_start = r.sent[n_sent]          # the first command of (U1, U2)
        first_rpdo = next((f for f, c in list(rpdos) if f >= wall_start - 0.0005 and c), math.inf)
        # the command path stalled (figure measured by the RPDO latency test)
        if first_rpdo - wall_start > STALL:
            gap = math.inf
        return [t - start for t in reached], gap, (begin, end)

    reached = timed(r, trial)
    print(f'5 mm/s reached and reported after {reached[0] * 1000:.1f} ms (bound '
          f'{bounds[0] * 1000:.1f}), 2 pi rad/s after {reached[1] * 1000:.1f} ms (bound '
          f'{bounds[1] * 1000:.1f})')
    assert reached[0] <= bounds[0] and reached[1] <= bounds[1]
    time.sleep(0.1)
    assert near(r.reported(), (U1, U2)) and near(r.velocities(), (U1, U2))


def test_a_command_reaches_the_bus_as_an_rpdo_within_5_ms_at_the_median(rig):
    """Command published -> its RPDO on the bus (the frame's bus time, as the drive got it)."""
    r = rig(**TOLERANT).start()
    rpdos = insertion_targets(r)
    r.move()
    r.command(None, None)
    sent = []
    for i in range(150):
        u1 = U1 + (i % 2) * 1e-4                    # every command changes the target: a new RPDO
        msg = NeedleCommand(u1=u1, u2=U2)
        t = time.time()
        msg.header.stamp = sec_to_stamp(t)
        r.cmd_pub.publish(msg)
        sent.append((t, r.cfg.insertion.scaling.to_counts(u1)))
        time.sleep(0.01)
    time.sleep(0.1)
    latency = []
    for t, counts in sent:
        frame = next((f for f, c in rpdos if f >= t - 0.0005 and c == counts), None)
        if frame is not None:
            latency.append(max(0.0, frame - t))
    latency.sort()
    p50, p99 = latency[len(latency) // 2], latency[int(0.99 * (len(latency) - 1))]
    print(f'command -> RPDO on the bus over {len(latency)} commands: p50 {p50 * 1000:.2f} ms, '
          f'p99 {p99 * 1000:.2f} ms, max {latency[-1] * 1000:.2f} ms')
    assert len(latency) >= 0.95 * len(sent) and p50 < 0.005


def test_killed_commander_both_axes_stop_within_150_ms_of_its_last_command(rig):
    """
    Measured per drive as the command's way to the bus plus the drive's stop.

    That is (bus time of the zero-target RPDO - wall time of the last command) + drive time
    from that RPDO to below 1 % of speed: neither part is shifted by a stall of this process. A
    trial in which the driver's SYNC stalled is repeated.
    """
    r = rig(**TOLERANT).start()
    timeout = r.cfg.command_timeout
    # per drive: (bus time, drive time) of RPDOs with target 0
    zeros, syncs = {0: [], 1: []}, []
    for i, d in enumerate(r.drives):
        d.network.subscribe(
            cob_id.rpdo(1, r.cfg.drives[i].node_id),
            lambda can_id, data, stamp, i=i, d=d: zeros[i].append((stamp, d.time))
            if not int.from_bytes(bytes(data[2:6]), 'little', signed=True) else None)
    r.drives[0].network.subscribe(cob_id.SYNC, lambda can_id, data, stamp: syncs.append(stamp))

    def trial():
        child = subprocess.Popen([sys.executable, str(COMMANDER), str(U1), str(U2)],
                                 env=ros_env(r.domain_id),
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        last = []
        reader = threading.Thread(target=lambda: last.extend(float(x) for x in child.stdout
                                                             if x[0].isdigit()),
                                  daemon=True)
        try:
            assert child.stdout.readline().strip() == 'ready', child.stderr.read()
            reader.start()
            r.wait_moving(timeout=10)
            time.sleep(0.3)
            child.send_signal(signal.SIGKILL)
            killed = time.time()
            child.wait()
            reader.join(2.0)
            t_last = last[-1]                   # wall clock of the last command sent
            stop_sim = [None, None]

            def both():
                for i, (d, u) in enumerate(zip(r.drives, (U1, U2))):
                    if stop_sim[i] is None and abs(d.velocity) <= 0.01 * u:
                        stop_sim[i] = d.time
                return None not in stop_sim
            poll(both, time.monotonic(), 2.0)
            if any(d.state is not State.OPERATION_ENABLED for d in r.drives):
                # stopped by a fault a host stall caused, not the watchdog
                return None
            stops = []
            for i in (0, 1):
                bus_zero, sim_zero = next(z for z in zeros[i] if z[0] > t_last)
                stops.append((bus_zero - t_last + stop_sim[i] - sim_zero, bus_zero - t_last))
            window = sorted(t for t in syncs
                            if t_last - 0.05 <= t <= max(z[0]
                                                         for z in (zeros[0][-1], zeros[1][-1])))
            sync_gap = max((b - a for a, b in zip(window, window[1:])), default=math.inf)
            if sync_gap > r.cfg.bus.sync_period + STALL:
                STALLS.record(f'trial disturbed: the driver stalled ({sync_gap * 1000:.0f} ms '
                              'between SYNCs)')
                return None
            return max(stops), killed - t_last
        finally:
            child.kill()
            child.wait()

    for _ in range(2 * ATTEMPTS):          # a trial takes 2 s or so
        if (figures := trial()) is not None:
            break
    else:
        pytest.fail('host too loaded: every trial stalled')
    (stop, zero_target), kill_lag = figures
    print(f'\ncommanding process killed: both drives below 1 % of speed {stop * 1000:.1f} ms '
          f'after its last command (zero target on the bus after {zero_target * 1000:.1f} ms; '
          f'watchdog {timeout * 1000:.0f} ms; killed {kill_lag * 1000:.1f} ms after that command)')
    assert timeout <= stop <= 0.150
    # the watchdog zeroes, it does not disable
    assert r.drives[0].state is State.OPERATION_ENABLED
    warn = r.wait_status('command path',
                         lambda s: s.level == DiagnosticStatus.WARN and 'watchdog' in s.message)
    assert int(values(warn)['watchdog_stops_total']) >= 1


def test_killed_driver_drives_stop_on_the_lost_heartbeat(rig):
    r = rig(bus={'heartbeat_multiplier': 10.0}).start()      # the drives' 0.2 s consumer timeout
    # drive time of each master heartbeat received
    heartbeats = []
    r.drives[0].network.subscribe(cob_id.heartbeat(r.cfg.bus.master_node_id),
                                  lambda *_: heartbeats.append(r.drives[0].time))
    r.move()
    time.sleep(0.2)
    assert near(r.velocities(), (U1, U2)), r.drive_view()
    r.proc.kill()
    killed, killed_sim = time.monotonic(), r.drives[0].time
    at_stop = []
    t_stop, _ = poll(lambda: stopped(r.velocities()) and not at_stop.append(r.drives[0].time),
                     killed, 2.0)
    stop, stop_sim = t_stop - killed, at_stop[0] - killed_sim
    after_heartbeat = at_stop[0] - heartbeats[-1]
    timeout = r.cfg.insertion.consumer_heartbeat_timeout
    print(f'\ndriver killed: both drives below 1 % of speed after {stop_sim * 1000:.1f} ms of '
          f'drive time ({stop * 1000:.1f} ms wall clock), {after_heartbeat * 1000:.1f} ms after '
          f'the last master heartbeat (consumer heartbeat timeout {timeout * 1000:.0f} ms, master '
          f'heartbeat every {r.cfg.bus.master_heartbeat_period * 1000:.0f} ms)')
    # the drives' clock: a stall of this process slows it down rather than the physics
    assert timeout <= after_heartbeat <= timeout + 0.05
    assert stop_sim <= timeout + 0.05
    r.wait(lambda: all(d.state is State.FAULT for d in r.drives), 1.0, 'drives in FAULT')
    assert [d.node.sdo[0x603F].raw for d in r.drives] == [EMCY_HEARTBEAT] * 2


def test_emcy_fault_stops_both_axes_is_reported_and_recovered(rig):
    r = rig(**TOLERANT).start()
    r.move()
    insertion, rotation = r.drives
    t_fault = time.monotonic()
    insertion.inject_fault(0x2310)
    r.wait(lambda: rotation.state is State.QUICK_STOP_ACTIVE, 1.0, 'rotation halted')
    r.wait(lambda: stopped(r.velocities()), 1.0, 'both axes stopped')
    print(f'\nEMCY: both axes below 1 % of speed {(time.monotonic() - t_fault) * 1000:.1f} ms '
          'after the fault')
    time.sleep(0.2)
    # commands go on: nothing moves
    assert stopped(r.velocities()) and insertion.state is State.FAULT
    err = r.wait_status('insertion drive', lambda s: s.level == DiagnosticStatus.ERROR and
                        values(s)['state'] == 'FAULT', since=t_fault)
    assert (
        'EMCY' in err.message and values(err)['emcy'] == '0x2310'
        and values(err)['state'] == 'FAULT')
    # halted, no fault
    assert r.status('rotation drive', since=t_fault).level == DiagnosticStatus.WARN
    assert r.status('command path', since=t_fault).level == DiagnosticStatus.WARN
    refused = r.trigger('enable')
    assert not refused.success and 'recover' in refused.message, refused.message
    res = r.recover()
    assert res.success, res.message
    print(f'~/recover: {res.message}')
    assert all(d.state is State.OPERATION_ENABLED for d in r.drives)
    r.move()                                                        # motion possible again
    ok = r.wait_status('insertion drive', lambda s: s.level == DiagnosticStatus.OK,
                       since=time.monotonic())
    assert values(ok)['emcy'] == '' and values(ok)['fault'] == ''


def test_speed_limit_clamped_non_finite_and_stale_refused_halt_and_enable(rig):
    r = rig(**TOLERANT).start()
    limits = (r.cfg.insertion.limits.max_velocity, -r.cfg.rotation.limits.max_velocity)
    t0 = time.monotonic()
    r.command(0.05, -30.0)                                          # 2.5x and 2.4x the limits
    r.wait(lambda: near(r.reported(), limits) and near(r.velocities(), limits), 3.0,
           'speed at the limits')
    time.sleep(0.2)
    assert near(r.reported(), limits)
    warn = r.wait_status('command path',
                         lambda s: s.level == DiagnosticStatus.WARN and 'clamped' in s.message,
                         since=t0)
    assert int(values(warn)['clamped_total']) > 0
    print(f'\nclamped to {limits}; diagnostics: {warn.message}')
    assert 'exceeds the speed limits' in r.log_text()

    r.move()
    t_nan = time.monotonic()
    r.command(math.nan, U2)                                         # refused: zero
    r.wait(lambda: stopped(r.velocities()), 1.0, 'stop on a non-finite command')
    print(f'non-finite command: both axes below 1 % after {(time.monotonic() - t_nan) * 1000:.1f} '
          'ms')
    warn = r.wait_status('command path', lambda s: 'refused non finite' in s.message, since=t_nan)
    assert int(values(warn)['refused_non_finite_total']) > 0

    # a command stamped more than command_timeout from the driver's clock, either way, is refused
    for offset in (-3 * r.cfg.command_timeout, 3 * r.cfg.command_timeout):
        r.move()
        t_stale = time.monotonic()
        r.command(U1, U2, stamp_offset=offset)
        r.wait(lambda: stopped(r.velocities()), 1.0, f'stop on commands stamped {offset:+.2f} s')
        time.sleep(0.2)
        assert stopped(r.velocities()), r.drive_view()
        warn = r.wait_status('command path', lambda s: 'refused stale' in s.message,
                             since=t_stale)
        print(f'commands stamped {offset:+.2f} s: stopped, {warn.message}')
    assert int(values(warn)['refused_stale_total']) > 0
    assert 'refused (limit' in r.log_text()

    r.move()
    res = r.trigger('halt')
    assert res.success, res.message
    r.wait(lambda: stopped(r.velocities()), 1.0, 'halt')
    assert all(d.state is State.QUICK_STOP_ACTIVE for d in r.drives)
    time.sleep(0.2)
    # commands go on: halted stays halted
    assert stopped(r.velocities())
    t_enable = time.monotonic()
    res = r.trigger('enable')
    assert res.success, res.message
    outcome = r.setup_outcome(t_enable)
    assert outcome.success, outcome.message
    r.move()


def test_enable_while_moving_stops_the_drives_before_its_set_up(rig):
    """The set-up takes the drives out of the master's watch: they must not be left moving."""
    r = rig(**TOLERANT).start()
    r.move()
    t_enable = time.monotonic()
    res = r.trigger('enable')
    assert res.success, res.message
    r.wait(lambda: stopped(r.velocities()), 1.0, 'both axes stopped by the enable')
    print('\n~/enable while moving: both axes below 1 % after '
          f'{(time.monotonic() - t_enable) * 1000:.0f} ms')
    outcome = r.setup_outcome(t_enable)
    assert outcome.success, outcome.message
    r.move()


def test_lifecycle_services_no_motion_outside_active(rig):
    r = rig(autostart=False, **TOLERANT).start(wait_active=False)
    assert r.lifecycle_state() == 'unconfigured'
    r.command(U1, U2)
    assert r.change_state(Transition.TRANSITION_CONFIGURE)
    assert r.lifecycle_state() == 'inactive'
    time.sleep(0.5)
    assert stopped(r.velocities()) and all(d.state is State.SWITCH_ON_DISABLED for d in r.drives)
    assert r.change_state(Transition.TRANSITION_ACTIVATE)
    assert r.lifecycle_state() == 'active'
    r.move()
    assert r.change_state(Transition.TRANSITION_DEACTIVATE)
    r.wait(lambda: stopped(r.velocities()), 1.0, 'stop on deactivate')
    time.sleep(0.3)
    assert stopped(r.velocities()), r.drive_view()                  # commands go on: ignored
    assert r.wait_status('command path',
                         lambda s: 'inactive' in s.message).level == DiagnosticStatus.WARN
    assert not r.trigger('enable').success
    assert r.change_state(Transition.TRANSITION_CLEANUP)
    assert r.lifecycle_state() == 'unconfigured'
    assert all(d.state is State.SWITCH_ON_DISABLED for d in r.drives)
    assert (r.change_state(Transition.TRANSITION_CONFIGURE)
            and r.change_state(Transition.TRANSITION_ACTIVATE))
    r.move()


def test_sigint_mid_motion_stops_and_disables_the_drives(rig):
    r = rig(**TOLERANT).start()
    r.move()
    t_int = time.monotonic()
    code = r.proc.stop(signal.SIGINT)
    t_exit = time.monotonic() - t_int
    assert code == 0, r.log_text()
    assert stopped(r.velocities()), r.drive_view()
    assert all(d.state is State.SWITCH_ON_DISABLED for d in r.drives), r.drive_view()
    # past the drives' consumer heartbeat timeout: released, no fault
    time.sleep(0.7)
    assert all(d.state is State.SWITCH_ON_DISABLED for d in r.drives), r.drive_view()
    print(f'\nSIGINT: drives stopped and disabled, process exited 0 after {t_exit * 1000:.0f} ms')
    assert 'master closed' in r.log_text()


@pytest.mark.parametrize('overrides, name', [
    ({'insertion': {'pitch': 0.0}}, 'insertion.pitch'),
    ({'rotation': {'node_id': 2}}, 'rotation.node_id'),
    ({'bus': {'interface': 'no_such_can'}}, 'bus.interface'),
], ids=['zero pitch', 'duplicate node id', 'unknown interface'])
def test_invalid_configuration_is_refused_by_name(overrides, name, domain_id, tmp_path):
    raw = profiles.load('sim', DRIVER)
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump({DRIVER: {'ros__parameters': merge(raw, overrides)}}))
    node = NodeProcess(DRIVER, 'driver_node', domain_id, params=path)
    code = node.proc.wait(30)
    out = node.output()
    print(f'\n{out.strip()}')
    assert code == 2, out
    assert f"parameter '{name}'" in out, out


# --- fail-safe against a misbehaving drive or bus --------------------------------------------
CW_QUICK_STOP = 0x02
TARGET = (0x60FF, 0)
CONTROLWORD = (0x6040, 0)


def latest_status(r, since):
    """Return the newest DriverStatus received after ``since``, or None."""
    return next((m for t, m in reversed(list(r.driver_status)) if t >= since), None)


def wait_reason(r, text, since, timeout=3.0):
    """Wait for a DriverStatus after ``since`` whose reason holds ``text``; its receipt time."""
    def seen():
        return next((t for t, m in list(r.driver_status) if t >= since and text in m.reason), None)
    r.wait(lambda: seen() is not None, timeout, f'DriverStatus reason {text!r}')
    return seen()


def first_applied(drive, after, predicate=lambda values: True):
    """Monotonic time and values of the first RPDO ``drive`` applied after ``after``."""
    return next(((t, v) for _, t, v in list(drive.rpdos_applied) if t >= after and predicate(v)),
                (None, None))


def test_lost_rpdos_the_drive_follows_the_current_command_within_two_sync_periods(rig):
    """
    0.3 s of lost RPDOs while the watchdog zeroes the command.

    The insertion drive runs on, the following monitor halts both axes, and the first RPDO after
    the window (the master's current command: quick stop, zero) reaches the drive within 2 SYNC
    periods of its end.
    """
    r = rig(bus={'heartbeat_multiplier': 10.0}, insertion={'following_time': 0.1},
            rotation={'following_time': 0.1}).start()        # the rig's monitor timing
    insertion, rotation = r.drives
    r.move()
    end = insertion.drop_rpdos(0.3)
    t_stop = time.monotonic()
    r.command(None, None)                   # the watchdog zeroes the targets 0.1 s later: lost
    t_trip = wait_reason(r, 'following error', t_stop, timeout=2.0)
    assert t_trip < end, 'the monitor tripped after the window'
    r.wait(lambda: first_applied(insertion, end)[0] is not None, 2.0, 'an RPDO after the window')
    t_first, cw_target = first_applied(insertion, end)
    lag = t_first - end
    r.wait(lambda: stopped(r.velocities()), 1.0, 'both axes stopped')
    print(f'\nRPDOs lost for 0.3 s: following error reported {(t_trip - t_stop) * 1000:.0f} ms '
          'after the last command; the first RPDO after the window reached the drive '
          f'{lag * 1000:.1f} ms after its end (SYNC every {r.cfg.bus.sync_period * 1000:.0f} ms), '
          'carrying the quick stop')
    assert lag <= 2 * r.cfg.bus.sync_period
    assert cw_target[CONTROLWORD] == CW_QUICK_STOP and cw_target[TARGET] == 0
    assert insertion.state is State.QUICK_STOP_ACTIVE and rotation.state is State.QUICK_STOP_ACTIVE
    err = r.wait_status('insertion drive', lambda s: s.level == DiagnosticStatus.ERROR,
                        since=t_stop)
    assert 'following error' in err.message
    assert not latest_status(r, t_trip).motion_enabled


def test_a_foreign_rpdo_is_overwritten_within_two_sync_periods(rig, can_url):
    r = rig(**TOLERANT).start()
    insertion = r.drives[0]
    r.move()
    foreign_counts = r.cfg.insertion.scaling.to_counts(3 * U1)
    own_counts = r.cfg.insertion.scaling.to_counts(U1)
    rogue = can.Bus(interface='remote', channel=can_url)
    try:
        lags = []
        for _ in range(5):
            t0 = time.monotonic()
            rogue.send(can.Message(arbitration_id=cob_id.rpdo(1, r.cfg.insertion.node_id),
                                   is_extended_id=False, data=(0x0F).to_bytes(2, 'little') +
                                   foreign_counts.to_bytes(4, 'little', signed=True)))
            r.wait(lambda: first_applied(insertion, t0, lambda v: v[TARGET] == foreign_counts)[0],
                   1.0, 'the foreign RPDO applied')
            t_foreign, _ = first_applied(insertion, t0, lambda v: v[TARGET] == foreign_counts)
            r.wait(lambda: first_applied(insertion, t_foreign,
                                         lambda v: v[TARGET] == own_counts)[0],
                   1.0, 'the master RPDO applied')
            lags.append(first_applied(insertion, t_foreign, lambda v: v[TARGET] == own_counts)[0]
                        - t_foreign)
            time.sleep(0.05)
    finally:
        rogue.shutdown()
    print(f'\nforeign RPDO1 (3x the command) overwritten by the master after '
          f'{", ".join(f"{x * 1000:.1f}" for x in lags)} ms (SYNC every '
          f'{r.cfg.bus.sync_period * 1000:.0f} ms)')
    assert max(lags) <= 2 * r.cfg.bus.sync_period
    assert near(r.velocities(), (U1, U2))


def test_a_rogue_sender_of_rpdos_trips_the_following_monitor_and_is_reported(rig, can_url):
    r = rig(**TOLERANT).start()
    r.move()
    foreign = (0x0F).to_bytes(2, 'little') + \
        r.cfg.insertion.scaling.to_counts(3 * U1).to_bytes(4, 'little', signed=True)
    rogue = can.Bus(interface='remote', channel=can_url)
    t0 = time.monotonic()
    try:
        while time.monotonic() - t0 < 1.5 and not (
                latest_status(r, t0) and 'following error' in latest_status(r, t0).reason):
            rogue.send(can.Message(arbitration_id=cob_id.rpdo(1, r.cfg.insertion.node_id),
                                   is_extended_id=False, data=foreign))
            time.sleep(0.001)
    finally:
        rogue.shutdown()
    t_trip = wait_reason(r, 'following error', t0, timeout=1.0)
    print(f'\nrogue RPDO1 every ms: following error, both axes halted, {(t_trip - t0) * 1000:.0f} '
          f'ms after it began (following time {r.cfg.insertion.following_time} s)')
    r.wait(lambda: all(d.state is State.QUICK_STOP_ACTIVE for d in r.drives), 1.0, 'both halted')
    err = r.wait_status('insertion drive', lambda s: s.level == DiagnosticStatus.ERROR, since=t0)
    assert 'following error' in err.message


def test_a_mode_change_mid_run_halts_both_axes_within_100_ms(rig):
    r = rig(**TOLERANT).start()
    insertion, rotation = r.drives

    def trial():
        r.move()
        t0 = time.monotonic()
        # profile position: the rotation leaves the commanded speed
        rotation.set_mode(1)
        t_still, gap = poll(lambda: stopped(r.velocities()), t0, 1.0)
        r.wait(lambda: first_applied(insertion, t0, lambda v: v[CONTROLWORD] == CW_QUICK_STOP)[0],
               1.0, 'quick stop on the insertion drive')
        t_halt, _ = first_applied(insertion, t0, lambda v: v[CONTROLWORD] == CW_QUICK_STOP)
        err = r.wait_status('rotation drive', lambda s: s.level == DiagnosticStatus.ERROR,
                            since=t0)
        assert 'mode of operation 1' in err.message, err.message
        reason = latest_status(r, t0).reason
        rotation.set_mode(3)
        res = r.recover()
        assert res.success, res.message
        return (t_halt - t0, t_still - t0, reason), gap, (t0, t_still)

    halt, still, reason = timed(r, trial)
    print(f'\nmode of operation changed by the rotation drive: quick stop on the insertion drive '
          f'{halt * 1000:.1f} ms after, both axes below 1 % of speed after {still * 1000:.1f} ms; '
          f'DriverStatus: {reason}')
    assert halt <= 0.1 and still <= 0.1
    assert 'rotation' in reason and 'mode of operation' in reason


def test_sdo_answers_200_ms_late_keep_status_at_rate_and_services_answer_within_100_ms(rig):
    """
    Every service answers at once while SDOs come 200 ms late; the status keeps its rate.

    Each service's client is used once first, so that DDS discovery of its reply path is not
    in the figures; then the drives answer SDOs 200 ms late and a recover's set-up takes seconds,
    during which every service answers at once and the status goes on at its rate.
    """
    r = rig(**TOLERANT).start()
    for service in ('halt', 'enable', 'recover'):
        since = time.monotonic()
        assert r.trigger(service).success
        if service != 'halt':
            assert r.setup_outcome(since).success
    for d in r.drives:
        d.set_sdo_delay(0.2)
    t_start = time.monotonic()
    assert r.trigger('recover').success
    r.wait_status('insertion drive', lambda s: 'set-up step' in s.message, timeout=10.0,
                  since=t_start)
    answers = []
    for service in ('enable', 'recover', 'halt'):
        if service == 'halt':
            r.wait(lambda: latest_status(r, time.monotonic() - 0.2) is not None, 2.0, 'status')
        t0 = time.monotonic()
        res = r.trigger(service)
        answers.append((service, time.monotonic() - t0, res.success, res.message))
    # the halt stopped that set-up (after the SDO in flight): an enable starts another,
    # answered at once as well
    wait_reason(r, 'set-up stopped', t_start, timeout=2.0)
    t_rec = time.monotonic()
    res = r.trigger('enable')
    answers.append(('enable', time.monotonic() - t_rec, res.success, res.message))
    outcome = r.setup_outcome(t_rec, timeout=30.0)
    took = time.monotonic() - t_rec
    t_end = time.monotonic()
    diag = [t for t, _ in list(r.diagnostics) if t_start <= t <= t_end]
    status = [t for t, _ in list(r.driver_status) if t_start <= t <= t_end]
    diag_gap = max(b - a for a, b in zip(diag, diag[1:]))
    status_gap = max(b - a for a, b in zip(status, status[1:]))
    for name, dt, ok, msg in answers:
        print(f'~/{name} answered in {dt * 1000:.1f} ms: {ok} {msg}')
    print(f'set-up with SDO answers 200 ms late: {took:.1f} s; meanwhile /diagnostics at most '
          f'{diag_gap:.2f} s apart (period 1 s), DriverStatus at most {status_gap * 1000:.0f} ms '
          '(period 100 ms)')
    assert all(dt <= 0.1 for _, dt, _, _ in answers)
    assert not answers[0][2] and 'running' in answers[0][3]     # enable: refused, a set-up runs
    assert answers[2][2] and answers[3][2]                       # halt, then enable: accepted
    assert outcome.success, outcome.message
    assert diag_gap <= 1.3 and status_gap <= 0.3
    assert all(d.state is State.OPERATION_ENABLED for d in r.drives)


def test_a_failed_set_up_leaves_the_drive_stopped_reported_and_released_at_shutdown(rig):
    r = rig(insertion={'vendor_id': 0x1234, 'consumer_heartbeat_timeout': 0.5},
            bus={'heartbeat_multiplier': 10.0})
    t0 = time.monotonic()
    r.start(wait_active=False)
    t_failed = wait_reason(r, 'vendor id', t0, timeout=10.0)
    err = r.wait_status('insertion drive', lambda s: s.level == DiagnosticStatus.ERROR, since=t0)
    print(f'\nset-up failed and reported {(t_failed - t0):.2f} s after the start: {err.message}')
    assert 'vendor id' in err.message
    insertion, rotation = r.drives
    r.wait(lambda: insertion.node.nmt.state == 'STOPPED', 2.0, 'insertion drive NMT stopped')
    assert rotation.state is State.SWITCH_ON_DISABLED
    n = len(r.joint_states)
    r.wait(lambda: len(r.joint_states) > n + 10, 2.0, 'joint states of the rotation drive')
    assert list(r.joint_states[-1][1].name) == [topics.ROTATION_JOINT]
    assert r.proc.stop(signal.SIGINT) == 0
    time.sleep(0.7)                         # past the consumer heartbeat timeout: released
    assert all(d.state is State.SWITCH_ON_DISABLED for d in r.drives), r.drive_view()


class ThreadServer:
    """
    A CAN server in this process on a fixed port, serving the drives' virtual channel.

    ``kill()`` drops it with every connection, ``start()`` brings it back on the same port.
    """

    def __init__(self):
        self.channel = 'fail-' + uuid.uuid4().hex
        self.port = free_port()
        self.server = None

    def start(self):
        self.server = serve(self.port, self.channel)
        return self

    def kill(self):
        """Drop every connection, then the server; the time the connections dropped."""
        server, self.server = self.server, None
        for client in list(server.clients):
            with contextlib.suppress(OSError):
                client._ws.socket.shutdown(socket.SHUT_RDWR)
            with contextlib.suppress(OSError):
                client._ws.socket.close()
        killed = time.monotonic()
        server.shutdown()
        server.server_close()
        return killed


def test_the_can_server_killed_is_reported_within_a_heartbeat_period_and_reconnected(rig):
    server = ThreadServer().start()
    try:
        r = rig(url=url_of(server.port), drive_bus=('virtual', server.channel), **TOLERANT).start()
        r.move()
        t_kill = server.kill()
        t_lost = wait_reason(r, 'CAN bus lost', t_kill, timeout=2.0)
        detect = t_lost - t_kill
        err = r.wait_status('command path', lambda s: s.level == DiagnosticStatus.ERROR,
                            since=t_kill)
        assert 'CAN bus lost' in err.message
        r.wait(lambda: stopped(r.velocities()), 2.0, 'drives stopped (master heartbeat lost)')
        time.sleep(1.0)
        assert r.proc.alive()
        res = r.trigger('recover')
        assert not res.success and 'bus lost' in res.message
        t_back = time.monotonic()
        server.start()

        r.wait_status('command path', lambda s: values(s)['bus'] == 'ok', timeout=5.0,
                      since=t_back)
        back = time.monotonic() - t_back
        for name in ('insertion drive', 'rotation drive'):      # heard again
            r.wait_status(name, lambda s: values(s)['heartbeat_ok'] == 'True', since=t_back)
        res = r.recover()
        assert res.success, res.message
        r.move()
        print(f'\nCAN server killed: bus loss on DriverStatus {detect * 1000:.1f} ms later '
              f'(master heartbeat {r.cfg.bus.master_heartbeat_period * 1000:.0f} ms); server '
              f'back: reconnected within {back:.2f} s (reconnect period '
              f'{r.cfg.bus.reconnect_period} s); recovered and moving')
        assert detect <= r.cfg.bus.master_heartbeat_period + DDS_SLACK
    finally:
        if server.server is not None:
            server.kill()


def test_a_feedback_frame_too_short_to_decode_is_logged_by_the_node(rig, can_url):
    r = rig(**TOLERANT).start()
    rogue = can.Bus(interface='remote', channel=can_url)
    try:
        rogue.send(can.Message(arbitration_id=cob_id.tpdo(2, r.cfg.insertion.node_id),
                               is_extended_id=False, data=b'\x01\x02'))
    finally:
        rogue.shutdown()

    def logged():
        return [line for line in r.log_text().splitlines()
                if '[robot_driver]:' in line and 'data size' in line]
    r.wait(lambda: logged(), 3.0, 'the decode error in the ROS log')
    print(f'\n{logged()[0]}')
    assert r.proc.alive()
