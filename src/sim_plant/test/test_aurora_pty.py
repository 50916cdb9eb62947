"""The emulator on a real pty, driven and decoded by the real ndicapy (NDI's ndicapi)."""
from contextlib import contextmanager
import os
import re
import time

import ndicapy
from needle_model.so3 import exp_so3, matrix_from_quat
import numpy as np
import pytest
from sim_plant.aurora_emulator import AuroraEmulator, AuroraFault, CoilReading
from sim_plant.aurora_frame import FieldGenerator
from sim_plant.aurora_pty import AuroraPty
from sim_plant.aurora_tracker import AuroraTracker, TrackerModel

TIP, TARGET = b'\x0a', b'\x0b'
TIP_READING = CoilReading(True, (0.5, 0.5, -0.5, 0.5), (12.34, -56.78, 123.45), 0.25)
TARGET_READING = CoilReading(True, (0.8, 0.0, -0.6, 0.0), (-101.5, 7.25, 240.0), 0.125)
ENABLED = 0x31                      # occupied, initialised, enabled


@contextmanager
def served(tmp_path, **emulator_args):
    """Serve an emulator on a pty behind a symlink; yield it, its link and an ndicapy device."""
    emu = AuroraEmulator(**emulator_args)
    with AuroraPty(emu, link_path=str(tmp_path / 'aurora')) as link:
        dev = ndicapy.ndiOpen(link.link_path)
        assert dev is not None
        try:
            yield emu, link, dev
        finally:
            ndicapy.ndiClose(dev)


def phsr(dev, option):
    """Return the handles PHSR ``option`` lists, as ndicapy reads them."""
    ndicapy.ndiCommand(dev, f'PHSR:{option}')
    n = ndicapy.ndiGetPHSRNumberOfHandles(dev)
    return [ndicapy.ndiGetPHSRHandle(dev, i) for i in range(n)]


def track(dev):
    """Take the unit from power-up to tracking both coils, checking PHSR on the way."""
    assert ndicapy.ndiCommand(dev, 'INIT:') == 'OKAY'
    assert ndicapy.ndiCommand(dev, 'COMM:50000') == 'OKAY'
    assert phsr(dev, '02') == [0x0A, 0x0B]
    assert ndicapy.ndiCommand(dev, 'PINIT:0A') == ndicapy.ndiCommand(dev, 'PINIT:0B') == 'OKAY'
    assert phsr(dev, '02') == [] and phsr(dev, '03') == [0x0A, 0x0B]
    assert ndicapy.ndiCommand(dev, 'PENA:0AD') == ndicapy.ndiCommand(dev, 'PENA:0BD') == 'OKAY'
    assert phsr(dev, '03') == [] and phsr(dev, '04') == [0x0A, 0x0B]
    assert ndicapy.ndiCommand(dev, 'TSTART:80') == 'OKAY'


def feed(emu, number, tip=TIP_READING, target=TARGET_READING):
    emu.set_frame(number, time.time(), {0x0A: tip, 0x0B: target})


def error_code(excinfo) -> int:
    return int(re.search(r'0x([0-9a-fA-F]+)', str(excinfo.value)).group(1), 16)


def assert_reads(transform, reading, atol):
    assert not isinstance(transform, str), transform
    assert np.allclose(transform[:4], reading.quaternion, atol=atol)
    assert np.allclose(transform[4:7], reading.position, atol=100 * atol)
    assert transform[7] == pytest.approx(reading.rms_error, abs=atol)


def test_tx_and_bx_decoded_by_ndicapy_carry_what_was_fed(tmp_path):
    with served(tmp_path) as (emu, link, dev):
        feed(emu, 40)
        track(dev)
        feed(emu, 41)
        ndicapy.ndiCommand(dev, 'TX:0801')
        assert_reads(ndicapy.ndiGetTXTransform(dev, TIP), TIP_READING, 1e-4)
        assert_reads(ndicapy.ndiGetTXTransform(dev, TARGET), TARGET_READING, 1e-4)
        assert ndicapy.ndiGetTXFrame(dev, TIP) == ndicapy.ndiGetTXFrame(dev, TARGET) == 1
        assert ndicapy.ndiGetTXPortStatus(dev, TIP) == ENABLED
        assert ndicapy.ndiGetTXSystemStatus(dev) == 0
        feed(emu, 44, target=CoilReading(False))
        ndicapy.ndiCommand(dev, 'BX:0801')
        assert_reads(ndicapy.ndiGetBXTransform(dev, TIP), TIP_READING, 1e-6)
        assert ndicapy.ndiGetBXTransform(dev, TARGET) == 'MISSING'
        assert ndicapy.ndiGetBXFrame(dev, TIP) == ndicapy.ndiGetBXFrame(dev, TARGET) == 4
        assert ndicapy.ndiGetBXPortStatus(dev, TARGET) & 0xFFFF == ENABLED
        assert ndicapy.ndiGetBXSystemStatus(dev) == 0
        assert emu.baud == 115200


