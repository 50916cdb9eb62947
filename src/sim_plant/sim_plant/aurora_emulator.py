r"""
An NDI Aurora on the wire, as a state machine: one command in, its reply bytes out.

Use::

    emu = AuroraEmulator(handles=(0x0A, 0x0B), reply_formats=('TX', 'BX'), seed=1)
    emu.set_frame(frame_number, measured_at, {0x0A: CoilReading(...), 0x0B: ...})
    reply = emu.respond(b'TX:0801C19B\r', now)    # bytes; None: the unit stays silent
    delay = emu.reply_delay(now)                    # s to wait before sending it
    emu.inject(AuroraFault('coil_missing', duration=0.5, handles=(0x0A,)), now)

All times are seconds on the caller's one clock; the methods are thread-safe.
A TX or BX reply carries the latest frame whose ``measured_at`` has come.

Commands: the colon form ``NAME:params`` + CRC (checked: a wrong one answers
ERROR04) or ``NAME params`` / ``NAME`` without. RESET (the command stands in
for the serial break a pty cannot carry) answers ``RESETBE6F`` and powers the
unit up anew; INIT (in any mode: ndicapi takes INIT to end tracking) sets the
port handles back to "to initialise" and enters setup; COMM records the baud
(``baud``); PHSR 00-04; PINIT hh and PENA hhD in setup; TSTART (option 80
restarts the frame numbers) and TSTOP; TX and BX while tracking, reply option
0001 or 0801 (0800: a coil out of volume keeps its transform, else it is
MISSING). A command before INIT answers ERROR10, one in the wrong mode ERROR0C
(TX before TSTART), an unknown one, or a reply format the instance does not
offer, ERROR01. Wired Aurora coils occupy their handles by themselves.
ndicapi 3.7.6 checks a binary CRC on the ERROR text that answers a BX, so
its caller sees a bad reply CRC (0x0100) there, not the error code.
"""
from collections import deque
from dataclasses import dataclass
import math
import re
import threading
from typing import Dict, Mapping, Optional, Sequence, Tuple

import numpy as np

from . import ndi_wire as w

BAUDS = {'0': 9600, '1': 14400, '2': 19200, '3': 38400, '4': 57600, '5': 115200,
         '6': 921600, '7': 1228739, 'A': 230400}
FAULT_KINDS = ('coil_missing', 'out_of_volume', 'partly_out_of_volume', 'crc_errors', 'silent',
               'repeated_frames', 'field_generator', 'slow_replies')
_COMMAND = re.compile(r'([A-Z0-9]+)(?:([: ])(.*))?', re.S)
_HEX = re.compile(r'[0-9A-Fa-f]+')
_OKAY = w.text_reply('OKAY')


@dataclass(frozen=True)
class CoilReading:
    """One coil in one frame as the Aurora measured it: in the field generator's frame, mm."""

    visible: bool
    quaternion: Tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)  # q0 qx qy qz
    position: Tuple[float, float, float] = (0.0, 0.0, 0.0)               # mm
    rms_error: float = 0.0                                                # mm
    out_of_volume: bool = False
    partly_out_of_volume: bool = False


@dataclass(frozen=True)
class AuroraFault:
    """
    A fault of the unit for ``duration`` s from its injection.

    The coil faults hit the coils of ``handles`` (empty: all). coil_missing:
    MISSING. out_of_volume: port status 0x40, the transform only with reply
    option 0800. partly_out_of_volume: port status 0x80, the transform kept.
    crc_errors: a seeded ``fraction`` of the replies with a wrong CRC. silent:
    commands read, neither executed nor answered. repeated_frames: the frame
    number stays that of the frame at the injection, with new readings (or the
    same, ``same_data``). field_generator: disconnected, system status 0x20 (so
    the facts file; ndicapi.h names the bit a hardware change), every coil
    MISSING. slow_replies: each reply ``delay`` s late. link_closed: the device
    vanishes for the duration (the pty layer's: :meth:`AuroraPty.inject`).
    """

    kind: str
    duration: float
    handles: Tuple[int, ...] = ()
    fraction: float = 0.5
    delay: float = 0.3
    same_data: bool = False

    def __post_init__(self):
        """Reject a kind or value the emulator cannot apply."""
        if self.kind not in FAULT_KINDS + ('link_closed',):
            raise ValueError(f'unknown Aurora fault {self.kind!r}')
        if not (self.duration >= 0 and 0.0 <= self.fraction <= 1.0 and self.delay >= 0):
            raise ValueError(f'fault values out of range: {self}')


@dataclass(frozen=True)
class _Frame:
    number: int
    measured_at: float
    readings: Mapping[int, CoilReading]


@dataclass
class _Active:
    fault: AuroraFault
    start: float
    frozen: Optional[_Frame]        # repeated_frames: the frame whose number repeats

    def hits(self, handle) -> bool:
        return not self.fault.handles or handle in self.fault.handles


class _Refused(Exception):
    def __init__(self, code):
        super().__init__(code)
        self.code = code


