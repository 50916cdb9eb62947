"""Status bits by name."""
from needle_tracker import tracker_status as ts


def test_port_bits_by_name_and_unknown_bits_in_hex():
    assert ts.names(0x31, ts.PORT_BITS) == ['occupied', 'initialised', 'enabled']
    assert ts.port_text(0x00F1) == \
        '0x00F1 (occupied, initialised, enabled, out of volume, partly out of volume)'
    assert ts.port_text(0x1100) == '0x1100 (coil broken, processing exception)'
    assert ts.port_text(0x8002) == '0x8002 (other bits 0x8002)'
    assert ts.port_text(0) == '0x0000 (none)'


def test_system_bits_by_name():
    assert ts.system_text(0x24) == '0x0024 (CRC error, field generator disconnected)'
    assert ts.names(0xC0, ts.SYSTEM_BITS) == ['a handle became occupied',
                                              'a handle became unoccupied']


def test_the_bits_that_void_a_transform():
    for bit in (ts.OUT_OF_VOLUME, ts.PARTLY_OUT_OF_VOLUME, ts.COIL_BROKEN,
                ts.PROCESSING_EXCEPTION):
        assert ts.PORT_INVALID & bit
    assert not ts.PORT_INVALID & (ts.OCCUPIED | ts.INITIALISED | ts.ENABLED)
    assert ts.SYSTEM_INVALID == ts.HARDWARE_FAILURE | ts.FIELD_GENERATOR_DISCONNECTED
