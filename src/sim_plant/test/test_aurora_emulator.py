"""The Aurora state machine byte for byte: commands, modes, frames, faults (no pty)."""
import re

import pytest

from sim_plant import ndi_wire as w
from sim_plant.aurora_emulator import AuroraEmulator, AuroraFault, CoilReading

TIP = CoilReading(True, (0.5, 0.5, -0.5, 0.5), (12.5, -40.25, 150.0), 0.3)
TARGET = CoilReading(True, (1.0, 0.0, 0.0, 0.0), (-3.0, 2.0, 210.0), 0.2)


def command(text: str) -> bytes:
    """Frame ``text`` as ndicapi does: the colon form gets its CRC."""
    data = text.encode()
    if ':' in text:
        data += b'%04X' % w.crc16(data)
    return data + b'\r'


def ask(emu, text, now=0.0):
    reply = emu.respond(command(text), now)
    if reply is not None and not reply.startswith(w.BX_START):
        assert reply.endswith(b'\r') and int(reply[-5:-1], 16) == w.crc16(reply[:-5])
        return reply[:-5].decode()
    return reply


def tracking(emu, handles=(0x0A, 0x0B)):
    for text in ['INIT:'] + [f'PINIT:{h:02X}' for h in handles] + \
            [f'PENA:{h:02X}D' for h in handles] + ['TSTART:80']:
        assert ask(emu, text) == 'OKAY', text
    return emu


def tx_handles(reply):
    """Map handle -> (what, port status, frame) of a TX body, and the system status."""
    n = int(reply[:2], 16)
    found = re.findall(
        r'([0-9A-F]{2})(MISSING|DISABLED|[+-][0-9+-]{50})([0-9A-F]{8})([0-9A-F]{8})\n', reply[2:])
    assert len(found) == n
    return ({int(h, 16): (what, int(s, 16), int(f, 16)) for h, what, s, f in found},
            int(reply[-4:], 16))


def test_colon_form_crc_checked_space_form_without():
    emu = AuroraEmulator()
    assert ask(emu, 'INIT:') == 'OKAY'
    assert emu.respond(b'INIT:E3A6\r', 0.0).startswith(b'ERROR04')
    assert emu.respond(b'INIT:\r', 0.0).startswith(b'ERROR04')         # no CRC at all
    assert emu.respond(b'INIT\r', 0.0) == b'OKAYA896\r'
    assert emu.respond(b'PHSR 00\r', 0.0).startswith(b'020A')
    assert ask(emu, 'VER:4') == 'ERROR01'


def test_modes_before_init_setup_and_tracking():
    emu = AuroraEmulator()
    assert ask(emu, 'PHSR:00') == 'ERROR10' and ask(emu, 'TX:0801') == 'ERROR10'
    assert ask(emu, 'INIT:') == 'OKAY'
    assert ask(emu, 'TX:0801') == 'ERROR0C' and ask(emu, 'BX:0801') == 'ERROR0C'
    assert ask(emu, 'TSTOP:') == 'ERROR0C'
    assert ask(emu, 'PENA:0AD') == 'ERROR0E'                      # not initialised
    assert ask(emu, 'PINIT:0C') == 'ERROR08' and ask(emu, 'PINIT:0A') == 'OKAY'
    assert ask(emu, 'PENA:0AX') == 'ERROR09'
    assert ask(emu, 'TSTART:80') == 'OKAY' and emu.tracking
    assert ask(emu, 'PINIT:0B') == 'ERROR0C' and ask(emu, 'TSTART:') == 'ERROR0C'
    assert ask(emu, 'TX:0002') == 'ERROR23'
    assert ask(emu, 'TSTOP:') == 'OKAY' and not emu.tracking
    assert ask(emu, 'RESET') == 'RESET' and not emu.initialised


def test_comm_records_the_baud_and_refuses_unknown_codes():
    emu = AuroraEmulator()
    assert ask(emu, 'COMM:40000') == 'OKAY' and emu.baud == 57600
    assert ask(emu, 'COMM:50000') == 'OKAY' and emu.baud == 115200
    assert ask(emu, 'COMM:A0000') == 'OKAY' and emu.baud == 230400
    assert ask(emu, 'COMM:60000') == 'OKAY' and emu.baud == 921600
    assert ask(emu, 'COMM:90000') == 'ERROR06' and emu.baud == 921600
    assert ask(emu, 'COMM:5000') == 'ERROR07'
    assert ask(emu, 'RESET') == 'RESET' and emu.baud == 9600


