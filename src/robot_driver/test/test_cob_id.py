"""COB-IDs of CiA 301's predefined connection set, as the drives' EDS and canopen use them."""
import canopen
from robot_driver import cob_id
from robot_driver.cia402 import EDS_FILE


def test_the_pdo_identifiers_are_canopens_predefined_ones():
    node = canopen.RemoteNode(2, EDS_FILE)
    for n in range(1, 5):
        assert cob_id.tpdo(n, 2) == node.tpdo[n].predefined_cob_id
        assert cob_id.rpdo(n, 2) == node.rpdo[n].predefined_cob_id


def test_the_fixed_identifiers():
    assert (cob_id.NMT, cob_id.SYNC, cob_id.emcy(3), cob_id.heartbeat(3)) == (0, 0x80, 0x83, 0x703)
    assert (cob_id.sdo_request(3), cob_id.sdo_response(3)) == (0x603, 0x583)
