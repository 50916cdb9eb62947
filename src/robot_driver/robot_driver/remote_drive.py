"""One CiA 402 drive as the master sees it, through a canopen RemoteNode.

SDO set-up (profile velocity mode, ramps, heartbeats, PDO mapping), the
command RPDO, the feedback TPDOs, the drive's heartbeat and its EMCYs.
"""
import math
import threading
import time
from dataclasses import dataclass
from typing import Callable, Optional, Tuple

import canopen
from canopen.emcy import EmcyError

from . import cia402
from .bus_config import DriveConfig
from .cia402 import State

#: The mapping the master writes: RPDO1 asynchronous (255: applied at once);
#: TPDO1 the statusword, event-driven (255: sent when it changes), TPDO2 the
#: feedback, synchronous (1: on every SYNC). One feedback frame per drive and
#: SYNC instead of two: half the bus load of mapping the statusword on SYNC.
RPDO_MAP = {1: (255, (cia402.CONTROLWORD, cia402.TARGET_VELOCITY))}
TPDO_MAP = {1: (255, (cia402.STATUSWORD,)),
            2: (1, (cia402.POSITION_ACTUAL, cia402.VELOCITY_ACTUAL))}
#: The TPDOs every SYNC brings
SYNC_TPDOS = tuple(n for n, (trans_type, _) in TPDO_MAP.items() if 1 <= trans_type <= 240)


FAULT_STATES = (State.FAULT, State.FAULT_REACTION_ACTIVE)


class DriveError(RuntimeError):
    """A drive did not do what the master asked (no answer, refused state change, fault)."""


@dataclass(frozen=True)
class DriveStatus:
    """Per-drive part of the joint state."""

    state: str          # CiA 402 state name, or UNKNOWN before the first statusword
    nmt: str            # NMT state as last seen in the drive's heartbeat
    heartbeat_ok: bool
    fault: str          # latched fault reason, '' if none
    emcy: Tuple[int, ...]  # active EMCY error codes


