"""
What a canopen (2.4) LocalNode lacks to act as a PDO device.

LocalNode keeps PDO maps but neither applies a received RPDO to its object
dictionary nor sends its TPDOs on SYNC. This glue does both, only in NMT
OPERATIONAL, and re-reads the maps from the node's own object dictionary
whenever the node enters OPERATIONAL, i.e. after the master has written them
by SDO. RPDOs are applied on reception (asynchronous transmission types);
TPDOs of types 1..240 are sent on every n-th SYNC; event-driven TPDOs (types
254, 255) when their data changed (:meth:`PdoGlue.send_changed`, called by the
device after every change it makes), no sooner than their inhibit time
(0x1800 sub 3, 100 us units) after the last one, and once on entering
OPERATIONAL. (Their event timer, 0x1800 sub 5, is not simulated.)

Fault injection: :meth:`PdoGlue.drop_rpdos` makes the device ignore every
RPDO for a while, as a drive does whose receive buffer overflows or whose
frames a noisy cable corrupts; the RPDOs applied are logged with their bus
time (``applied``), so that a test can time the first one after the window.
"""
import collections
import math
import threading
import time

import canopen
from robot_driver import cob_id

EVENT_DRIVEN = (254, 255)


class PdoGlue:
    """Applies RPDOs and sends TPDOs on SYNC for ``node`` (already on its network)."""

    def __init__(self, node: canopen.LocalNode):
        self.node = node
        self._sync_count = 0
        self._events = threading.Lock()
        self._sent = {}                 # event-driven TPDO number -> (data sent, monotonic time)
        self._drop_until = -math.inf    # monotonic time until which RPDOs are ignored
        #: (bus timestamp, monotonic time, {(index, subindex): raw value}) of the RPDOs applied
        self.applied = collections.deque(maxlen=1000)
        #: (bus timestamp, monotonic time) of the RPDOs ignored by :meth:`drop_rpdos`
        self.dropped = collections.deque(maxlen=1000)
        # Subscribed after the node's own NMT handler, so the new state is set when this runs.
        node.network.subscribe(cob_id.NMT, self._on_nmt)
        node.network.subscribe(cob_id.SYNC, self._on_sync)
        for pdo_map in node.rpdo.map.values():
            pdo_map.add_callback(self._on_rpdo)

    @property
    def operational(self) -> bool:
        return self.node.nmt.state == 'OPERATIONAL'

    def _on_nmt(self, can_id, data, timestamp) -> None:
        if data[1] in (0, self.node.id) and self.operational:
            self.node.rpdo.read()
            self.node.tpdo.read()
            with self._events:
                self._sent.clear()
            self.send_changed()

    def drop_rpdos(self, duration: float) -> float:
        """Ignore every RPDO for ``duration`` s from now; returns the window's end (monotonic)."""
        self._drop_until = time.monotonic() + duration
        return self._drop_until

    def _on_rpdo(self, pdo_map) -> None:
        if not (self.operational and pdo_map.enabled):
            return
        now = time.monotonic()
        if now < self._drop_until:
            self.dropped.append((pdo_map.timestamp, now))
            return
        for var in pdo_map.map:
            self.node.set_data(var.index, var.subindex, var.get_data())
        self.applied.append((pdo_map.timestamp, now,
                             {(var.index, var.subindex): var.raw for var in pdo_map.map}))

    def _on_sync(self, can_id, data, timestamp) -> None:
        if not self.operational:
            return
        self._sync_count += 1
        for pdo_map in self.node.tpdo.map.values():
            if (pdo_map.enabled and 1 <= pdo_map.trans_type <= 240
                    and self._sync_count % pdo_map.trans_type == 0):
                for var in pdo_map.map:
                    var.set_data(self.node.get_data(var.index, var.subindex))
                pdo_map.transmit()

    def send_changed(self) -> None:
        """Send each event-driven TPDO whose mapped data differ from what it last sent."""
        if not self.operational:
            return
        with self._events:
            for number, pdo_map in self.node.tpdo.map.items():
                if not (pdo_map.enabled and pdo_map.trans_type in EVENT_DRIVEN):
                    continue
                data = tuple(self.node.get_data(var.index, var.subindex) for var in pdo_map.map)
                last, at = self._sent.get(number, (None, -math.inf))
                now = time.monotonic()
                if data == last or now - at < (pdo_map.inhibit_time or 0) * 1e-4:
                    continue
                for var, value in zip(pdo_map.map, data):
                    var.set_data(value)
                pdo_map.transmit()
                self._sent[number] = (data, now)
