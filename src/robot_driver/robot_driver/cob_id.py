"""
CAN identifiers of CiA 301's predefined connection set (11-bit COB-IDs).

The drives use the predefined set; the master, the simulated drives and the
tests name frames with these functions instead of raw numbers.
"""

NMT = 0x000
SYNC = 0x080


def emcy(node_id: int) -> int:
    """EMCY of ``node_id``."""
    return 0x080 + node_id


def tpdo(n: int, node_id: int) -> int:
    """TPDO ``n`` (1-4) of ``node_id``: a frame the drive sends."""
    return 0x080 + 0x100 * n + node_id


def rpdo(n: int, node_id: int) -> int:
    """RPDO ``n`` (1-4) of ``node_id``: a frame the drive receives."""
    return 0x100 + 0x100 * n + node_id


def sdo_response(node_id: int) -> int:
    """SDO server -> client of ``node_id``."""
    return 0x580 + node_id


def sdo_request(node_id: int) -> int:
    """SDO client -> server of ``node_id``."""
    return 0x600 + node_id


def heartbeat(node_id: int) -> int:
    """Heartbeat (and boot-up) of ``node_id``."""
    return 0x700 + node_id
