"""What a canopen (2.4) LocalNode lacks to act as a PDO device.

LocalNode keeps PDO maps but neither applies a received RPDO to its object
dictionary nor sends its TPDOs on SYNC. This glue does both, only in NMT
OPERATIONAL, and re-reads the maps from the node's own object dictionary
whenever the node enters OPERATIONAL, i.e. after the master has written them
by SDO. RPDOs are applied on reception (asynchronous transmission types);
TPDOs of types 1..240 are sent on every n-th SYNC.
"""
import canopen

SYNC_COB_ID = 0x80
NMT_COB_ID = 0


class PdoGlue:
    """Applies RPDOs and sends TPDOs on SYNC for ``node`` (already on its network)."""

    def __init__(self, node: canopen.LocalNode):
        self.node = node
        self._sync_count = 0
        # Subscribed after the node's own NMT handler, so the new state is set when this runs.
        node.network.subscribe(NMT_COB_ID, self._on_nmt)
        node.network.subscribe(SYNC_COB_ID, self._on_sync)
        for pdo_map in node.rpdo.map.values():
            pdo_map.add_callback(self._on_rpdo)

    @property
    def operational(self) -> bool:
        return self.node.nmt.state == 'OPERATIONAL'

    def _on_nmt(self, can_id, data, timestamp) -> None:
        if data[1] in (0, self.node.id) and self.operational:
            self.node.rpdo.read()
            self.node.tpdo.read()

    def _on_rpdo(self, pdo_map) -> None:
        if self.operational and pdo_map.enabled:
            for var in pdo_map.map:
                self.node.set_data(var.index, var.subindex, var.get_data())

    def _on_sync(self, can_id, data, timestamp) -> None:
        if not self.operational:
            return
        self._sync_count += 1
        for pdo_map in self.node.tpdo.map.values():
            if pdo_map.enabled and 1 <= pdo_map.trans_type <= 240 and self._sync_count % pdo_map.trans_type == 0:
                for var in pdo_map.map:
                    var.set_data(self.node.get_data(var.index, var.subindex))
                pdo_map.transmit()
