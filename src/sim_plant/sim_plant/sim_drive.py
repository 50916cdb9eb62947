"""
A simulated CiA 402 servo drive (profile velocity mode) on a python-can bus.

The drive is a canopen LocalNode on the generic CiA 402 object dictionary
(robot_driver's EDS): SDO server, NMT, heartbeat producer, EMCY, and through
:class:`PdoGlue` its RPDO and TPDOs. It runs the CiA 402 state machine of
robot_driver.cia402, watches the master's heartbeat (0x1016) and faults when it
is lost, and moves a shaft: the demand velocity ramps to the target velocity
(0x60FF) at the profile acceleration/deceleration (0x6083/0x6084, quick stop
0x6085 when stopping), the shaft velocity follows the demand with a
first-order lag, and the encoder position integrates the shaft velocity.

Time is explicit: :meth:`SimDrive.advance` moves the clock by ``dt`` in
substeps of at most 1 ms and returns the shaft's mean velocity in each (SI),
so a caller can integrate the needle tip with the same substeps.

Fault injection, for tests of a master against a drive that misbehaves as
real ones do: a fault (EMCY), a jam (following error), a pulled cable, RPDOs
lost for a window (:meth:`SimDrive.drop_rpdos`), SDO answers that come late
(:meth:`SimDrive.set_sdo_delay`), the mode of operation changed by the drive
itself (:meth:`SimDrive.set_mode`), and a fault whose cause persists, so
that a fault reset is ignored (:meth:`SimDrive.set_fault_persistent`).
"""
import math
import queue
import threading
import time
from typing import Tuple

import can
import canopen
import numpy as np
from robot_driver import cia402, cob_id
from robot_driver.can_bus import NOTIFIER_CYCLE
from robot_driver.cia402 import State
from robot_driver.scaling import AxisScaling

from .pdo_glue import PdoGlue

MAX_SUBSTEP = 1e-3
EMCY_GENERIC = 0x1000
EMCY_HEARTBEAT = 0x8130          # life guard / heartbeat error
EMCY_FOLLOWING_ERROR = 0x8611
ERROR_REGISTER = 0x1001
CONSUMER_HEARTBEAT = (0x1016, 1)
_PARAMETERS = [(i, 0) for i in (cia402.TARGET_VELOCITY, cia402.MODES_OF_OPERATION,
                                cia402.PROFILE_ACCELERATION,
                                cia402.PROFILE_DECELERATION, cia402.QUICK_STOP_DECELERATION,
                                cia402.FOLLOWING_ERROR_WINDOW,
                                cia402.FOLLOWING_ERROR_TIMEOUT)] + [CONSUMER_HEARTBEAT]


def substeps(dt: float) -> Tuple[int, float]:
    """
    Return the number and length of the substeps of ``dt``, each <= 1 ms.

    :meth:`SimDrive.advance` splits ``dt`` into them.
    """
    n = math.ceil(dt / MAX_SUBSTEP - 1e-9) if dt > 0 else 0
    return n, (dt / n if n else 0.0)


def _lag(v: float, d0: float, d1: float, h: float, tau: float) -> Tuple[float, float]:
    """
    First-order lag ``tau v' = d - v`` over ``h`` with the demand ``d`` linear from d0 to d1.

    Exact: the end velocity and the mean velocity (distance / h).
    """
    slope = (d1 - d0) / h
    decay = math.exp(-h / tau)
    transient = v - d0 + slope * tau
    end = d1 - slope * tau + transient * decay
    mean = d0 + slope * (h / 2 - tau) + transient * tau * (1 - decay) / h
    return end, mean


class _DriveNetwork(canopen.Network):
    """The drive's own connection to the bus, with a cable that can be pulled (drive silent)."""

    plugged = True

    def notify(self, can_id, data, timestamp):
        if self.plugged:
            super().notify(can_id, data, timestamp)

    def send_message(self, can_id, data, remote=False):
        if self.plugged:
            super().send_message(can_id, data, remote)


