"""
The link's decoding, connect sequence and error types, on a stand-in for ndicapy.

The same link against ndicapy and the wire-level emulator is in test_link_emulator.py.
"""
import math
import time

from needle_model.so3 import exp_so3, quat_from_matrix
from needle_tracker import aurora_link as al
from needle_tracker import tracker_status as ts
import numpy as np
import pytest

TIP, TARGET = 0x0A, 0x0B
SEEN = ts.OCCUPIED | ts.INITIALISED | ts.ENABLED


def ndi_transform(rotation, position_mm, error_mm=0.3):
    """Return ndicapy's tuple (q0 qx qy qz x y z err) for a rotation and a position [mm]."""
    x, y, z, w = quat_from_matrix(rotation)
    return (w, x, y, z, *position_mm, error_mm)


class FakeNdicapy:
    """Answers as ndicapy does: replies without CRC, OSError with ndiGetError's code set."""

    def __init__(self, enabled=(TIP, TARGET)):
        self.sent, self.failures, self.error = [], {}, 0
        self.phsr = {'02': list(enabled), '03': list(enabled), '04': list(enabled)}
        self.transforms = {}
        self.ports = {h: SEEN for h in enabled}
        self.frames = {h: 7 for h in enabled}
        self.system = 0
        self.closed = 0

    def ndiOpen(self, path):
        return None if path == '/dev/absent' else object()

    def ndiClose(self, dev):
        self.closed += 1

    def ndiCommand(self, dev, command):
        self.sent.append(command)
        codes = self.failures.get(command)
        if codes:
            self.error = codes.pop(0)
            raise OSError(f'Error {self.error:#06x}')
        self.error = 0
        if command and command.startswith('PHSR:'):
            self.listed = self.phsr[command[5:]]
            return f'{len(self.listed):02X}'
        return '' if command in ('TX:0801', None) else 'OKAY'

    def ndiGetError(self, dev):
        return self.error

    def ndiErrorString(self, code):
        return f'ndicapi error {code}'

    def ndiGetPHSRNumberOfHandles(self, dev):
        return len(self.listed)

    def ndiGetPHSRHandle(self, dev, i):
        return self.listed[i]

    def _handle(self, key):
        assert isinstance(key, bytes) and len(key) == 1      # ndicapy's 'c' argument
        return key[0]

    def ndiGetTXTransform(self, dev, key):
        return self.transforms.get(self._handle(key), 'DISABLED')

    def ndiGetTXPortStatus(self, dev, key):
        return self.ports.get(self._handle(key), 0)

    def ndiGetTXFrame(self, dev, key):
        return self.frames.get(self._handle(key), 0)

    def ndiGetTXSystemStatus(self, dev):
        return self.system


def link_on(api, handles=(TIP, TARGET), **config):
    link = al.AuroraLink(al.LinkConfig('/dev/fake', handles, **config), api=api)
    link.open()
    return link


def test_a_visible_coil_in_metres_with_its_axis():
    r = exp_so3([0.4, -0.3, 1.2])
    for name, column in (('x', 0), ('y', 1), ('z', 2)):
        coil = al.decode_coil(TIP, ndi_transform(r, (12.5, -40.25, -180.0)), SEEN, 42, 0,
                              al.COIL_AXES[name])
        assert coil.visible and coil.state == al.VISIBLE and coil.frame_number == 42
        assert np.allclose(coil.position, [0.0125, -0.04025, -0.18])
        assert np.allclose(coil.axis, r[:, column]) and coil.rms_error == pytest.approx(0.3e-3)


def test_the_roll_about_the_coil_axis_is_not_used():
    r = exp_so3([0.4, -0.3, 1.2])
    axes = [al.decode_coil(TIP, ndi_transform(r @ exp_so3([0, 0, roll]), (0, 0, 0)), SEEN, 1, 0,
                           al.COIL_AXES['z']).axis for roll in np.linspace(-3, 3, 7)]
    assert np.allclose(axes, r[:, 2])


@pytest.mark.parametrize('port, system, state', [
    (SEEN | ts.OUT_OF_VOLUME, 0, 'out of volume'),
    (SEEN | ts.PARTLY_OUT_OF_VOLUME, 0, 'partly out of volume'),
    (SEEN | ts.COIL_BROKEN, 0, 'coil broken'),
    (SEEN | ts.PROCESSING_EXCEPTION, 0, 'processing exception'),
    (SEEN, ts.FIELD_GENERATOR_DISCONNECTED, 'field generator disconnected'),
    (SEEN, ts.HARDWARE_FAILURE | ts.CRC_ERROR, 'hardware failure'),
])
def test_out_of_volume_and_faults_are_never_a_valid_sample(port, system, state):
    coil = al.decode_coil(TIP, ndi_transform(np.eye(3), (1, 2, 3)), port, 5, system, (0, 0, 1))
    assert not coil.visible and coil.state == state
    assert np.isnan(coil.position).all() and np.isnan(coil.axis).all()
    assert math.isnan(coil.rms_error) and coil.port_status == port


def test_missing_disabled_and_garbage_transforms():
    assert al.decode_coil(TIP, 'MISSING', SEEN, 3, 0, (0, 0, 1)).state == al.MISSING
    assert al.decode_coil(TIP, 'DISABLED', 0, None, 0, (0, 0, 1)).state == al.DISABLED
    for bad in ((0, 0, 0, 0, 1, 2, 3, 0.1), (1, 0, 0, 0, math.nan, 2, 3, 0.1)):
        coil = al.decode_coil(TIP, bad, SEEN, 3, 0, (0, 0, 1))
        assert not coil.visible and 'not finite or not a rotation' in coil.state


