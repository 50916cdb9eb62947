"""CANopen master of the insertion and rotation drives (CiA 402, profile velocity mode).

One cycle thread produces SYNC (the drives answer with their feedback
TPDOs) and the master heartbeat, and on every cycle checks the drives'
heartbeats, re-shapes the command (watchdog, soft limits, ramps) and writes
changed targets. It wakes early at the command watchdog's deadline. Tying the
heartbeat to this thread means the drives stop by themselves (consumer
heartbeat, 0x1016) if the thread that guards the motion stops.

The bus comes from :func:`can_bus.open_bus` and the configuration only: the
master does not know whether it runs on a rig or in simulation.
"""
import logging
import math
import threading
import time
from dataclasses import dataclass
from typing import Dict, Optional

import canopen

from .bus_config import DriverConfig
from .can_bus import NOTIFIER_CYCLE, open_bus
from .cia402 import Command, State
from .command_shaper import CommandResult, CommandShaper, Pair
from .remote_drive import DriveError, DriveStatus, RemoteDrive

logger = logging.getLogger(__name__)

NMT_OPERATIONAL = 0x05


@dataclass(frozen=True)
class JointState:
    """Joints (insertion [m], rotation [rad]) and drive status."""

    stamp: float                     # bus time (s since epoch) of the newest position feedback
    position: Pair
    velocity: Pair
    enabled: bool                    # motion allowed
    drives: Dict[str, DriveStatus]   # by joint name

    @property
    def fault(self) -> str:
        """Latched faults as text, '' if none."""
        return '; '.join(f'{name}: {s.fault}' for name, s in self.drives.items() if s.fault)


