"""
CANopen master of the insertion and rotation drives (CiA 402, profile velocity mode).

One cycle thread produces SYNC (the drives answer with their feedback
TPDOs) and the master heartbeat, and on every cycle checks the drives'
heartbeats, states and modes, re-shapes the command (watchdog, soft limits,
ramps), sends every set-up drive its RPDO1 (controlword and target velocity,
whether it changed or not: a lost or foreign RPDO is overwritten on the next
cycle) and runs the following monitors. It wakes early at the command
watchdog's deadline. Tying the heartbeat to this thread means the drives stop
by themselves (consumer heartbeat, 0x1016) if the thread that guards the
motion stops. A drive starts watching the master's heartbeat at the first one
after its consumer heartbeat (0x1016) was written (CiA 301), so the set-up
enables no drive before a heartbeat went out after that write.

Set-up and recovery (SDO, state machine) run on a worker thread of their
own (:meth:`DriveMaster.start_setup`), both drives in parallel, with a
deadline; callers learn the outcome from :meth:`DriveMaster.joint_state` and
the ``listener`` callback. A drive that fails its set-up is left NMT stopped.

The bus comes from :func:`can_bus.open_bus` and the configuration only: the
master does not know whether it runs on a rig or in simulation. A send that
fails or a receive thread that died (the bus or its server went away) latches
"CAN bus lost" on both drives and stops SYNC and heartbeat; the cycle then
opens the bus again every ``bus.reconnect_period`` s until it is back. No
exception of the bus leaves the master.
"""
from dataclasses import dataclass
import logging
import math
import threading
import time
from typing import Callable, Dict, List, Optional

import can
import canopen

from . import cob_id
from .bus_config import DriverConfig
from .can_bus import NOTIFIER_CYCLE, open_bus
from .cia402 import Command, State
from .command_shaper import CommandResult, CommandShaper, Pair
from .following import FollowingMonitor
from .remote_drive import (
    DriveError, DriveStatus, NoAnswer, RemoteDrive, SDO_ERRORS, SetupCancelled)

logger = logging.getLogger(__name__)

NMT_OPERATIONAL = 0x05
WALK_TIMEOUT = 2.0              # [s] for the state machine of one drive to reach a state


@dataclass(frozen=True)
class JointState:
    """Joints (insertion [m], rotation [rad]) and drive status."""

    stamp: float                     # bus time (s since epoch) of the newest position feedback
    position: Pair
    velocity: Pair
    enabled: bool                    # motion allowed
    drives: Dict[str, DriveStatus]   # by joint name
    bus_error: str = ''              # why the bus is lost, '' while it works
    setup_running: bool = False      # a set-up or recovery is under way
    setup_error: str = ''            # why the last set-up failed, '' if it did not
    setup_no_answer: bool = False    # it failed only because drives did not answer (in time)

    @property
    def fault(self) -> str:
        """Latched faults as text, '' if none."""
        return '; '.join(f'{name}: {s.fault}' for name, s in self.drives.items() if s.fault)


class _GuardedNetwork(canopen.Network):
    """A canopen Network whose sends never raise: a failure is handed to ``on_error``."""

    def __init__(self, bus, on_error: Callable[[BaseException], None]):
        super().__init__(bus)
        self.on_error = on_error
        self.lost = False

    def send_message(self, can_id: int, data: bytes, remote: bool = False) -> None:
        """Send, or report why not (the bus is gone): never raises."""
        if self.lost:
            return
        try:
            super().send_message(can_id, data, remote)
        except Exception as exc:  # noqa: BLE001 - OSError, CanError, WebsocketClosed, ...
            self.on_error(exc)