class AuroraEmulator:
    """The Aurora's command interpreter with port ``handles`` and reply formats TX and/or BX."""

    def __init__(self, handles: Sequence[int] = (0x0A, 0x0B),
                 reply_formats: Sequence[str] = ('TX', 'BX'), seed: int = 1):
        """``seed`` draws which replies a crc_errors fault corrupts."""
        if not handles or len(set(handles)) != len(handles) or not all(
                0 < h <= 0xFF for h in handles):
            raise ValueError(f'port handles must be distinct bytes > 0, not {handles}')
        if not reply_formats or not set(reply_formats) <= {'TX', 'BX'}:
            raise ValueError(f"reply formats must be some of 'TX', 'BX', not {reply_formats}")
        self.handles = tuple(sorted(handles))
        self.reply_formats = frozenset(reply_formats)
        self._rng = np.random.default_rng(seed)
        self._lock = threading.Lock()
        self._pending = deque(maxlen=256)
        self._frame: Optional[_Frame] = None
        self._frame_base = 0
        self._faults = []
        # ((build, records, system status), reply) of the last TX or BX: polls outnumber the
        # frames many times, and each new reply costs a CRC in Python
        self._last_reply = (None, b'')
        self._commands = {'RESET': self._reset, 'INIT': self._init, 'COMM': self._comm,
                          'PHSR': self._phsr, 'PINIT': self._pinit, 'PENA': self._pena,
                          'TSTART': self._tstart, 'TSTOP': self._tstop,
                          'TX': self._tx, 'BX': self._bx}
        self._power_up()

    def _power_up(self):
        self.baud = 9600
        self.initialised = False
        self.tracking = False
        self._ports_to_initialise()

    def _ports_to_initialise(self):
        self._ports: Dict[int, int] = {h: w.OCCUPIED for h in self.handles}

    # ---- what the simulation feeds and asks

    def set_frame(self, frame_number: int, measured_at: float,
                  readings: Mapping[int, CoilReading]):
        """Feed frame ``frame_number``, measured at ``measured_at`` s; absent handles: missing."""
        unknown = set(readings) - set(self.handles)
        if unknown:
            raise ValueError(f'readings for unknown port handles {sorted(unknown)}')
        for r in readings.values():
            if r.visible and not all(map(math.isfinite, (*r.quaternion, *r.position,
                                                         r.rms_error))):
                raise ValueError(f'a visible reading must be finite: {r}')
        with self._lock:
            self._pending.append(_Frame(int(frame_number), measured_at, dict(readings)))

    def inject(self, fault: AuroraFault, now: float):
        """Start ``fault`` at ``now``; it ends by itself after its duration."""
        if fault.kind == 'link_closed':
            raise ValueError("link_closed is the pty layer's fault (AuroraPty.inject)")
        with self._lock:
            frozen = self._current(now) if fault.kind == 'repeated_frames' else None
            self._faults.append(_Active(fault, now, frozen))

    def reply_delay(self, now: float) -> float:
        """Return the seconds a reply made at ``now`` waits (slow_replies; else 0)."""
        with self._lock:
            slow = self._active('slow_replies', now)
            return slow.fault.delay if slow else 0.0

    def respond(self, command: bytes, now: float) -> Optional[bytes]:
        """Answer one ``command`` (CR optional) at ``now``: the reply bytes, or None."""
        with self._lock:
            if self._active('silent', now):
                return None
            try:
                reply = self._execute(command.rstrip(b'\r\n'), now)
            except _Refused as refused:
                reply = w.error_reply(refused.code)
            crc = self._active('crc_errors', now)
            if crc and self._rng.random() < crc.fault.fraction:
                reply = w.corrupt_crc(reply)
            return reply

    # ---- faults and frames

    def _active(self, kind, now, handle=None) -> Optional[_Active]:
        self._faults = [a for a in self._faults if now < a.start + a.fault.duration]
        return next((a for a in self._faults if a.fault.kind == kind and a.start <= now
                     and (handle is None or a.hits(handle))), None)

    def _current(self, now) -> Optional[_Frame]:
        while self._pending and self._pending[0].measured_at <= now:
            self._frame = self._pending.popleft()
        return self._frame

    def _records(self, option, now):
        frame = self._current(now)
        number, readings = (frame.number, frame.readings) if frame else (0, {})
        repeat = self._active('repeated_frames', now)
        if repeat and repeat.frozen:
            number = repeat.frozen.number
            readings = repeat.frozen.readings if repeat.fault.same_data else readings
        number = (number - self._frame_base) & 0xFFFFFFFF
        no_field = self._active('field_generator', now) is not None
        records = []
        for h in self.handles:
            status = self._ports[h]
            if not status & w.INITIALISED:
                continue
            r = readings.get(h, CoilReading(visible=False))
            out = r.out_of_volume or self._active('out_of_volume', now, h) is not None
            if out:
                status |= w.OUT_OF_VOLUME
            if r.partly_out_of_volume or self._active('partly_out_of_volume', now, h):
                status |= w.PARTLY_OUT_OF_VOLUME
            if not status & w.ENABLED:
                state = 'disabled'
            elif (not r.visible or no_field or self._active('coil_missing', now, h)
                  or (out and not option & w.NOT_NORMALLY_REPORTED)):
                state = 'missing'
            else:
                state = 'valid'
            records.append(w.Record(h, state, status, number, r.quaternion, r.position,
                                    r.rms_error))
        return records, w.FIELD_GENERATOR_DISCONNECTED if no_field else 0

    # ---- commands

    def _execute(self, command: bytes, now) -> bytes:
        m = _COMMAND.fullmatch(command.decode('ascii', errors='replace'))
        if not m:
            raise _Refused(w.INVALID)
        name, separator, params = m.group(1), m.group(2), m.group(3) or ''
        if separator == ':':
            params, crc = params[:-4], params[-4:]
            if (len(crc) < 4 or not _HEX.fullmatch(crc)
                    or w.crc16(f'{name}:{params}'.encode('ascii', errors='replace'))
                    != int(crc, 16)):
                raise _Refused(w.BAD_COMMAND_CRC)
        run = self._commands.get(name)
        if run is None or (name in ('TX', 'BX') and name not in self.reply_formats):
            raise _Refused(w.INVALID)
        if not self.initialised and name not in ('RESET', 'INIT', 'COMM'):
            raise _Refused(w.NOT_INITIALISED)
        return run(params, now)

    def _setup_mode(self):
        if self.tracking:
            raise _Refused(w.BAD_MODE)

    def _handle(self, text) -> int:
        if len(text) != 2 or not _HEX.fullmatch(text):
            raise _Refused(w.PARAMETERS)
        if int(text, 16) not in self._ports:
            raise _Refused(w.INVALID_PORT)
        return int(text, 16)

    def _reset(self, params, now):
        self._power_up()
        return w.text_reply('RESET')

    def _init(self, params, now):
        if params:
            raise _Refused(w.PARAMETERS)
        self._ports_to_initialise()
        self.initialised, self.tracking = True, False
        return _OKAY

    def _comm(self, params, now):
        if len(params) != 5:
            raise _Refused(w.PARAMETERS)
        baud, bits, parity, stop, handshake = params
        if (baud not in BAUDS or bits not in '01' or parity not in '012' or stop not in '01'
                or handshake not in '01'):
            raise _Refused(w.COMM_FAIL)
        self.baud = BAUDS[baud]
        return _OKAY

    def _phsr(self, params, now):
        params = params or '00'
        if len(params) != 2 or not _HEX.fullmatch(params):
            raise _Refused(w.PARAMETERS)
        option = int(params, 16)
        if option > 4:
            raise _Refused(w.PARAMETER_RANGE)
        wanted = {0: lambda s: True,
                  1: lambda s: False,     # wired coils are never to be freed
                  2: lambda s: not s & w.INITIALISED,
                  3: lambda s: s & w.INITIALISED and not s & w.ENABLED,
                  4: lambda s: s & w.ENABLED}[option]
        listed = [h for h in self.handles if wanted(self._ports[h])]
        # per handle: hh and 3 hex digits of its status (the port status bits: unconfirmed)
        return w.text_reply(f'{len(listed):02X}' + ''.join(
            f'{h:02X}{self._ports[h] & 0xFFF:03X}' for h in listed))

    def _pinit(self, params, now):
        handle = self._handle(params)
        self._setup_mode()
        self._ports[handle] |= w.INITIALISED
        return _OKAY

    def _pena(self, params, now):
        handle = self._handle(params[:2])
        if params[2:] not in ('S', 'D', 'B'):
            raise _Refused(w.INVALID_PRIORITY)
        self._setup_mode()
        if not self._ports[handle] & w.INITIALISED:
            raise _Refused(w.PORT_NOT_INIT)
        self._ports[handle] |= w.ENABLED
        return _OKAY

    def _tstart(self, params, now):
        if params not in ('', '80'):
            raise _Refused(w.PARAMETER_RANGE)
        self._setup_mode()
        if params == '80':
            frame = self._current(now)
            self._frame_base = frame.number if frame else 0
        self.tracking = True
        return _OKAY

    def _tstop(self, params, now):
        if not self.tracking:
            raise _Refused(w.BAD_MODE)
        self.tracking = False
        return _OKAY

    def _reply_option(self, params) -> int:
        if not self.tracking:
            raise _Refused(w.BAD_MODE)
        if not params:
            return w.TRANSFORMS
        if len(params) != 4 or not _HEX.fullmatch(params):
            raise _Refused(w.PARAMETERS)
        option = int(params, 16)
        if option not in (w.TRANSFORMS, w.TRANSFORMS | w.NOT_NORMALLY_REPORTED):
            raise _Refused(w.PARAMETER_RANGE)
        return option

    def _tx(self, params, now):
        return self._tracking_reply(w.tx_reply, params, now)

    def _bx(self, params, now):
        return self._tracking_reply(w.bx_reply, params, now)

    def _tracking_reply(self, build, params, now) -> bytes:
        """Build a TX or BX reply; the last one again while its contents are the same."""
        key = (build, *self._records(self._reply_option(params), now))
        if key != self._last_reply[0]:
            self._last_reply = (key, build(*key[1:]))
        return self._last_reply[1]