class SimDrive:
    """One simulated drive; owns ``bus``. ``scaling`` is the true mechanics of its axis."""

    def __init__(self, bus: can.BusABC, node_id: int, scaling: AxisScaling, lag: float = 0.002,
                 position: float = 0.0):
        """
        ``lag``: time constant of the shaft velocity (s).

        ``position``: initial shaft position (m or rad).
        """
        self.scaling = scaling
        self.lag = lag
        self.time = 0.0
        self._lock = threading.RLock()
        self._position = float(scaling.to_counts(position))   # counts, exact
        self._velocity = 0.0                                   # shaft, counts/s
        self._demand = 0.0                                     # profile generator, counts/s
        self._position_demand = self._position
        self._following_time = 0.0
        self._controlword = 0
        self._error_code = 0
        self._blocked = False
        # sim time of the last master heartbeat; None: not watching
        self._master_heartbeat = None
        self._heartbeat_cob_id = None
        self._fault_persistent = False
        self.sdo_delay = 0.0              # s an SDO answer comes late (wall clock)
        self._sdo_queue = queue.Queue()
        self.state = State.NOT_READY

        self.network = _DriveNetwork(bus)
        self.network.NOTIFIER_CYCLE = NOTIFIER_CYCLE
        self.network.connect()
        self.node = canopen.LocalNode(node_id, cia402.EDS_FILE)
        self.network.add_node(self.node)
        # SDO requests pass through a queue of their own, so that answers can be made late
        self.network.unsubscribe(self.node.sdo.rx_cobid, self.node.sdo.on_request)
        self.network.subscribe(self.node.sdo.rx_cobid, self._on_sdo_request)
        threading.Thread(target=self._serve_sdo, name=f'sim_drive_{node_id}_sdo',
                         daemon=True).start()
        self._pdo = PdoGlue(self.node)
        # what the physics reads
        self._od = {(i, s): self._od_object(i, s).default for i, s in _PARAMETERS}
        self.node.add_write_callback(self._on_write)
        self.node.add_read_callback(self._on_read)
        self.node.nmt.state = 'INITIALISING'      # boot-up message
        self.node.nmt.state = 'PRE-OPERATIONAL'   # starts the heartbeat if 0x1017 is set
        self.state = State.SWITCH_ON_DISABLED

    # --- host side --------------------------------------------------------
    @property
    def position(self) -> float:
        """Return the true shaft position, in m or rad."""
        return self.scaling.to_si(self._position)

    @property
    def velocity(self) -> float:
        """Return the true shaft velocity, in m/s or rad/s."""
        return self.scaling.to_si(self._velocity)

    @property
    def watching_master(self) -> bool:
        """
        Whether the consumer heartbeat (0x1016) watches the master.

        It had one since it was set.
        """
        return self._master_heartbeat is not None

    def advance(self, dt: float) -> np.ndarray:
        """Move the clock by ``dt`` (s); the shaft's mean velocity in each substep (SI)."""
        n, h = substeps(dt)
        out = np.empty(n)
        with self._lock:
            for i in range(n):
                out[i] = self._substep(h)
            self._pdo.send_changed()
        return self.scaling.to_si(out)

    def close(self) -> None:
        self.node.nmt.stop_heartbeat()
        self._sdo_queue.put(None)
        self.network.disconnect()

    # --- fault injection --------------------------------------------------
    def inject_fault(self, code: int = EMCY_GENERIC) -> None:
        """
        Inject a drive fault: EMCY ``code``, then FAULT.

        In between FAULT_REACTION_ACTIVE (ramp to zero).
        """
        with self._lock:
            self._fault(code)

    def set_blocked(self, blocked: bool) -> None:
        """Block the shaft (a jam): the following error grows until the drive faults (0x8611)."""
        with self._lock:
            self._blocked = blocked

    def set_silent(self, silent: bool) -> None:
        """Pull (or plug back) the drive's cable: it neither hears nor sends anything."""
        with self._lock:
            self.network.plugged = not silent
            if silent:
                self.node.nmt.stop_heartbeat()
            else:
                self.node.nmt.start_heartbeat(self.node.sdo[0x1017].raw)

    def drop_rpdos(self, duration: float) -> float:
        """Ignore every RPDO for ``duration`` s from now; the window's end (monotonic)."""
        return self._pdo.drop_rpdos(duration)

    @property
    def rpdos_applied(self):
        """(bus timestamp, monotonic time, {(index, subindex): value}) of the RPDOs applied."""
        return self._pdo.applied

    @property
    def rpdos_dropped(self):
        """(bus timestamp, monotonic time) of the RPDOs ignored by :meth:`drop_rpdos`."""
        return self._pdo.dropped

    def set_sdo_delay(self, delay: float) -> None:
        """Answer every SDO request ``delay`` s (wall clock) after it came, in order."""
        self.sdo_delay = delay

    def set_mode(self, mode: int) -> None:
        """
        Switch the mode of operation (0x6060/0x6061) from the drive's side.

        As a drive's own panel or a second master would; out of profile velocity mode the shaft
        stops.
        """
        with self._lock:
            self._od[(cia402.MODES_OF_OPERATION, 0)] = mode
            self._pdo.send_changed()

    def set_fault_persistent(self, persistent: bool) -> None:
        """While True a fault reset leaves the drive in FAULT (its cause persists)."""
        with self._lock:
            self._fault_persistent = persistent

    # --- SDO server -------------------------------------------------------
    def _on_sdo_request(self, can_id, data, timestamp):
        self._sdo_queue.put((time.monotonic(), can_id, bytes(data), timestamp))

    def _serve_sdo(self) -> None:
        while (item := self._sdo_queue.get()) is not None:
            received, can_id, data, timestamp = item
            wait = received + self.sdo_delay - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            try:
                self.node.sdo.on_request(can_id, data, timestamp)
            except Exception:   # noqa: BLE001 - a closed bus at shutdown: the answer is moot
                pass

    # --- physics ----------------------------------------------------------
    def _substep(self, h: float) -> float:
        self.time += h
        self._watch_heartbeat()
        od = self._od
        moving = self.state is State.OPERATION_ENABLED and od[(cia402.MODES_OF_OPERATION, 0)] == \
            cia402.PROFILE_VELOCITY_MODE
        target = od[(cia402.TARGET_VELOCITY, 0)] if moving else 0.0
        if not moving:
            rate = od[(cia402.QUICK_STOP_DECELERATION, 0)]
        elif abs(target) > abs(self._demand) and target * self._demand >= 0:
            rate = od[(cia402.PROFILE_ACCELERATION, 0)]
        else:
            rate = od[(cia402.PROFILE_DECELERATION, 0)]
        start = self._demand
        self._demand += min(max(target - start, -rate * h), rate * h)
        if self.state is State.FAULT_REACTION_ACTIVE and self._demand == 0.0:
            self.state = State.FAULT
        if self._blocked:
            self._velocity, mean = 0.0, 0.0
        else:
            self._velocity, mean = _lag(self._velocity, start, self._demand, h, self.lag)
        self._position += mean * h
        self._watch_following_error(h, moving)
        return mean

    def _watch_following_error(self, h: float, moving: bool) -> None:
        if not moving:
            self._position_demand = self._position
            self._following_time = 0.0
            return
        self._position_demand += self._demand * h
        if (abs(self._position_demand - self._position)
                <= self._od[(cia402.FOLLOWING_ERROR_WINDOW, 0)]):
            self._following_time = 0.0
            return
        self._following_time += h
        if self._following_time > self._od[(cia402.FOLLOWING_ERROR_TIMEOUT, 0)] / 1000:
            self._fault(EMCY_FOLLOWING_ERROR)

    def _watch_heartbeat(self) -> None:
        timeout = (self._od[CONSUMER_HEARTBEAT] & 0xFFFF) / 1000
        if (timeout and self._master_heartbeat is not None
                and self.time - self._master_heartbeat > timeout):
            self._master_heartbeat = None     # watch again from the next heartbeat
            self._fault(EMCY_HEARTBEAT)

    def _fault(self, code: int) -> None:
        if self.state in (State.FAULT, State.FAULT_REACTION_ACTIVE):
            return
        self._error_code = code
        self.state = State.FAULT_REACTION_ACTIVE
        self.node.emcy.send(code, register=1)
        self._pdo.send_changed()

    # --- object dictionary ------------------------------------------------
    def _od_object(self, index: int, subindex: int):
        obj = self.node.object_dictionary[index]
        return obj if isinstance(obj, canopen.objectdictionary.ODVariable) else obj[subindex]

    def _on_write(self, index, subindex, od, data):
        value = od.decode_raw(data)
        with self._lock:
            if index == cia402.CONTROLWORD:
                self._on_controlword(value)
            elif (index, subindex) == CONSUMER_HEARTBEAT:
                self._watch_master(value >> 16 & 0x7F)
            if (index, subindex) in self._od:
                self._od[(index, subindex)] = value
            if index == cia402.CONTROLWORD:
                self._pdo.send_changed()       # the new statusword at once, as a drive does

    def _on_controlword(self, controlword: int) -> None:
        before = self.state
        if before is State.FAULT and self._fault_persistent:
            self._controlword = controlword
            return
        self.state = cia402.transition(before, controlword, self._controlword)
        self._controlword = controlword
        if before is State.FAULT and self.state is not State.FAULT:
            self._error_code = 0
            self.node.emcy.reset()

    def _watch_master(self, master_id: int) -> None:
        """
        Listen to the heartbeat of ``master_id`` (0: to none).

        Watching starts at its first heartbeat.
        """
        if self._heartbeat_cob_id is not None:
            self.network.unsubscribe(self._heartbeat_cob_id, self._on_master_heartbeat)
        self._heartbeat_cob_id = cob_id.heartbeat(master_id) if master_id else None
        self._master_heartbeat = None
        if self._heartbeat_cob_id is not None:
            self.network.subscribe(self._heartbeat_cob_id, self._on_master_heartbeat)

    def _on_master_heartbeat(self, can_id, data, timestamp):
        with self._lock:
            self._master_heartbeat = self.time

    def _on_read(self, index, subindex, od):
        with self._lock:
            if index == cia402.STATUSWORD:
                return cia402.statusword(self.state)
            if index == cia402.POSITION_ACTUAL:
                return round(self._position)
            if index == cia402.VELOCITY_ACTUAL:
                return round(self._velocity)
            if index == cia402.MODES_OF_OPERATION_DISPLAY:
                return self._od[(cia402.MODES_OF_OPERATION, 0)]
            if index == cia402.ERROR_CODE:
                return self._error_code
            if index == ERROR_REGISTER:
                return int(self._error_code != 0)
        return None