class DriveMaster:
    """
    open() -> enable() -> command()... -> halt() / recover() / disable() -> close().

    Thread-safe: command() and joint_state() may come from any thread.
    start_setup() returns at once; enable(), disable() and recover() start it
    and wait for its outcome (they must not be called from a canopen callback).
    """

    def __init__(self, cfg: DriverConfig, listener: Callable[[], None] = lambda: None):
        """
        Call ``listener()`` (from any thread, briefly) on the master's events.

        The events: a fault latches, a set-up moves on or ends, the bus is lost or back.
        """
        self.cfg = cfg
        self.listener = listener
        self.drives: List[RemoteDrive] = []
        self.network: Optional[_GuardedNetwork] = None
        self._lock = threading.RLock()
        self._enabled = False
        self._last_update = -math.inf
        b = cfg.bus
        self._shaper = CommandShaper(
            [d.limits for d in cfg.drives],
            cfg.command_timeout, feedback_age=2 * b.sync_period, period=b.sync_period)
        self._monitors = [FollowingMonitor(d.following_tolerance, d.following_time,
                                           d.limits.max_acceleration, 2 * b.sync_period)
                          for d in cfg.drives]
        self._feedback_seen = [0] * len(cfg.drives)
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self._lateness = 0.0
        self._cancel = threading.Event()
        self._heartbeat_sent = threading.Event()
        self._setup: Optional[threading.Thread] = None
        self._setup_error = ''
        self._setup_no_answer = False
        self._bus_error = ''

    # --- life cycle -------------------------------------------------------
    def open(self) -> None:  # noqa: A003 (the master's public open/close pair)
        """Connect to the bus and start SYNC, heartbeat and the guard cycle."""
        b = self.cfg.bus
        self.network = _GuardedNetwork(open_bus(b.interface, b.channel, b.bitrate),
                                       self._on_bus_error)
        self.network.NOTIFIER_CYCLE = NOTIFIER_CYCLE
        self.network.connect()
        self.drives = [RemoteDrive(self.network, d, b.master_node_id, self._on_fault)
                       for d in self.cfg.drives]
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name='drive_master_cycle', daemon=True)
        self._thread.start()

    def close(self, timeout: float = 1.0) -> None:
        """
        Quick stop, disable voltage, release the drives' heartbeat watch, disconnect.

        Voltage is disabled once stopped (or after ``timeout``); every drive's watch of the
        master's heartbeat is released, so that none faults on its absence.
        """
        if self.network is None:
            return
        self.halt()
        setup = self._setup
        if setup is not None:
            setup.join(self.cfg.bus.sdo_timeout + WALK_TIMEOUT)
        configured = [d for d in self.drives if d.configured]
        deadline = time.monotonic() + timeout
        while any(d.velocity_counts for d in configured) and time.monotonic() < deadline \
                and not self._bus_error:
            time.sleep(0.005)
        for d in configured:
            with self._lock:
                d.write(Command.DISABLE_VOLTAGE.controlword, 0)
        for d in self.drives:
            if self._bus_error:
                break
            try:
                d.release(self.cfg.bus.sdo_timeout)
            except SDO_ERRORS:
                logger.warning('%s drive: could not clear its consumer heartbeat', d.name)
        self._stop.set()
        self._thread.join()
        try:
            self.network.disconnect()
        except Exception as exc:  # noqa: BLE001 - the bus is gone already: nothing to release
            logger.info('disconnect: %s: %s', type(exc).__name__, exc)
        self.network = None

    # --- set-up -----------------------------------------------------------
    def start_setup(self, fault_reset: bool = False, target: State = State.OPERATION_ENABLED
                    ) -> Optional[str]:
        """
        Start the set-up on the worker thread; None, or why it was refused (at once).

        The set-up: both drives in parallel NMT pre-operational, SDO set-up and
        PDO mapping, NMT operational; with ``fault_reset`` latched faults cleared
        and the drives' faults reset; then the state machine to ``target``.
        """
        if self.network is None:
            return 'bus not open'
        with self._lock:
            if self._setup is not None and self._setup.is_alive():
                return 'a set-up is already running'
            if self._bus_error:
                return f'CAN bus lost ({self._bus_error})'
            if not fault_reset:
                faults = [f'{d.name}: {d.fault}' for d in self.drives if d.fault]
                if faults:
                    return '; '.join(faults) + ' (recover first)'
            else:
                now = time.monotonic()
                silent = [d.name for d in self.drives
                          if not d.heartbeat_ok(now, self.cfg.bus.heartbeat_multiplier)]
                if silent:
                    return f'{", ".join(silent)} drive: no heartbeat, cannot recover'
            # quick stop first: the set-up takes the drives out of the master's watch (no
            # targets, no following monitor) for seconds, which must not find them moving
            self._quick_stop()
            self._cancel.clear()
            self._setup_error = ''
            self._setup_no_answer = False
            for d in self.drives:
                d.watch_enabled = False
                d.setup_text = 'set-up starting'
            self._setup = threading.Thread(target=self._run_setup, args=(fault_reset, target),
                                           name='drive_master_setup', daemon=True)
            self._setup.start()
        self.listener()
        return None

    def wait_setup(self, timeout: Optional[float] = None) -> str:
        """Wait for the running set-up; '' when it succeeded, else why not."""
        setup = self._setup
        if setup is not None:
            setup.join(self.cfg.bus.setup_timeout + 2 * WALK_TIMEOUT + 1.0 if timeout is None
                       else timeout)
            if setup.is_alive():
                return 'set-up still running'
        return self._setup_error

    def enable(self) -> None:
        """Set the drives up (NMT, SDO, PDO mapping) and walk them to OPERATION_ENABLED; waits."""
        self._run_blocking(fault_reset=False, target=State.OPERATION_ENABLED)

    def recover(self) -> None:
        """Clear faults: set the drives up again, fault reset (rising edge of bit 7), enable."""
        self.halt()
        self._join_setup()
        self._run_blocking(fault_reset=True, target=State.OPERATION_ENABLED)

    def disable(self) -> None:
        """Zero velocity, walk the drives to SWITCH_ON_DISABLED (a drive in FAULT stays there)."""
        with self._lock:
            self._enabled = False
            self._shaper.stop()
        for d in self.drives:
            d.watch_enabled = False
            if d.configured and d.state is not State.FAULT:
                d.walk_to(State.SWITCH_ON_DISABLED, WALK_TIMEOUT, self._lock)

    def _run_blocking(self, fault_reset: bool, target: State) -> None:
        refused = self.start_setup(fault_reset, target)
        if refused:
            raise DriveError(refused)
        error = self.wait_setup()
        if error:
            raise DriveError(error)

    def _join_setup(self) -> None:
        setup = self._setup
        if setup is not None and setup is not threading.current_thread():
            setup.join(self.cfg.bus.sdo_timeout * self.cfg.bus.sdo_attempts + WALK_TIMEOUT)

    def _run_setup(self, fault_reset: bool, target: State) -> None:
        b = self.cfg.bus
        deadline = time.monotonic() + b.setup_timeout
        errors: Dict[str, str] = {}
        no_answer: List[bool] = []

        def set_up(d: RemoteDrive) -> None:
            try:
                d.setup(b.sdo_timeout, b.sdo_attempts, deadline, self._cancel.is_set,
                        self.listener)
            except SetupCancelled as exc:
                errors[d.name] = str(exc)
                d.setup_text = 'set-up stopped'
            except Exception as exc:  # noqa: BLE001 - DriveError, and the bus failing under it
                no_answer.append(isinstance(exc, NoAnswer))
                errors[d.name] = str(exc) if isinstance(exc, DriveError) else \
                    f'{d.name} drive: set-up failed: {type(exc).__name__}: {exc}'
                d.stop(errors[d.name])
                logger.error('%s: drive left NMT stopped', errors[d.name])
        try:
            threads = [threading.Thread(target=set_up, args=(d,), daemon=True,
                                        name=f'drive_master_setup_{d.name}') for d in self.drives]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            if not errors and fault_reset:
                for d in self.drives:  # after the set-up: the statusword is fresh, late news in
                    d.fault = ''
            if not errors and target is State.OPERATION_ENABLED:
                self._await_heartbeat(deadline)
            walk_target = target if not errors else State.SWITCH_ON_DISABLED
            for d in self.drives:
                if not d.configured or (errors and d.state is State.FAULT):
                    continue
                d.walk_to(walk_target, WALK_TIMEOUT, self._lock, fault_reset and not errors,
                          self._cancel.is_set)
            if errors:
                raise DriveError('; '.join(errors[d.name] for d in self.drives
                                           if d.name in errors))
            with self._lock:
                if self._cancel.is_set():
                    raise SetupCancelled('set-up stopped (halt)')
                now = time.monotonic()
                for d, monitor in zip(self.drives, self._monitors):
                    monitor.reset(d.velocity, now)
                    d.watch_enabled = target is State.OPERATION_ENABLED
                    d.setup_text = f'{d.setup_text.split(";")[0]}; {d.state.name}'
                self._enabled = target is State.OPERATION_ENABLED and \
                    not any(d.fault for d in self.drives)
            logger.info('set-up done: drives %s', target.name)
        except Exception as exc:  # noqa: BLE001 - the outcome is reported, never raised
            self._setup_error = str(exc) or type(exc).__name__
            self._setup_no_answer = bool(no_answer) and all(no_answer) and \
                len(no_answer) == len(errors)
            logger.error('set-up failed: %s', self._setup_error)
        finally:
            self.listener()

    def _await_heartbeat(self, deadline: float) -> None:
        """
        Wait for a master heartbeat sent from now on.

        Once on the bus after the consumer heartbeat writes, every drive watches the master before
        it is enabled.
        """
        self._heartbeat_sent.clear()
        if not self._heartbeat_sent.wait(max(0.0, deadline - time.monotonic())):
            raise DriveError("set-up timed out: no master heartbeat went out to arm the drives' "
                             'consumer heartbeat')

    # --- motion -----------------------------------------------------------
    def halt(self) -> None:
        """Quick stop every enabled drive, stop a running set-up; enable() or recover() to move."""
        self._cancel.set()
        with self._lock:
            self._quick_stop()

    def _quick_stop(self) -> None:
        """Motion off and a quick stop to every enabled drive (the caller holds the lock)."""
        self._enabled = False
        self._shaper.stop()
        for d in self.drives:
            d.watch_enabled = False
            if d.configured and d.state is State.OPERATION_ENABLED:
                d.write(Command.QUICK_STOP.controlword, 0)

    def command(self, insertion_velocity: float, rotation_velocity: float,
                now: Optional[float] = None) -> CommandResult:
        """Command u1 [m/s] and u2 [rad/s]; changed targets go on the bus at once."""
        if self.network is None:
            raise DriveError('command before open()')
        now = time.monotonic() if now is None else now
        with self._lock:
            result = self._shaper.command((insertion_velocity, rotation_velocity), now,
                                          self._positions(), self._motion_allowed(),
                                          self._velocities())
            self._write_targets(changed_only=True)
        return result

    def update(self, now: float) -> None:
        """
        Run the guard step of every cycle.

        Heartbeats, states and modes, :meth:`check_watchdog` (shaping, RPDO1 to every set-up
        drive), then the following monitors.

        Heartbeats are not judged in the first cycle after this process stalled
        (a late cycle): the drives' heartbeats may still wait in the receive queue.
        """
        with self._lock:
            on_time = now - self._last_update <= 2 * self.cfg.bus.sync_period
            self._last_update = now
            if on_time and not self._bus_error:
                for d in self.drives:
                    d.check_heartbeat(now, self.cfg.bus.heartbeat_multiplier)
            for d in self.drives:
                d.check_state()
            self.check_watchdog(now)
            self._follow(now)

    def check_watchdog(self, now: float) -> bool:
        """
        Zero both axes if no command came for command_timeout (True when it did so now).

        Then re-shape the targets (soft limits, ramps) and send them to every set-up drive.
        """
        with self._lock:
            tripped = self._shaper.check_watchdog(now)
            if tripped:
                logger.warning('no command for %.3f s: zero velocity', self.cfg.command_timeout)
            self._shaper.update(now, self._positions(), self._motion_allowed(), self._velocities())
            self._write_targets(changed_only=False)
        return tripped

    def joint_state(self) -> JointState:
        """Positions, velocities and the status of both drives, the bus and the set-up."""
        now = time.monotonic()
        with self._lock:
            m = self.cfg.bus.heartbeat_multiplier
            setup = self._setup
            return JointState(
                stamp=max((d.stamp for d in self.drives if not math.isnan(d.stamp)),
                          default=math.nan),
                position=self._positions(),
                velocity=self._velocities(),
                enabled=self._motion_allowed(),
                drives={d.name: d.status(now, m) for d in self.drives},
                bus_error=self._bus_error,
                setup_running=setup is not None and setup.is_alive(),
                setup_error=self._setup_error,
                setup_no_answer=self._setup_no_answer)

    def cycle_lateness(self) -> float:
        """Worst lateness (s) of the cycle (SYNC, heartbeat, guard) since the last call."""
        worst, self._lateness = self._lateness, 0.0
        return worst

    # --- internals --------------------------------------------------------
    def _positions(self) -> Pair:
        return tuple(d.position for d in self.drives)

    def _velocities(self) -> Pair:
        return tuple(d.velocity for d in self.drives)

    def _motion_allowed(self) -> bool:
        return self._enabled and not self._bus_error and \
            all(d.state is State.OPERATION_ENABLED for d in self.drives)

    def _write_targets(self, changed_only: bool) -> None:
        for d, target in zip(self.drives, self._shaper.target):
            counts = d.cfg.scaling.to_counts(target)
            if d.configured and (counts != d.target_counts or not changed_only):
                d.write(target_counts=counts)

    def _follow(self, now: float) -> None:
        """Judge each set-up drive's fresh velocity against the target it was sent."""
        for i, (d, monitor) in enumerate(zip(self.drives, self._monitors)):
            fresh = d.feedback_count != self._feedback_seen[i]
            self._feedback_seen[i] = d.feedback_count
            target = d.cfg.scaling.to_si(d.target_counts)
            if not d.configured or not d.watch_enabled or self._bus_error:
                monitor.reset(d.velocity if fresh else 0.0, now)   # judged only while enabled
                continue
            reason = monitor.update(now, target, d.velocity if fresh else None)
            if reason:
                d.latch(reason)

    def _on_fault(self, drive: RemoteDrive, reason: str) -> None:
        logger.error('%s drive: %s: halting all axes', drive.name, reason)
        self.halt()
        self.listener()

    def _on_bus_error(self, exc: BaseException) -> None:
        """Mark the bus lost: a send failed or the receive thread died."""
        with self._lock:
            if self._bus_error:
                return
            self._bus_error = f'{type(exc).__name__}: {exc}'
            if self.network is not None:
                self.network.lost = True
        logger.error('CAN bus lost (%s): no SYNC, no heartbeat; opening it again every %.2f s',
                     self._bus_error, self.cfg.bus.reconnect_period)
        for d in self.drives:
            d.latch(f'CAN bus lost ({self._bus_error})')
        self.listener()

    def _check_receiver(self) -> None:
        notifier = self.network.notifier
        if notifier is not None and notifier.exception is not None:
            self._on_bus_error(notifier.exception)

    def _reconnect(self) -> bool:
        """Open the bus again; True when it is back."""
        net, b = self.network, self.cfg.bus
        if net.bus is not None:
            old, net.bus = net.bus, None
            try:
                if net.notifier is not None:
                    net.notifier.stop(NOTIFIER_CYCLE)
                old.shutdown()
            except Exception as exc:  # noqa: BLE001 - a dead connection may fail to close
                logger.info('closing the lost bus: %s: %s', type(exc).__name__, exc)
        try:
            bus = open_bus(b.interface, b.channel, b.bitrate)
        except Exception as exc:  # noqa: BLE001 - OSError, CanError ... of whatever interface
            logger.debug('bus not back yet: %s: %s', type(exc).__name__, exc)
            return False
        net.bus = bus
        net.notifier = can.Notifier(bus, net.listeners, NOTIFIER_CYCLE)
        with self._lock:
            lost, self._bus_error = self._bus_error, ''
            net.lost = False
            self._last_update = -math.inf
        logger.warning('CAN bus back (it was lost: %s); the drives need ~/recover', lost)
        self.listener()
        return True

    def _run(self) -> None:
        """
        Cycle: heartbeat and SYNC when due, the guard step; the bus opened again while lost.

        An unexpected exception ends it, and with it the heartbeat, so the drives stop.
        """
        b = self.cfg.bus
        next_sync = next_heartbeat = next_reconnect = time.monotonic()
        try:
            while True:
                now = time.monotonic()
                if self._bus_error:
                    if now >= next_reconnect:
                        next_reconnect = now + b.reconnect_period
                        if self._reconnect():
                            next_sync = next_heartbeat = now
                else:
                    self._check_receiver()
                    if now >= next_heartbeat:
                        self.network.send_message(cob_id.heartbeat(b.master_node_id),
                                                  bytes([NMT_OPERATIONAL]))
                        self._heartbeat_sent.set()
                        next_heartbeat = _next_due(next_heartbeat, b.master_heartbeat_period, now)
                    if now >= next_sync:
                        self.network.sync.transmit()
                        next_sync = _next_due(next_sync, b.sync_period, now)
                self.update(now)
                wake = min(next_sync, next_heartbeat, self._shaper.watchdog_deadline)
                if self._bus_error:
                    wake = min(next_reconnect, now + b.sync_period)
                if self._stop.wait(max(0.0, wake - time.monotonic())):
                    return
                self._lateness = max(self._lateness, time.monotonic() - wake)
        except Exception as exc:  # noqa: BLE001 - reported; the drives stop on the lost heartbeat
            logger.exception('drive master cycle failed: no more heartbeat, the drives stop')
            for d in self.drives:
                d.latch(f'master cycle failed ({type(exc).__name__}: {exc})')
            self._enabled = False
            self.listener()


def _next_due(due: float, period: float, now: float) -> float:
    """Return the next due time of a periodic action; skip what was missed."""
    due += period
    return due if due > now else now + period