def test_phsr_lists_handles_by_stage():
    emu = AuroraEmulator(handles=(0x0B, 0x0A))
    ask(emu, 'INIT:')
    assert ask(emu, 'PHSR:02') == '020A0010B001' and ask(emu, 'PHSR:01') == '00'
    ask(emu, 'PINIT:0A')
    assert ask(emu, 'PHSR:02') == '010B001' and ask(emu, 'PHSR:03') == '010A011'
    ask(emu, 'PENA:0AD')
    assert ask(emu, 'PHSR:03') == '00' and ask(emu, 'PHSR:04') == '010A031'
    assert ask(emu, 'PHSR:00') == '020A0310B001' and ask(emu, 'PHSR:05') == 'ERROR23'
    ask(emu, 'INIT:')                                  # INIT: every handle to initialise again
    assert ask(emu, 'PHSR:02') == '020A0010B001'


def test_tx_reports_the_latest_frame_due_and_tstart_80_restarts_numbering():
    emu = AuroraEmulator()
    emu.set_frame(100, 0.0, {0x0A: TIP})
    tracking(emu, (0x0A,))
    emu.set_frame(101, 1.0, {0x0A: TIP, 0x0B: TARGET})
    emu.set_frame(102, 2.0, {0x0A: TIP})
    handles, system = tx_handles(ask(emu, 'TX:0801', now=1.5))
    assert system == 0 and set(handles) == {0x0A}              # 0x0B not initialised
    what, status, frame = handles[0x0A]
    assert frame == 1 and status == w.OCCUPIED | w.INITIALISED | w.ENABLED
    assert what == w.tx_transform(TIP.quaternion, TIP.position, TIP.rms_error)
    assert tx_handles(ask(emu, 'TX:0801', now=2.0))[0][0x0A][2] == 2
    ask(emu, 'TSTOP:', now=2.0)
    ask(emu, 'TSTART:', now=2.0)                                # no 80: the count goes on
    emu.set_frame(103, 2.5, {})
    assert tx_handles(ask(emu, 'TX:0801', now=3.0))[0][0x0A] == ('MISSING', 0x31, 3)


def test_disabled_handle_and_unfed_frames():
    emu = AuroraEmulator()
    ask(emu, 'INIT:'), ask(emu, 'PINIT:0A'), ask(emu, 'PINIT:0B'), ask(emu, 'PENA:0BD')
    ask(emu, 'TSTART:80')
    handles, _ = tx_handles(ask(emu, 'TX:0801'))
    assert handles == {0x0A: ('DISABLED', 0x11, 0), 0x0B: ('MISSING', 0x31, 0)}


def test_a_visible_reading_must_be_finite_and_handles_known():
    emu = AuroraEmulator()
    with pytest.raises(ValueError):
        emu.set_frame(1, 0.0, {0x0A: CoilReading(True, position=(float('nan'), 0.0, 0.0))})
    with pytest.raises(ValueError):
        emu.set_frame(1, 0.0, {0x0C: TIP})
    emu.set_frame(1, 0.0, {0x0A: CoilReading(False, position=(float('nan'),) * 3)})


@pytest.mark.parametrize('formats, offered, refused', [(('TX',), 'TX', 'BX'),
                                                       (('BX',), 'BX', 'TX')])
def test_an_instance_offers_only_its_reply_formats(formats, offered, refused):
    emu = tracking(AuroraEmulator(reply_formats=formats))
    assert ask(emu, f'{refused}:0801') == 'ERROR01'
    reply = emu.respond(command(f'{offered}:0801'), 0.0)
    assert reply.startswith(w.BX_START) == (offered == 'BX')


def fed(emu, number=5, now=0.0, tip=TIP):
    emu.set_frame(number, now, {0x0A: tip, 0x0B: TARGET})
    return emu


def test_coil_missing_hits_its_handle_for_its_duration():
    emu = fed(tracking(AuroraEmulator()))
    emu.inject(AuroraFault('coil_missing', duration=1.0, handles=(0x0A,)), now=10.0)
    assert tx_handles(ask(emu, 'TX:0801', now=9.9))[0][0x0A][0] != 'MISSING'
    handles, _ = tx_handles(ask(emu, 'TX:0801', now=10.5))
    assert handles[0x0A][0] == 'MISSING' and handles[0x0B][0] != 'MISSING'
    assert tx_handles(ask(emu, 'TX:0801', now=11.0))[0][0x0A][0] != 'MISSING'


def test_out_of_volume_keeps_the_transform_only_with_option_0800():
    emu = fed(tracking(AuroraEmulator()))
    emu.inject(AuroraFault('out_of_volume', duration=1.0, handles=(0x0B,)), now=0.0)
    handles, _ = tx_handles(ask(emu, 'TX:0801', now=0.5))
    assert handles[0x0B][0] == w.tx_transform(TARGET.quaternion, TARGET.position, 0.2)
    assert handles[0x0B][1] & w.OUT_OF_VOLUME and not handles[0x0A][1] & w.OUT_OF_VOLUME
    handles, _ = tx_handles(ask(emu, 'TX:0001', now=0.5))
    assert handles[0x0B][0] == 'MISSING' and handles[0x0B][1] & w.OUT_OF_VOLUME
    reading = CoilReading(True, TIP.quaternion, TIP.position, 0.3, out_of_volume=True)
    fed(emu, 6, 0.6, reading)                                  # flagged by the reading itself
    assert tx_handles(ask(emu, 'TX:0001', now=0.7))[0][0x0A] == ('MISSING', 0x71, 6)