class RemoteDrive:
    """Commands and watches one drive; ``on_fault(drive, reason)`` is called on EMCY and heartbeat events."""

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
        self.position_counts = 0
        self.velocity_counts = 0
        self.stamp = math.nan       # bus time of the newest position feedback
        self.controlword = 0
        self.target_counts = 0
        self.fault = ''
        self._last_heartbeat = -math.inf
        self.configured = False     # set up by configure(): PDOs mapped, heartbeat watched
        self.node.nmt.add_heartbeat_callback(self._on_heartbeat)
        self.node.emcy.add_callback(self._on_emcy)
        self.node.tpdo[1].add_callback(self._on_tpdo)
        self.node.tpdo[2].add_callback(self._on_tpdo)

    # --- feedback ---------------------------------------------------------
    @property
    def state(self) -> Optional[State]:
        return None if self.statusword is None else cia402.state_of(self.statusword)

    @property
    def position(self) -> float:
        return self.cfg.scaling.to_si(self.position_counts)

    @property
    def velocity(self) -> float:
        return self.cfg.scaling.to_si(self.velocity_counts)

    def _on_tpdo(self, pdo_map) -> None:
        with self._feedback:
            before = self.state
            for var in pdo_map:
                if var.index == cia402.STATUSWORD:
                    self.statusword = var.raw
                elif var.index == cia402.POSITION_ACTUAL:
                    self.position_counts = var.raw
                    self.stamp = pdo_map.timestamp
                elif var.index == cia402.VELOCITY_ACTUAL:
                    self.velocity_counts = var.raw
            self._feedback.notify_all()
        if self.state in FAULT_STATES and before not in FAULT_STATES:
            self._latch(f'drive went to {self.state.name}')

    def _on_heartbeat(self, nmt_state: int) -> None:
        self._last_heartbeat = time.monotonic()
        if nmt_state == 0 and self.configured:
            self._latch('drive rebooted (boot-up message)')

    def _on_emcy(self, emcy: EmcyError) -> None:
        if emcy.code:
            self._latch(f'EMCY {emcy}')

    def _latch(self, reason: str) -> None:
        if not self.fault:
            self.fault = reason
            self._on_fault(self, reason)

    def heartbeat_ok(self, now: float, multiplier: float) -> bool:
        """A heartbeat came within the last ``multiplier`` heartbeat periods."""
        return now - self._last_heartbeat <= multiplier * self.cfg.heartbeat_period

    def check_heartbeat(self, now: float, multiplier: float) -> None:
        """Latch a fault when a set-up drive's heartbeat is missing."""
        if self.configured and not self.heartbeat_ok(now, multiplier):
            self._latch(f'heartbeat lost (none for {multiplier * self.cfg.heartbeat_period:.3f} s)')

    def status(self, now: float, multiplier: float) -> DriveStatus:
        state = self.state
        return DriveStatus(state.name if state else 'UNKNOWN', self.node.nmt.state,
                           self.heartbeat_ok(now, multiplier), self.fault,
                           tuple(e.code for e in self.node.emcy.active))

    # --- set-up -----------------------------------------------------------
    def configure(self) -> None:
        """NMT pre-operational, SDO set-up and PDO mapping, statusword by SDO, then NMT operational."""
        cfg, sdo = self.cfg, self.node.sdo
        self.configured = False
        self.node.nmt.state = 'PRE-OPERATIONAL'
        try:
            sdo[cia402.MODES_OF_OPERATION].raw = cia402.PROFILE_VELOCITY_MODE
            ramp = cfg.scaling.to_counts(cfg.limits.max_acceleration)
            for index in (cia402.PROFILE_ACCELERATION, cia402.PROFILE_DECELERATION,
                          cia402.QUICK_STOP_DECELERATION):
                sdo[index].raw = ramp
            sdo[0x1016][1].raw = self._master_node_id << 16 | round(cfg.consumer_heartbeat_timeout * 1000)
            sdo[0x1017].raw = round(cfg.heartbeat_period * 1000)
            self._map(self.node.rpdo, RPDO_MAP)
            self._map(self.node.tpdo, TPDO_MAP)
            mode = sdo[cia402.MODES_OF_OPERATION_DISPLAY].raw
            with self._feedback:
                self.statusword = sdo[cia402.STATUSWORD].raw
        except (canopen.SdoAbortedError, canopen.SdoCommunicationError) as exc:
            raise DriveError(f'{self.name} drive (node {cfg.node_id}): SDO set-up failed: {exc}') from exc
        if mode != cia402.PROFILE_VELOCITY_MODE:
            raise DriveError(f'{self.name} drive: mode {mode} instead of profile velocity')
        self._last_heartbeat = time.monotonic()
        self.configured = True
        self.node.nmt.state = 'OPERATIONAL'

    @staticmethod
    def _map(pdo, layout: dict) -> None:
        """Write ``layout`` {map number: (transmission type, objects)}; disable every other map."""
        for number, pdo_map in pdo.map.items():
            trans_type, objects = layout.get(number, (None, ()))
            pdo_map.clear()
            for index in objects:
                pdo_map.add_variable(index)
            pdo_map.cob_id = pdo_map.predefined_cob_id
            pdo_map.trans_type = trans_type
            pdo_map.enabled = bool(objects)
            pdo_map.save()

    # --- commands ---------------------------------------------------------
    def write(self, controlword: Optional[int] = None, target_counts: Optional[int] = None) -> None:
        """Send RPDO1 (controlword + target velocity) at once."""
        if controlword is not None:
            self.controlword = controlword
        if target_counts is not None:
            self.target_counts = target_counts
        rpdo = self.node.rpdo[1]
        rpdo[cia402.CONTROLWORD].raw = self.controlword
        rpdo[cia402.TARGET_VELOCITY].raw = self.target_counts
        rpdo.transmit()

    def walk_to(self, target: State, timeout: float, lock: threading.Lock, fault_reset: bool = False) -> None:
        """Step the state machine to ``target`` (zero velocity), one statusword per step.

        A drive in FAULT is reset on the way only if ``fault_reset``. Writes
        hold ``lock`` (the master's); waiting does not.
        """
        deadline = time.monotonic() + timeout
        while self.state is not target:
            if self.state is State.FAULT and not fault_reset:
                raise DriveError(f'{self.name} drive in FAULT ({self.fault or "before this master"}): '
                                 'recover() first')
            state = self.state
            if state is not None:
                controlword = cia402.next_controlword(state, target, self.controlword)
                if controlword is not None:
                    with lock:
                        self.write(controlword, 0)
            with self._feedback:
                self._feedback.wait(max(0.0, deadline - time.monotonic()))
            if time.monotonic() > deadline and self.state is not target:
                raise DriveError(f'{self.name} drive: {state.name if state else "no statusword"} '
                                 f'instead of {target.name} after {timeout} s')
