"""
NDI combined-API framing: CRC-16/ARC, error codes, status bits, TX and BX records.

Facts from ../shared/ndi-aurora.md (checked against ndicapi 3.7.6): a reply
is its body, 4 upper-case hex CRC digits and CR; the CRC is CRC-16/ARC
(reflected polynomial 0xA001, initial 0, no final XOR) over the body. A BX
reply is binary: ``C4 A5``, u16 body length, u16 CRC of those 4 bytes, the
body, u16 CRC of the body (all little-endian). Error codes are ndicapi.h's.
Positions on the wire are in mm, as the Aurora reports them.
"""
import struct
from typing import NamedTuple

# error codes (ndicapi.h, NDI_*)
INVALID = 0x01              # unknown command
BAD_COMMAND_CRC = 0x04
COMM_FAIL = 0x06            # communication parameters not possible
PARAMETERS = 0x07           # wrong number or form of parameters
INVALID_PORT = 0x08         # no such port handle
INVALID_PRIORITY = 0x09     # PENA priority not S, D or B
BAD_MODE = 0x0C             # command invalid in the current mode
PORT_NOT_INIT = 0x0E
NOT_INITIALISED = 0x10      # INIT not yet sent
PARAMETER_RANGE = 0x23

# port status bits (8 hex digits in TX, u32 in BX)
OCCUPIED = 0x01
INITIALISED = 0x10
ENABLED = 0x20
OUT_OF_VOLUME = 0x40
PARTLY_OUT_OF_VOLUME = 0x80

# system status bits (4 hex digits in TX, u16 in BX)
FIELD_GENERATOR_DISCONNECTED = 0x20

# reply options of TX and BX
TRANSFORMS = 0x0001
NOT_NORMALLY_REPORTED = 0x0800      # also the transforms of coils out of volume

# per-handle status byte of a BX record
BX_VALID, BX_MISSING, BX_DISABLED = 0x01, 0x02, 0x04

BX_START = b'\xc4\xa5'      # 0xA5C4, little-endian


def _crc_table():
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
        table.append(crc)
    return tuple(table)


_TABLE = _crc_table()


def crc16(data: bytes, crc: int = 0) -> int:
    """Return the CRC-16/ARC of ``data`` (``crc``: the value to continue from)."""
    for byte in data:
        crc = (crc >> 8) ^ _TABLE[(crc ^ byte) & 0xFF]
    return crc


def text_reply(body: str) -> bytes:
    """Frame a text reply: ``body``, its CRC in 4 upper-case hex digits, CR."""
    data = body.encode('ascii')
    return data + b'%04X\r' % crc16(data)


def error_reply(code: int) -> bytes:
    """Build the ``ERRORxx`` reply of error ``code``."""
    return text_reply(f'ERROR{code:02X}')


def binary_reply(body: bytes) -> bytes:
    """Frame a BX reply: start, body length, header CRC, ``body``, body CRC."""
    header = BX_START + struct.pack('<H', len(body))
    return header + struct.pack('<H', crc16(header)) + body + struct.pack('<H', crc16(body))


def corrupt_crc(reply: bytes) -> bytes:
    """Give ``reply`` (text or BX) a wrong final CRC, every other byte kept."""
    if reply.startswith(BX_START):
        (crc,) = struct.unpack('<H', reply[-2:])
        return reply[:-2] + struct.pack('<H', crc ^ 0xFFFF)
    crc = int(reply[-5:-1], 16)
    return reply[:-5] + b'%04X\r' % (crc ^ 0xFFFF)


def _signed(value: float, scale: float, width: int) -> str:
    """Format ``value * scale`` as a sign and ``width - 1`` digits, clipped to what fits."""
    limit = 10 ** (width - 1) - 1
    return f'{max(-limit, min(limit, round(value * scale))):+0{width}d}'


def tx_transform(quaternion, position_mm, error_mm) -> str:
    """Format a TX transform, 51 characters: q0 qx qy qz x1e4, x y z mm x100, error x1e4."""
    return (''.join(_signed(q, 1e4, 6) for q in quaternion)
            + ''.join(_signed(x, 100.0, 7) for x in position_mm) + _signed(error_mm, 1e4, 6))


def bx_transform(quaternion, position_mm, error_mm) -> bytes:
    """Pack a BX transform, 32 bytes: 8 float32 q0 qx qy qz tx ty tz error."""
    return struct.pack('<8f', *quaternion, *position_mm, error_mm)


class Record(NamedTuple):
    """One port handle in a TX or BX reply; pose fields matter only when ``state`` is 'valid'."""

    handle: int
    state: str                  # 'valid', 'missing' or 'disabled'
    port_status: int
    frame_number: int
    quaternion: tuple = (1.0, 0.0, 0.0, 0.0)     # q0 qx qy qz
    position: tuple = (0.0, 0.0, 0.0)            # mm
    error: float = 0.0                           # mm


_TX_WORD = {'missing': 'MISSING', 'disabled': 'DISABLED'}
_BX_STATE = {'valid': BX_VALID, 'missing': BX_MISSING, 'disabled': BX_DISABLED}


def tx_reply(records, system_status: int) -> bytes:
    """Build a TX reply: count; per handle transform or word, status, frame, LF; system status."""
    parts = [f'{len(records):02X}']
    for r in records:
        what = _TX_WORD.get(r.state) or tx_transform(r.quaternion, r.position, r.error)
        parts.append(f'{r.handle:02X}{what}{r.port_status:08X}{r.frame_number:08X}\n')
    parts.append(f'{system_status:04X}')
    return text_reply(''.join(parts))


def bx_reply(records, system_status: int) -> bytes:
    """Build a BX reply: u8 count; per handle u8 handle, u8 state, [transform], [status, frame]."""
    body = [bytes([len(records)])]
    for r in records:
        body.append(bytes([r.handle, _BX_STATE[r.state]]))
        if r.state == 'valid':
            body.append(bx_transform(r.quaternion, r.position, r.error))
        if r.state != 'disabled':       # a disabled handle carries nothing more (ndicapi)
            body.append(struct.pack('<II', r.port_status, r.frame_number))
    body.append(struct.pack('<H', system_status))
    return binary_reply(b''.join(body))
