"""NDI framing: CRC-16/ARC check values, TX fields, BX framing, corrupted CRCs."""
import struct

import pytest

from sim_plant import ndi_wire as w


@pytest.mark.parametrize('text, crc', [
    ('INIT:', 0xE3A5), ('OKAY', 0xA896), ('RESET', 0xBE6F), ('TX:0801', 0xC19B),
    ('BX:0801', 0x00EC), ('COMM:50000', 0x0048), ('00', 0x1414)])
def test_crc16_arc_check_values_of_the_facts_file(text, crc):
    assert w.crc16(text.encode()) == crc


def test_crc16_arc_standard_check_value_and_continuation():
    assert w.crc16(b'123456789') == 0xBB3D             # the catalogue's check value of CRC-16/ARC
    assert w.crc16(b'6789', w.crc16(b'12345')) == 0xBB3D


def test_text_reply_and_error_reply():
    assert w.text_reply('OKAY') == b'OKAYA896\r'
    assert w.text_reply('RESET') == b'RESETBE6F\r'
    reply = w.error_reply(0x0C)
    assert reply[:7] == b'ERROR0C' and int(reply[7:11], 16) == w.crc16(b'ERROR0C')


def test_tx_transform_fields_scale_sign_and_clip():
    t = w.tx_transform((1.0, -0.5, 0.25, -0.00004), (12.345, -0.004, 99999.0), 0.25)
    assert len(t) == 51
    assert [t[i:i + 6] for i in range(0, 24, 6)] == ['+10000', '-05000', '+02500', '+00000']
    assert [t[24 + 7 * i:31 + 7 * i] for i in range(3)] == ['+001234', '+000000', '+999999']
    assert t[45:] == '+02500'


def test_bx_framing_header_and_body_crcs():
    records = [w.Record(0x0A, 'valid', 0x31, 7, (0.5, 0.5, -0.5, 0.5), (1.0, -2.0, 3.5), 0.25),
               w.Record(0x0B, 'missing', 0x31, 7), w.Record(0x0C, 'disabled', 0x11, 7)]
    reply = w.bx_reply(records, 0x20)
    assert reply[:2] == b'\xc4\xa5'
    (length,) = struct.unpack('<H', reply[2:4])
    assert struct.unpack('<H', reply[4:6])[0] == w.crc16(reply[:4])
    body = reply[6:-2]
    assert len(body) == length == 1 + (2 + 32 + 8) + (2 + 8) + 2 + 2
    assert struct.unpack('<H', reply[-2:])[0] == w.crc16(body)
    assert w.crc16(reply[:-2]) == w.crc16(body)        # ndicapi checks the CRC of all but the CRC
    assert body[:3] == b'\x03\x0a\x01'
    assert struct.unpack('<8f', body[3:35]) == (0.5, 0.5, -0.5, 0.5, 1.0, -2.0, 3.5, 0.25)
    assert struct.unpack('<II', body[35:43]) == (0x31, 7)
    assert body[43:45] == b'\x0b\x02' and struct.unpack('<II', body[45:53]) == (0x31, 7)
    assert body[53:55] == b'\x0c\x04'
    assert struct.unpack('<H', body[55:57]) == (0x20,)


@pytest.mark.parametrize('reply', [
    w.text_reply('OKAY'), w.bx_reply([w.Record(0x0A, 'missing', 0x31, 1)], 0)])
def test_corrupt_crc_changes_only_the_crc(reply):
    bad = w.corrupt_crc(reply)
    assert len(bad) == len(reply) and bad != reply
    n = 2 if reply.startswith(w.BX_START) else 5
    assert bad[:-n] == reply[:-n]
    assert bad.endswith(b'\r') == reply.endswith(b'\r')
