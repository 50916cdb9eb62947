"""
One CiA 402 drive as the master sees it, through a canopen RemoteNode.

SDO set-up (identity, profile velocity mode, ramps, heartbeats, PDO mapping)
as a list of steps run with retries and a deadline, the command RPDO, the
feedback TPDOs (statusword and mode of operation display on each change,
position and velocity on every SYNC), the drive's heartbeat and its EMCYs.
Every reason the drive cannot move on command is latched as ``fault`` and
reported through ``on_fault``.
"""
from dataclasses import dataclass
import math
import threading
import time
from typing import Callable, List, Optional, Tuple

import canopen
from canopen.emcy import EmcyError

from . import cia402
from .bus_config import DriveConfig
from .cia402 import State

#: The mapping the master writes: RPDO1 asynchronous (255: applied at once; the
#: master sends it after every SYNC); TPDO1 the statusword and the mode of
#: operation display, event-driven (255: sent when either changes); TPDO2 the
#: feedback, synchronous (1: on every SYNC).
RPDO_MAP = {1: (255, (cia402.CONTROLWORD, cia402.TARGET_VELOCITY))}
TPDO_MAP = {1: (255, (cia402.STATUSWORD, cia402.MODES_OF_OPERATION_DISPLAY)),
            2: (1, (cia402.POSITION_ACTUAL, cia402.VELOCITY_ACTUAL))}
#: The TPDOs every SYNC brings
SYNC_TPDOS = tuple(n for n, (trans_type, _) in TPDO_MAP.items() if 1 <= trans_type <= 240)
PDO_DISABLED = 0x80000000       # bit 31 of a PDO's COB-ID entry: not valid
DEVICE_TYPE = (0x1000, None)
VENDOR_ID = (0x1018, 1)
PRODUCT_CODE = (0x1018, 2)
#: A step of the state machine is commanded again only after this long without
#: the state changing; a fault reset edge (bit 7) no more often than that.
STEP_RETRY = 0.25               # [s]

FAULT_STATES = (State.FAULT, State.FAULT_REACTION_ACTIVE)
SDO_ERRORS = (canopen.SdoAbortedError, canopen.SdoCommunicationError)


class DriveError(RuntimeError):
    """A drive did not do what the master asked (no answer, refused state change, fault)."""


class SetupCancelled(DriveError):
    """The set-up was stopped by the master (halt, close)."""


class NoAnswer(DriveError):
    """The drive did not answer an SDO of the set-up (in time): it may come later."""


@dataclass(frozen=True)
class DriveStatus:
    """Per-drive part of the joint state."""

    state: str          # CiA 402 state name, or UNKNOWN before the first statusword
    nmt: str            # NMT state as last seen in the drive's heartbeat
    heartbeat_ok: bool
    fault: str          # latched fault reason, '' if none
    emcy: Tuple[int, ...]  # active EMCY error codes
    mode: Optional[int]  # mode of operation display (None before the first TPDO1)
    setup: str          # progress or outcome of the last set-up, '' before any


@dataclass(frozen=True)
class SdoStep:
    """One SDO of the set-up: read (``value`` None) or write of an object."""

    what: str
    index: int
    subindex: Optional[int]
    value: Optional[int] = None