class DriveMaster:
    """open() -> enable() -> command()... -> halt() / recover() / disable() -> close().

    Thread-safe: command() and joint_state() may come from any thread; enable(),
    disable() and recover() block (SDO, state machine) and must not be called
    from a canopen callback.
    """

    def __init__(self, cfg: DriverConfig):
        self.cfg = cfg
        self.drives = []
        self.network: Optional[canopen.Network] = None
        self._lock = threading.RLock()
        self._enabled = False
        self._last_update = -math.inf
        self._shaper = CommandShaper(
            [d.limits for d in cfg.drives],
            cfg.command_timeout, feedback_age=2 * cfg.bus.sync_period, period=cfg.bus.sync_period)
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self._lateness = 0.0

    # --- life cycle -------------------------------------------------------
    def open(self) -> None:
        """Connect to the bus and start SYNC, heartbeat and the guard cycle."""
        b = self.cfg.bus
        self.network = canopen.Network(open_bus(b.interface, b.channel, b.bitrate))
        self.network.NOTIFIER_CYCLE = NOTIFIER_CYCLE
        self.network.connect()
        self.drives = [RemoteDrive(self.network, d, b.master_node_id, self._on_fault) for d in self.cfg.drives]
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name='drive_master_cycle', daemon=True)
        self._thread.start()

    def close(self, timeout: float = 1.0) -> None:
        """Quick stop, disable voltage once stopped (or after ``timeout``), release the drives'
        watch of the master's heartbeat (so they do not fault on its absence), disconnect."""
        if self.network is None:
            return
        self.halt()
        configured = [d for d in self.drives if d.configured]
        deadline = time.monotonic() + timeout
        while any(d.velocity_counts for d in configured) and time.monotonic() < deadline:
            time.sleep(0.005)
        for d in configured:
            with self._lock:
                d.write(Command.DISABLE_VOLTAGE.controlword, 0)
            try:
                d.node.sdo[0x1016][1].raw = 0
            except (canopen.SdoAbortedError, canopen.SdoCommunicationError):
                logger.warning('%s drive: could not clear its consumer heartbeat', d.name)
        self._stop.set()
        self._thread.join()
        self.network.disconnect()
        self.network = None

    def enable(self, timeout: float = 2.0) -> None:
        """Set the drives up (NMT, SDO, PDO mapping) and walk them to OPERATION_ENABLED."""
        faults = [f'{d.name}: {d.fault}' for d in self.drives if d.fault]
        if faults:
            raise DriveError('; '.join(faults) + ' (call recover())')
        self._start(timeout, fault_reset=False)

    def disable(self, timeout: float = 2.0) -> None:
        """Zero velocity and walk the drives to SWITCH_ON_DISABLED (a drive in FAULT stays there)."""
        with self._lock:
            self._enabled = False
            self._shaper.stop()
        for d in self.drives:
            if d.state is not State.FAULT:
                d.walk_to(State.SWITCH_ON_DISABLED, timeout, self._lock)

    def halt(self) -> None:
        """Quick stop every enabled drive; enable() or recover() to move again."""
        with self._lock:
            self._enabled = False
            self._shaper.stop()
            for d in self.drives:
                if d.state is State.OPERATION_ENABLED:
                    d.write(Command.QUICK_STOP.controlword, 0)

    def recover(self, timeout: float = 2.0) -> None:
        """Clear faults: set the drives up again, fault reset (rising edge of bit 7), enable."""
        self.halt()
        now = time.monotonic()
        for d in self.drives:
            if not d.heartbeat_ok(now, self.cfg.bus.heartbeat_multiplier):
                raise DriveError(f'{d.name} drive: no heartbeat, cannot recover')
        self._start(timeout, fault_reset=True)

    def _start(self, timeout: float, fault_reset: bool) -> None:
        with self._lock:
            self._enabled = False
            self._shaper.stop()
        for d in self.drives:
            d.configure()
        if fault_reset:        # after the set-up: the statusword is fresh, late fault news are in
            for d in self.drives:
                d.fault = ''
        for d in self.drives:
            d.walk_to(State.OPERATION_ENABLED, timeout, self._lock, fault_reset)
        with self._lock:
            self._enabled = not any(d.fault for d in self.drives)

    # --- motion -----------------------------------------------------------
    def command(self, insertion_velocity: float, rotation_velocity: float,
                now: Optional[float] = None) -> CommandResult:
        """Command u1 [m/s] and u2 [rad/s]; the shaped targets go on the bus at once."""
        if self.network is None:
            raise DriveError('command before open()')
        now = time.monotonic() if now is None else now
        with self._lock:
            result = self._shaper.command((insertion_velocity, rotation_velocity), now,
                                          self._positions(), self._motion_allowed())
            self._write_targets()
        return result

    def update(self, now: float) -> None:
        """The guard step of every cycle: drive heartbeats, then :meth:`check_watchdog`.

        Heartbeats are not judged in the first cycle after this process stalled
        (a late cycle): the drives' heartbeats may still wait in the receive queue.
        """
        with self._lock:
            on_time = now - self._last_update <= 2 * self.cfg.bus.sync_period
            self._last_update = now
            if on_time:
                for d in self.drives:
                    d.check_heartbeat(now, self.cfg.bus.heartbeat_multiplier)
            self.check_watchdog(now)

    def check_watchdog(self, now: float) -> bool:
        """Zero both axes if no command came for command_timeout (True when it did so now).

        Then re-shape the targets (soft limits, ramps) and write the changed ones.
        """
        with self._lock:
            tripped = self._shaper.check_watchdog(now)
            if tripped:
                logger.warning('no command for %.3f s: zero velocity', self.cfg.command_timeout)
            self._shaper.update(now, self._positions(), self._motion_allowed())
            self._write_targets()
        return tripped

    def joint_state(self) -> JointState:
        now = time.monotonic()
        with self._lock:
            m = self.cfg.bus.heartbeat_multiplier
            return JointState(
                stamp=max((d.stamp for d in self.drives if not math.isnan(d.stamp)), default=math.nan),
                position=self._positions(),
                velocity=tuple(d.velocity for d in self.drives),
                enabled=self._motion_allowed(),
                drives={d.name: d.status(now, m) for d in self.drives})

    def cycle_lateness(self) -> float:
        """Worst lateness (s) of the cycle (SYNC, heartbeat, guard) since the last call, for diagnostics."""
        worst, self._lateness = self._lateness, 0.0
        return worst

    # --- internals --------------------------------------------------------
    def _positions(self) -> Pair:
        return tuple(d.position for d in self.drives)

    def _motion_allowed(self) -> bool:
        return self._enabled and all(d.state is State.OPERATION_ENABLED for d in self.drives)

    def _write_targets(self) -> None:
        for d, target in zip(self.drives, self._shaper.target):
            counts = d.cfg.scaling.to_counts(target)
            if counts != d.target_counts:
                d.write(target_counts=counts)

    def _on_fault(self, drive: RemoteDrive, reason: str) -> None:
        logger.error('%s drive: %s: halting all axes', drive.name, reason)
        self.halt()

    def _run(self) -> None:
        """Cycle: heartbeat and SYNC when due, then the guard step. An exception ends it,
        and with it the heartbeat, so the drives stop."""
        b = self.cfg.bus
        next_sync = next_heartbeat = time.monotonic()
        try:
            while True:
                now = time.monotonic()
                if now >= next_heartbeat:
                    self.network.send_message(0x700 + b.master_node_id, bytes([NMT_OPERATIONAL]))
                    next_heartbeat = _next_due(next_heartbeat, b.master_heartbeat_period, now)
                if now >= next_sync:
                    self.network.sync.transmit()
                    next_sync = _next_due(next_sync, b.sync_period, now)
                self.update(now)
                wake = min(next_sync, next_heartbeat, self._shaper.watchdog_deadline)
                if self._stop.wait(max(0.0, wake - time.monotonic())):
                    return
                self._lateness = max(self._lateness, time.monotonic() - wake)
        except Exception:
            self._enabled = False
            logger.exception('drive master cycle failed: no more heartbeat, the drives stop')
            raise


def _next_due(due: float, period: float, now: float) -> float:
    """The next due time of a periodic action; skips what was missed."""
    due += period
    return due if due > now else now + period