def test_tracker_samples_come_back_through_the_wire(tmp_path):
    tracker = AuroraTracker(TrackerModel(dropout_probability=0.0, outlier_probability=0.0))
    generator = FieldGenerator()
    r_ab, p_ab = generator.needle_base()
    rot, p = exp_so3([0.1, 0.3, -0.2]), np.array([0.004, -0.002, 0.07])
    with served(tmp_path) as (emu, link, dev):
        track(dev)
        for k in range(20):
            assert tracker.due(k / 40)
            s = tracker.measure(rot, p)
            emu.set_frame(s.frame_number, time.time(), {0x0A: generator.sample_reading(s)})
            command, get = (('TX:0801', ndicapy.ndiGetTXTransform) if k % 2 else
                            ('BX:0801', ndicapy.ndiGetBXTransform))
            ndicapy.ndiCommand(dev, command)
            t = get(dev, TIP)
            position = r_ab.T @ (np.array(t[4:7]) * 1e-3 - p_ab)    # back in needle_base
            tangent = r_ab.T @ matrix_from_quat([*t[1:4], t[0]]) @ [0, 0, 1]
            assert np.allclose(position, s.position, atol=9e-6)     # TX: steps of 0.01 mm
            assert np.allclose(tangent, s.tangent, atol=5e-4)       # TX: steps of 1e-4


def test_commands_in_the_wrong_mode_and_baud_codes_the_host_refuses(tmp_path):
    with served(tmp_path) as (emu, link, dev):
        assert ndicapy.ndiCommand(dev, 'INIT:') == 'OKAY'
        with pytest.raises(OSError) as e:
            ndicapy.ndiCommand(dev, 'TX:0801')
        assert error_code(e) == ndicapy.NDI_BAD_MODE
        with pytest.raises(OSError) as e:
            ndicapy.ndiCommand(dev, 'COMM:60000')      # the unit takes 921600, Linux ndicapi not
        assert error_code(e) == ndicapy.NDI_BAD_COMM and emu.baud == 921600
        assert ndicapy.ndiCommand(dev, 'RESET') == 'RESET' and not emu.initialised


def test_tx_only_and_bx_only_instances(tmp_path):
    with served(tmp_path, reply_formats=('TX',)) as (emu, link, dev):
        feed(emu, 1)
        track(dev)
        with pytest.raises(OSError) as e:       # ndicapi checks a binary CRC on the ERROR text
            ndicapy.ndiCommand(dev, 'BX:0801')
        assert error_code(e) == ndicapy.NDI_BAD_CRC
        ndicapy.ndiCommand(dev, 'TX:0801')
        assert_reads(ndicapy.ndiGetTXTransform(dev, TIP), TIP_READING, 1e-4)
    with served(tmp_path, reply_formats=('BX',)) as (emu, link, dev):
        feed(emu, 1)
        track(dev)
        with pytest.raises(OSError) as e:
            ndicapy.ndiCommand(dev, 'TX:0801')
        assert error_code(e) == ndicapy.NDI_INVALID
        ndicapy.ndiCommand(dev, 'BX:0801')
        assert_reads(ndicapy.ndiGetBXTransform(dev, TIP), TIP_READING, 1e-6)


def test_crc_errors_raise_in_ndicapy_until_the_fault_ends(tmp_path):
    with served(tmp_path) as (emu, link, dev):
        feed(emu, 1)
        track(dev)
        link.inject(AuroraFault('crc_errors', duration=0.3, fraction=1.0))
        for command in ('TX:0801', 'BX:0801'):
            with pytest.raises(OSError) as e:
                ndicapy.ndiCommand(dev, command)
            assert error_code(e) == ndicapy.NDI_BAD_CRC
        time.sleep(0.3)
        ndicapy.ndiCommand(dev, 'TX:0801')


def test_a_silent_unit_times_out_then_answers_again(tmp_path):
    with served(tmp_path) as (emu, link, dev):
        track(dev)
        link.inject(AuroraFault('silent', duration=0.2))
        start = time.monotonic()
        with pytest.raises(OSError) as e:
            ndicapy.ndiCommand(dev, 'TX:0801')
        assert error_code(e) == ndicapy.NDI_TIMEOUT and time.monotonic() - start > 4.0
        assert ndicapy.ndiCommand(dev, 'TSTOP:') == 'OKAY'


def test_slow_replies_arrive_late_and_intact(tmp_path):
    with served(tmp_path) as (emu, link, dev):
        feed(emu, 1)
        track(dev)
        link.inject(AuroraFault('slow_replies', duration=2.0, delay=0.3))
        start = time.monotonic()
        ndicapy.ndiCommand(dev, 'BX:0801')
        assert 0.3 <= time.monotonic() - start < 1.5
        assert_reads(ndicapy.ndiGetBXTransform(dev, TIP), TIP_READING, 1e-6)


@pytest.mark.parametrize('command, get', [('TX', ndicapy.ndiGetTXTransform),
                                          ('BX', ndicapy.ndiGetBXTransform)])