def sign_extended(value, nbytes):
    """Return what ndicapi's BX parser makes of ``value``: each byte widened as a signed char."""
    out = 0
    for k in range(nbytes):
        byte = (value >> (8 * k)) & 0xFF
        out |= ((byte - 256 if byte & 0x80 else byte) << (8 * k))
    return out & 0xFFFFFFFFFFFFFFFF          # as ndicapy returns it (unsigned long)


def test_unextend_recovers_the_bytes_ndicapi_kept():
    for value in (0x31, 0x0131, 0x1031, 0x00B1, 0x01B1, 0x80, 0xC0, 0x8031):
        got = al.unextend(sign_extended(value, 4), 4)
        kept = value if not value & 0x80 else value & 0xFF      # bytes above a bit 7 are lost
        assert got == kept, hex(value)
    assert al.unextend(sign_extended(0x00C0, 2), 2) == 0xC0


def test_connect_sequence_and_a_poll():
    api = FakeNdicapy()
    api.transforms = {TIP: ndi_transform(np.eye(3), (1.0, 2.0, 3.0)), TARGET: 'MISSING'}
    api.frames = {TIP: 9, TARGET: 8}
    link = al.AuroraLink(al.LinkConfig('/dev/fake', (TIP, TARGET), baud=230400), api=api)
    assert link.open().frame_number == 9                # the opening poll's frame
    assert api.sent == ['INIT:', 'COMM:A0000', 'PHSR:02', 'PINIT:0A', 'PINIT:0B', 'PHSR:03',
                        'PENA:0AD', 'PENA:0BD', 'PHSR:04', 'TSTART:80', 'TX:0801']
    before = time.monotonic()
    frame = link.poll()
    assert before <= frame.receive_monotonic <= time.monotonic()
    assert abs(frame.receive_wall - time.time()) < 1.0
    assert api.sent[-1] == 'TX:0801' and frame.frame_number == 9
    assert frame.coils[TIP].visible and np.allclose(frame.coils[TIP].position, [1e-3, 2e-3, 3e-3])
    assert frame.coils[TARGET].state == al.MISSING and frame.coils[TARGET].frame_number == 8
    repeat = link.poll(seen=9)                          # the frame decoded last: not again
    assert repeat.frame_number == 9 and repeat.coils == {}
    api.frames = {TIP: 10, TARGET: 10}
    new = link.poll(seen=9)
    assert new.frame_number == 10 and new.coils[TIP].visible
    link.close()
    assert api.sent[-1] == 'TSTOP:' and api.closed == 1 and not link.is_open
    link.close()
    assert api.closed == 1


def test_no_answer_to_init_sends_a_break_and_tries_again():
    api = FakeNdicapy()
    api.failures = {'INIT:': [0x103], None: [0x106]}
    link_on(api)
    assert api.sent[:4] == ['INIT:', None, 'INIT:', 'COMM:50000']


def test_a_configured_handle_not_enabled_is_refused_by_name():
    api = FakeNdicapy(enabled=(TIP,))
    with pytest.raises(al.SetupError, match='handle.s. 0B not enabled; enabled: 0A'):
        link_on(api)
    assert api.closed == 1 and 'TSTART:80' not in api.sent


@pytest.mark.parametrize('code, error', [
    (0x103, al.LinkTimeout), (0x105, al.DeviceGone),
    (0x104, al.DeviceGone), (0x01, al.ErrorReply), (0x102, al.SetupError),
])
def test_poll_errors_are_typed_and_close_the_link(code, error):
    api = FakeNdicapy()
    link = link_on(api)
    api.failures = {'TX:0801': [code]}
    with pytest.raises(error) as caught:
        link.poll()
    assert f'0x{code:02X}' in str(caught.value) and not link.is_open
    assert api.sent[-1] == 'TX:0801'            # no TSTOP: the link is not healthy
    if error is al.ErrorReply:
        assert caught.value.code == code
    with pytest.raises(al.DeviceGone):
        link.poll()


def test_a_poll_with_a_bad_crc_leaves_the_link_open_for_the_next_poll():
    api = FakeNdicapy()
    link = link_on(api)
    api.failures = {'TX:0801': [0x100]}
    with pytest.raises(al.CrcError, match='0x100'):
        link.poll()
    assert link.is_open and api.closed == 0
    link.poll()                                 # answered: no reopening in between
    assert api.sent[-2:] == ['TX:0801', 'TX:0801'] and api.closed == 0


@pytest.mark.parametrize('code', [0x01, 0x100])
def test_a_unit_refusing_the_reply_format_fails_the_connect(code):
    api = FakeNdicapy()
    api.failures = {'TX:0801': [code]}
    with pytest.raises(al.SetupError, match='does the unit offer TX replies'):
        link_on(api)
    assert api.sent[-2:] == ['TX:0801', 'TSTOP:'] and api.closed == 1


def test_a_device_that_cannot_be_opened():
    link = al.AuroraLink(al.LinkConfig('/dev/absent', (TIP,)), api=FakeNdicapy())
    with pytest.raises(al.DeviceGone, match='cannot open /dev/absent'):
        link.open()


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match='baud'):
        al.AuroraLink(al.LinkConfig('/dev/fake', (TIP,), baud=921600), api=FakeNdicapy())
    with pytest.raises(ValueError, match='reply_format'):
        al.AuroraLink(al.LinkConfig('/dev/fake', (TIP,), reply_format='gx'), api=FakeNdicapy())
