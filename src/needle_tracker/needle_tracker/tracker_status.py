"""NDI Aurora port and system status bits, and their names for diagnostics."""

OCCUPIED = 0x0001
INITIALISED = 0x0010
ENABLED = 0x0020
OUT_OF_VOLUME = 0x0040
PARTLY_OUT_OF_VOLUME = 0x0080
COIL_BROKEN = 0x0100
PROCESSING_EXCEPTION = 0x1000

SYNC_ERROR = 0x01
CRC_ERROR = 0x04
RECOVERABLE_EXCEPTION = 0x08
HARDWARE_FAILURE = 0x10
FIELD_GENERATOR_DISCONNECTED = 0x20
HANDLE_OCCUPIED = 0x40
HANDLE_UNOCCUPIED = 0x80

PORT_BITS = (
    (OCCUPIED, 'occupied'),
    (INITIALISED, 'initialised'),
    (ENABLED, 'enabled'),
    (OUT_OF_VOLUME, 'out of volume'),
    (PARTLY_OUT_OF_VOLUME, 'partly out of volume'),
    (COIL_BROKEN, 'coil broken'),
    (PROCESSING_EXCEPTION, 'processing exception'),
)
SYSTEM_BITS = (
    (SYNC_ERROR, 'sync error'),
    (CRC_ERROR, 'CRC error'),
    (RECOVERABLE_EXCEPTION, 'recoverable exception'),
    (HARDWARE_FAILURE, 'hardware failure'),
    (FIELD_GENERATOR_DISCONNECTED, 'field generator disconnected'),
    (HANDLE_OCCUPIED, 'a handle became occupied'),
    (HANDLE_UNOCCUPIED, 'a handle became unoccupied'),
)

#: Port bits that void a coil's transform. Out of volume, wholly or partly, is
#: never a valid sample: the Aurora still solves the coil there (reply option
#: 0x0800) but with an accuracy it does not vouch for.
PORT_INVALID = OUT_OF_VOLUME | PARTLY_OUT_OF_VOLUME | COIL_BROKEN | PROCESSING_EXCEPTION
#: System bits that void every transform of the frame.
SYSTEM_INVALID = HARDWARE_FAILURE | FIELD_GENERATOR_DISCONNECTED


def names(value: int, bits) -> list:
    """Name the bits of ``value`` that are set, in order; bits without a name as one hex entry."""
    out = [name for bit, name in bits if value & bit]
    rest = value & ~sum(bit for bit, _ in bits)
    if rest:
        out.append(f'other bits 0x{rest:X}')
    return out


def describe(value: int, bits) -> str:
    """Give ``value`` in hex with the names of its bits, e.g. ``0x0031 (occupied, enabled)``."""
    return f"0x{value:04X} ({', '.join(names(value, bits)) or 'none'})"


def port_text(value: int) -> str:
    """Describe a port status for diagnostics."""
    return describe(value, PORT_BITS)


def system_text(value: int) -> str:
    """Describe a system status for diagnostics."""
    return describe(value, SYSTEM_BITS)