class RemoteDrive:
    """Commands and watches one drive; ``on_fault(drive, reason)`` is called as a fault latches."""

    def __init__(self, network: canopen.Network, cfg: DriveConfig, master_node_id: int,
                 on_fault: Callable[['RemoteDrive', str], None]):
        self.cfg = cfg
        self.name = cfg.name
        self._master_node_id = master_node_id
        self._on_fault = on_fault
        self.node = canopen.RemoteNode(cfg.node_id, cia402.EDS_FILE)
        network.add_node(self.node)
        self._feedback = threading.Condition()
        self.statusword: Optional[int] = None
        self.mode: Optional[int] = None
        self.position_counts = 0
        self.velocity_counts = 0
        self.stamp = math.nan       # bus time of the newest position feedback
        self.feedback_count = 0     # feedback TPDOs received (a new one: fresh velocity)
        self.controlword = 0
        self.target_counts = 0
        self.fault = ''
        self.setup_text = ''
        self._last_heartbeat = -math.inf
        self.configured = False     # set up: PDOs mapped, heartbeat watched, NMT operational
        self.watch_enabled = False  # the master expects OPERATION_ENABLED (set by the master)
        self.node.nmt.add_heartbeat_callback(self._on_heartbeat)
        self.node.emcy.add_callback(self._on_emcy)
        for n in TPDO_MAP:
            self.node.tpdo[n].add_callback(self._on_tpdo)

    # --- feedback ---------------------------------------------------------
    @property
    def state(self) -> Optional[State]:
        """Return the CiA 402 state of the latest statusword (None before the first)."""
        return None if self.statusword is None else cia402.state_of(self.statusword)

    @property
    def position(self) -> float:
        """Position [m or rad] of the latest feedback."""
        return self.cfg.scaling.to_si(self.position_counts)

    @property
    def velocity(self) -> float:
        """Velocity [m/s or rad/s] of the latest feedback."""
        return self.cfg.scaling.to_si(self.velocity_counts)

    def _on_tpdo(self, pdo_map) -> None:
        with self._feedback:
            before = self.state
            for var in pdo_map:
                if var.index == cia402.STATUSWORD:
                    self.statusword = var.raw
                elif var.index == cia402.MODES_OF_OPERATION_DISPLAY:
                    self.mode = var.raw
                elif var.index == cia402.POSITION_ACTUAL:
                    self.position_counts = var.raw
                    self.stamp = pdo_map.timestamp
                elif var.index == cia402.VELOCITY_ACTUAL:
                    self.velocity_counts = var.raw
                    self.feedback_count += 1
            self._feedback.notify_all()
        state = self.state
        if state in FAULT_STATES and before not in FAULT_STATES:
            self._latch(f'drive went to {state.name}')
        else:
            self.check_state()

    def check_state(self) -> None:
        """
        Latch a fault on a set-up drive out of the mode or state the master expects.

        Out of profile velocity mode, or out of OPERATION_ENABLED (but not in FAULT: latched on the
        way there) while the master expects it there. Called on each statusword TPDO and on every
        cycle.
        """
        state = self.state
        if self.configured and self.mode is not None and \
                self.mode != cia402.PROFILE_VELOCITY_MODE:
            self._latch(f'mode of operation {self.mode} instead of profile velocity '
                        f'({cia402.PROFILE_VELOCITY_MODE})')
        elif self.watch_enabled and state is not State.OPERATION_ENABLED and \
                state not in FAULT_STATES:
            self._latch(f'left OPERATION_ENABLED by itself (now '
                        f'{state.name if state else hex(self.statusword or 0)})')

    def _on_heartbeat(self, nmt_state: int) -> None:
        self._last_heartbeat = time.monotonic()
        if nmt_state == 0 and self.configured:
            self._latch('drive rebooted (boot-up message)')

    def _on_emcy(self, emcy: EmcyError) -> None:
        if emcy.code:
            self._latch(f'EMCY {emcy}')

    def latch(self, reason: str) -> None:
        """Latch ``reason`` as this drive's fault (the first one stays) and report it."""
        self._latch(reason)

    def _latch(self, reason: str) -> None:
        if not self.fault:
            self.fault = reason
            self.watch_enabled = False
            self._on_fault(self, reason)

    def heartbeat_ok(self, now: float, multiplier: float) -> bool:
        """Tell whether a heartbeat came within the last ``multiplier`` heartbeat periods."""
        return now - self._last_heartbeat <= multiplier * self.cfg.heartbeat_period

    def check_heartbeat(self, now: float, multiplier: float) -> None:
        """Latch a fault when a set-up drive's heartbeat is missing."""
        if self.configured and not self.heartbeat_ok(now, multiplier):
            silence = multiplier * self.cfg.heartbeat_period
            self._latch(f'heartbeat lost (none for {silence:.3f} s)')

    def status(self, now: float, multiplier: float) -> DriveStatus:
        """Return the drive as the master sees it now."""
        state = self.state
        return DriveStatus(state.name if state else 'UNKNOWN', self.node.nmt.state,
                           self.heartbeat_ok(now, multiplier), self.fault,
                           tuple(e.code for e in self.node.emcy.active), self.mode,
                           self.setup_text)

    # --- set-up -----------------------------------------------------------
    def setup_steps(self) -> List[SdoStep]:
        """Return the SDOs of the set-up, in order; each may be repeated without harm."""
        cfg = self.cfg
        steps = []
        for (index, sub), expected, what in ((DEVICE_TYPE, cfg.device_type, 'device type'),
                                             (VENDOR_ID, cfg.vendor_id, 'vendor id'),
                                             (PRODUCT_CODE, cfg.product_code, 'product code')):
            if expected >= 0:
                steps.append(SdoStep(what, index, sub))
        ramp = cfg.scaling.to_counts(cfg.limits.max_acceleration)
        steps += [
            SdoStep('mode of operation', cia402.MODES_OF_OPERATION, None,
                    cia402.PROFILE_VELOCITY_MODE),
            SdoStep('profile acceleration', cia402.PROFILE_ACCELERATION, None, ramp),
            SdoStep('profile deceleration', cia402.PROFILE_DECELERATION, None, ramp),
            SdoStep('quick stop deceleration', cia402.QUICK_STOP_DECELERATION, None, ramp),
            SdoStep('consumer heartbeat', 0x1016, 1, self._master_node_id << 16 |
                    round(cfg.consumer_heartbeat_timeout * 1000)),
            SdoStep('heartbeat period', 0x1017, None, round(cfg.heartbeat_period * 1000)),
        ]
        for kind, pdo, layout in (('RPDO', self.node.rpdo, RPDO_MAP),
                                  ('TPDO', self.node.tpdo, TPDO_MAP)):
            for number, pdo_map in pdo.map.items():
                trans_type, objects = layout.get(number, (None, ()))
                steps += self._map_steps(f'{kind}{number}', pdo_map, trans_type, objects)
        steps += [SdoStep('mode of operation display', cia402.MODES_OF_OPERATION_DISPLAY, None),
                  SdoStep('statusword', cia402.STATUSWORD, None)]
        return steps

    @staticmethod
    def _map_steps(name: str, pdo_map, trans_type: Optional[int], objects) -> List[SdoStep]:
        """
        Set up ``pdo_map`` locally.

        The SDOs that write it to the drive (CiA 301 order: disable, parameters, mapping, enable).
        An unused map is only disabled.
        """
        pdo_map.clear()
        for index in objects:
            pdo_map.add_variable(index)
        pdo_map.cob_id = pdo_map.predefined_cob_id
        pdo_map.trans_type = trans_type
        pdo_map.enabled = bool(objects)
        com, mapping = pdo_map.com_record.od.index, pdo_map.map_array.od.index
        steps = [SdoStep(f'{name} disable', com, 1, pdo_map.cob_id | PDO_DISABLED)]
        if not objects:
            return steps
        steps += [SdoStep(f'{name} transmission type', com, 2, trans_type),
                  SdoStep(f'{name} mapping cleared', mapping, 0, 0)]
        steps += [SdoStep(f'{name} mapping {i}', mapping, i, var.index << 16 | var.subindex << 8 |
                          var.length) for i, var in enumerate(pdo_map.map, 1)]
        steps += [SdoStep(f'{name} mapping count', mapping, 0, len(pdo_map.map)),
                  SdoStep(f'{name} enable', com, 1, pdo_map.cob_id)]
        return steps

    def setup(self, timeout: float, attempts: int, deadline: float,
              cancelled: Callable[[], bool], progress: Callable[[], None]) -> None:
        """
        NMT pre-operational, the SDO set-up, then NMT operational.

        Each SDO waits ``timeout`` s for its answer; one that got none is tried
        again, up to ``attempts`` times, until ``deadline`` (monotonic). An abort
        (the drive refused) is not repeated. Raises DriveError naming the step;
        ``progress()`` is called after every step (``setup_text`` tells it).
        """
        self.configured = False
        self.watch_enabled = False
        self.node.sdo.RESPONSE_TIMEOUT = timeout
        self.node.sdo.MAX_RETRIES = 1           # no retry inside canopen: repeated here
        self.node.nmt.state = 'PRE-OPERATIONAL'
        steps = self.setup_steps()
        values = {}
        for k, step in enumerate(steps, 1):
            if cancelled():
                raise SetupCancelled(f'{self.name} drive: set-up stopped')
            self.setup_text = f'set-up step {k}/{len(steps)}: {step.what}'
            progress()
            values[step.what] = self._sdo(step, attempts, deadline)
        self._check_identity(values)
        mode = values['mode of operation display']
        if mode != cia402.PROFILE_VELOCITY_MODE:
            raise DriveError(f'{self.name} drive: mode {mode} instead of profile velocity')
        with self._feedback:
            self.statusword = values['statusword']
            self.mode = mode
        for pdo_map in self.node.tpdo.map.values():   # not the RPDOs: a foreign frame must
            pdo_map.subscribe()                        # not write into what the master sends
        self._last_heartbeat = time.monotonic()
        self.configured = True
        self.node.nmt.state = 'OPERATIONAL'
        self.setup_text = f'set up ({len(steps)} SDOs)'

    def _sdo(self, step: SdoStep, attempts: int, deadline: float) -> Optional[int]:
        entry = self.node.sdo[step.index]
        if step.subindex is not None:
            entry = entry[step.subindex]
        where = f'0x{step.index:04X}' + ('' if step.subindex is None else f':{step.subindex}')
        for attempt in range(1, attempts + 1):
            if time.monotonic() > deadline:
                raise NoAnswer(f'{self.name} drive (node {self.cfg.node_id}): set-up deadline '
                               f'passed at {step.what} ({where})')
            try:
                if step.value is None:
                    return entry.raw
                entry.raw = step.value
                return step.value
            except canopen.SdoAbortedError as exc:
                raise DriveError(f'{self.name} drive (node {self.cfg.node_id}): SDO set-up failed '
                                 f'at {step.what} ({where}): {exc}') from exc
            except canopen.SdoCommunicationError as exc:
                if attempt == attempts:
                    raise NoAnswer(f'{self.name} drive (node {self.cfg.node_id}): SDO set-up '
                                   f'failed at {step.what} ({where}): {exc} ({attempts} '
                                   'attempts)') from exc
        return None

    def _check_identity(self, values: dict) -> None:
        cfg = self.cfg
        for what, expected in (('device type', cfg.device_type), ('vendor id', cfg.vendor_id),
                               ('product code', cfg.product_code)):
            if expected >= 0 and values[what] != expected:
                raise DriveError(f'{self.name} drive (node {cfg.node_id}): {what} '
                                 f'0x{values[what]:08X}, the configuration names 0x{expected:08X}')

    def stop(self, reason: str) -> None:
        """After a failed set-up: NMT stopped (no PDO is taken), as the set-up left it."""
        self.configured = False
        self.watch_enabled = False
        self.setup_text = f'set-up failed: {reason}'
        self.node.nmt.state = 'STOPPED'

    def release(self, timeout: float) -> None:
        """
        At close: the drive forgets the master's heartbeat (so it does not fault on its absence).

        A drive the set-up left stopped is taken to pre-operational for that.
        """
        self.node.sdo.RESPONSE_TIMEOUT = timeout
        stopped = not self.configured
        if stopped:
            self.node.nmt.state = 'PRE-OPERATIONAL'
        try:
            self.node.sdo[0x1016][1].raw = 0
        finally:
            if stopped:
                self.node.nmt.state = 'STOPPED'

    # --- commands ---------------------------------------------------------
    def write(self, controlword: Optional[int] = None,
              target_counts: Optional[int] = None) -> None:
        """Send RPDO1 (controlword + target velocity) at once."""
        if controlword is not None:
            self.controlword = controlword
        if target_counts is not None:
            self.target_counts = target_counts
        rpdo = self.node.rpdo[1]
        rpdo[cia402.CONTROLWORD].raw = self.controlword
        rpdo[cia402.TARGET_VELOCITY].raw = self.target_counts
        rpdo.transmit()

    def walk_to(self, target: State, timeout: float, lock: threading.Lock,
                fault_reset: bool = False, cancelled: Callable[[], bool] = lambda: False) -> None:
        """
        Step the state machine to ``target`` (zero velocity), one statusword per step.

        A drive in FAULT is reset on the way only if ``fault_reset``. A step is
        commanded once, again after STEP_RETRY s without a change of state.
        Writes hold ``lock`` (the master's); waiting does not.
        """
        deadline = time.monotonic() + timeout
        commanded = (None, -math.inf)          # (state, time) of the last step commanded
        while self.state is not target:
            if cancelled():
                raise SetupCancelled(f'{self.name} drive: stopped on the way to {target.name}')
            state = self.state
            if state is State.FAULT and not fault_reset:
                why = self.fault or 'before this master'
                raise DriveError(f'{self.name} drive in FAULT ({why})'
                                 ': recover() first')
            now = time.monotonic()
            if state is not None and (state is not commanded[0] or
                                      now - commanded[1] >= STEP_RETRY):
                # in FAULT this alternates bit 7 down / up: one reset edge per two retries
                controlword = cia402.next_controlword(state, target, self.controlword)
                if controlword is not None:
                    with lock:
                        self.write(controlword, 0)
                commanded = (state, now)
            with self._feedback:
                self._feedback.wait(max(0.0, min(deadline, commanded[1] + STEP_RETRY)
                                        - time.monotonic()))
            if time.monotonic() > deadline and self.state is not target:
                raise DriveError(f'{self.name} drive: {state.name if state else "no statusword"} '
                                 f'instead of {target.name} after {timeout} s')