def test_coil_faults_on_the_wire(tmp_path, command, get):
    # ndicapi sign-extends each BX status byte: with bit 0x80 set only the low byte is sound
    status = ndicapy.ndiGetTXPortStatus if command == 'TX' else ndicapy.ndiGetBXPortStatus
    with served(tmp_path) as (emu, link, dev):
        feed(emu, 1)
        track(dev)
        link.inject(AuroraFault('coil_missing', duration=0.5, handles=(0x0A,)))
        ndicapy.ndiCommand(dev, f'{command}:0801')
        assert get(dev, TIP) == 'MISSING' and get(dev, TARGET) != 'MISSING'
        link.inject(AuroraFault('out_of_volume', duration=0.5, handles=(0x0B,)))
        ndicapy.ndiCommand(dev, f'{command}:0801')
        assert status(dev, TARGET) & 0xFF == ENABLED | ndicapy.NDI_OUT_OF_VOLUME
        assert_reads(get(dev, TARGET), TARGET_READING, 1e-4)
        ndicapy.ndiCommand(dev, f'{command}:0001')
        assert get(dev, TARGET) == 'MISSING'
        link.inject(AuroraFault('partly_out_of_volume', duration=1.0, handles=(0x0A,)))
        time.sleep(0.5)
        ndicapy.ndiCommand(dev, f'{command}:0001')
        assert status(dev, TIP) & 0xFF == ENABLED | ndicapy.NDI_PARTIALLY_IN_VOLUME
        assert_reads(get(dev, TIP), TIP_READING, 1e-4)
        assert_reads(get(dev, TARGET), TARGET_READING, 1e-4)


@pytest.mark.parametrize('same_data', [False, True])
def test_repeated_frame_numbers(tmp_path, same_data):
    moved = CoilReading(True, TIP_READING.quaternion, (1.0, 2.0, 150.0), 0.25)
    with served(tmp_path) as (emu, link, dev):
        track(dev)
        feed(emu, 7)
        link.inject(AuroraFault('repeated_frames', duration=1.0, same_data=same_data))
        feed(emu, 8, tip=moved)
        ndicapy.ndiCommand(dev, 'TX:0801')
        assert ndicapy.ndiGetTXFrame(dev, TIP) == 7
        assert_reads(ndicapy.ndiGetTXTransform(dev, TIP), TIP_READING if same_data else moved,
                     1e-4)
        time.sleep(1.0)
        ndicapy.ndiCommand(dev, 'BX:0801')
        assert ndicapy.ndiGetBXFrame(dev, TIP) == 8


def test_field_generator_disconnected(tmp_path):
    with served(tmp_path) as (emu, link, dev):
        feed(emu, 1)
        track(dev)
        link.inject(AuroraFault('field_generator', duration=0.5))
        ndicapy.ndiCommand(dev, 'TX:0801')
        assert ndicapy.ndiGetTXSystemStatus(dev) == 0x20
        assert ndicapy.ndiGetTXTransform(dev, TIP) == ndicapy.ndiGetTXTransform(dev, TARGET) \
            == 'MISSING'
        ndicapy.ndiCommand(dev, 'BX:0801')
        assert ndicapy.ndiGetBXSystemStatus(dev) == 0x20
        assert ndicapy.ndiGetBXTransform(dev, TIP) == 'MISSING'


def test_link_closed_and_reopened(tmp_path):
    with served(tmp_path) as (emu, link, dev):
        feed(emu, 1)
        track(dev)
        link.inject(AuroraFault('link_closed', duration=0.5))
        assert not os.path.lexists(link.link_path) and link.path is None
        with pytest.raises(OSError):
            ndicapy.ndiCommand(dev, 'TX:0801')
        deadline = time.monotonic() + 2.0
        while not os.path.lexists(link.link_path) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert os.readlink(link.link_path) == link.path
        again = ndicapy.ndiOpen(link.link_path)
        try:
            ndicapy.ndiCommand(again, 'TX:0801')        # the unit kept tracking meanwhile
            assert_reads(ndicapy.ndiGetTXTransform(again, TIP), TIP_READING, 1e-4)
            link.close_link()
            assert not os.path.lexists(link.link_path)
            with pytest.raises(OSError):
                ndicapy.ndiCommand(again, 'TX:0801')
        finally:
            ndicapy.ndiClose(again)
        link.reopen_link()
        assert os.readlink(link.link_path) == link.path
        third = ndicapy.ndiOpen(link.link_path)
        try:
            assert ndicapy.ndiCommand(third, 'INIT:') == 'OKAY'
        finally:
            ndicapy.ndiClose(third)


def test_stop_removes_the_link_and_a_file_is_not_replaced(tmp_path):
    link = AuroraPty(AuroraEmulator(), link_path=str(tmp_path / 'aurora'))
    assert os.path.islink(link.link_path)
    link.stop()
    link.stop()
    assert not os.path.lexists(link.link_path)
    (tmp_path / 'file').write_text('')
    with pytest.raises(FileExistsError):
        AuroraPty(AuroraEmulator(), link_path=str(tmp_path / 'file'))