def test_partly_out_of_volume_keeps_the_transform():
    emu = fed(tracking(AuroraEmulator()))
    emu.inject(AuroraFault('partly_out_of_volume', duration=1.0), now=0.0)
    handles, _ = tx_handles(ask(emu, 'TX:0001', now=0.5))
    assert all(h[1] == 0x31 | w.PARTLY_OUT_OF_VOLUME and h[0][0] in '+-'
               for h in handles.values())


def test_field_generator_disconnected():
    emu = fed(tracking(AuroraEmulator()))
    emu.inject(AuroraFault('field_generator', duration=1.0), now=0.0)
    handles, system = tx_handles(ask(emu, 'TX:0801', now=0.5))
    assert system == w.FIELD_GENERATOR_DISCONNECTED
    assert [h[0] for h in handles.values()] == ['MISSING', 'MISSING']
    assert tx_handles(ask(emu, 'TX:0801', now=1.5))[1] == 0


@pytest.mark.parametrize('same_data', [False, True])
def test_repeated_frames_keep_the_number_with_new_or_same_data(same_data):
    emu = fed(tracking(AuroraEmulator()), number=5, now=0.0)
    emu.inject(AuroraFault('repeated_frames', duration=1.0, same_data=same_data), now=0.1)
    moved = CoilReading(True, TIP.quaternion, (20.0, 0.0, 100.0), 0.3)
    fed(emu, 6, 0.2, moved)
    what, _, frame = tx_handles(ask(emu, 'TX:0801', now=0.5))[0][0x0A]
    assert frame == 5
    assert what == w.tx_transform((TIP if same_data else moved).quaternion,
                                  (TIP if same_data else moved).position, 0.3)
    assert tx_handles(ask(emu, 'TX:0801', now=1.2))[0][0x0A][2] == 6


def test_crc_errors_hit_a_seeded_fraction_of_replies():
    def pattern(seed):
        emu = fed(tracking(AuroraEmulator(seed=seed)))
        emu.inject(AuroraFault('crc_errors', duration=5.0, fraction=0.3), now=0.0)
        out = []
        for i in range(400):
            reply = emu.respond(command('TX:0801'), now=0.01 * i)
            out.append(int(reply[-5:-1], 16) != w.crc16(reply[:-5]))
        return out
    first = pattern(3)
    assert 0.22 < sum(first) / len(first) < 0.38
    assert pattern(3) == first and pattern(4) != first
    emu = fed(tracking(AuroraEmulator()))
    emu.inject(AuroraFault('crc_errors', duration=1.0, fraction=1.0), now=0.0)
    reply = emu.respond(command('BX:0801'), now=0.5)
    assert int.from_bytes(reply[-2:], 'little') != w.crc16(reply[6:-2])
    assert ask(emu, 'TX:0801', now=1.0)[:2] == '02'     # after the fault: good CRCs again


def test_silent_link_reads_and_neither_executes_nor_answers():
    emu = tracking(AuroraEmulator())
    emu.inject(AuroraFault('silent', duration=1.0), now=0.0)
    assert emu.respond(command('TSTOP:'), 0.5) is None
    assert emu.tracking
    assert ask(emu, 'TSTOP:', now=1.0) == 'OKAY'


def test_slow_replies_delay_while_the_fault_lasts():
    emu = tracking(AuroraEmulator())
    assert emu.reply_delay(0.0) == 0.0
    emu.inject(AuroraFault('slow_replies', duration=2.0, delay=0.4), now=1.0)
    assert emu.reply_delay(0.5) == 0.0 and emu.reply_delay(1.5) == 0.4
    assert emu.reply_delay(3.0) == 0.0


def test_fault_and_constructor_values_are_checked():
    with pytest.raises(ValueError):
        AuroraFault('meltdown', 1.0)
    with pytest.raises(ValueError):
        AuroraFault('crc_errors', 1.0, fraction=1.5)
    with pytest.raises(ValueError):
        AuroraEmulator().inject(AuroraFault('link_closed', 1.0), 0.0)
    with pytest.raises(ValueError):
        AuroraEmulator(handles=(0x0A, 0x0A))
    with pytest.raises(ValueError):
        AuroraEmulator(reply_formats=('GX',))
