"""
An NDI Aurora over ndicapy (NDI's combined-API client): connect, poll, decode 5-DOF coils.

Connect (:meth:`AuroraLink.open`): ``INIT:`` (when the unit does not answer,
a serial break and ``INIT:`` again: it may still run at the baud of an earlier
session), ``COMM`` at the configured baud (ndicapi switches the host after
OKAY), ``PHSR:02`` -> ``PINIT`` each, ``PHSR:03`` -> ``PENA:hhD`` (dynamic)
each, the configured handles must be among ``PHSR:04`` (enabled), then
``TSTART:80`` (frame counter from zero) and one poll, which a unit that does
not offer the configured reply format refuses.

Poll (:meth:`AuroraLink.poll`): one ``TX:0801`` or ``BX:0801`` (transforms and
status, out-of-volume transforms too); both clocks are read as soon as the
reply is in. Per configured handle a :class:`Coil`: visible only with a
transform and no port or system bit that voids it (``tracker_status``), so a
coil wholly or partly out of volume is never a valid sample; position [m] and
coil axis (the configured local axis rotated by the quaternion: the roll about
that axis is a convention of the Aurora, not a measurement, and is not used)
are NaN when not visible.

Failures raise a :class:`LinkError` subclass; after one the link is closed
and must be opened again, except after a poll's :class:`CrcError`: ndicapi
read that reply to its end, so the next poll may well succeed (line noise).
 ndicapy's quirks dealt with here: handles go in as
1-byte ``bytes``; in BX replies ndicapi sign-extends each status byte over
the bytes above it (:func:`unextend`); a BX reply of 128 bytes or more makes
``ndiCommand`` raise UnicodeDecodeError although ndicapi decoded it; a BX
command answered ERRORxx fails as a bad CRC (ndicapi checks the text reply's
CRC as binary). One is beyond reach from Python: a reply, TX or BX, with a
bad CRC that is not valid UTF-8 up to its first NUL byte crashes the process
(ndicapy 3.7.6 releases a NULL reply); hence the node runs the link in a
process of its own (``aurora_worker``).
"""
from dataclasses import dataclass
import math
import time
from typing import Dict, Optional, Sequence

import numpy as np

from . import tracker_status as ts

#: COMM baud codes (ndicapi on Linux refuses 921600 and 1228739).
BAUD_CODES = {9600: '0', 14400: '1', 19200: '2', 38400: '3', 57600: '4', 115200: '5',
              230400: 'A'}
POLL_COMMANDS = {'tx': 'TX:0801', 'bx': 'BX:0801'}
COIL_AXES = {'x': (1.0, 0.0, 0.0), 'y': (0.0, 1.0, 0.0), 'z': (0.0, 0.0, 1.0)}

# ndicapi error codes (ndicapi.h): replies' ERRORxx codes are below 0x100
_BAD_CRC, _OPEN_ERROR, _TIMEOUT, _WRITE_ERROR, _READ_ERROR = 0x100, 0x101, 0x103, 0x104, 0x105

VISIBLE, MISSING, DISABLED = 'visible', 'missing', 'disabled'


class LinkError(Exception):
    """A failed exchange with the tracker: close the link and open it again."""


class LinkTimeout(LinkError):
    """No (complete) reply within ndicapi's timeout (5 s)."""


class CrcError(LinkError):
    """A reply whose CRC does not match."""


class ErrorReply(LinkError):
    """The tracker answered ``ERRORxx``; ``code`` is xx."""

    def __init__(self, message: str, code: int):
        super().__init__(message)
        self.code = code


class DeviceGone(LinkError):
    """The device cannot be opened, read or written."""


class SetupError(LinkError):
    """The tracker answered, but not as tracking needs (a reply, a handle not enabled)."""


@dataclass(frozen=True)
class LinkConfig:
    """What to open and track: device path, baud, coil handles, local coil axis, format."""

    device: str
    handles: Sequence[int]
    baud: int = 115200
    coil_axis: str = 'z'
    reply_format: str = 'tx'


@dataclass(frozen=True)
class Coil:
    """One coil of a frame, SI units, in the tracker's frame (aurora)."""

    handle: int
    state: str                    # VISIBLE, MISSING, DISABLED or why the transform is void
    position: np.ndarray          # m; NaN unless visible
    axis: np.ndarray              # unit coil axis; NaN unless visible
    rms_error: float              # m, the Aurora's fit error; NaN unless visible
    port_status: int
    frame_number: Optional[int]   # None when the reply has none for the handle

    @property
    def visible(self) -> bool:
        """Return True when position and axis are a valid measurement."""
        return self.state == VISIBLE


@dataclass(frozen=True)
class Frame:
    """One reply: when it arrived (both clocks), system status, frame number, the coils."""

    receive_monotonic: float      # s, time.monotonic()
    receive_wall: float           # s, time.time()
    system_status: int
    frame_number: Optional[int]   # the highest of the coils'; None when none has one
    coils: Dict[int, Coil]        # empty for a repeat not decoded (AuroraLink.poll(seen))

    def wall(self, monotonic: float) -> float:
        """Return a time of the monotonic clock on the wall clock, as the two were at receipt."""
        return monotonic + self.receive_wall - self.receive_monotonic

    def plain(self) -> tuple:
        """Return the frame as nested tuples of Python numbers and strings (for marshal)."""
        return (self.receive_monotonic, self.receive_wall, self.system_status, self.frame_number,
                tuple((c.handle, c.state, c.position.tolist(), c.axis.tolist(), c.rms_error,
                       c.port_status, c.frame_number) for c in self.coils.values()))

    @classmethod
    def from_plain(cls, plain: tuple) -> 'Frame':
        """Return the frame that :meth:`plain` gave ``plain`` of."""
        mono, wall, system, number, coils = plain
        return cls(mono, wall, system, number,
                   {c[0]: Coil(c[0], c[1], np.array(c[2]), np.array(c[3]), *c[4:])
                    for c in coils})


def unextend(raw: int, nbytes: int) -> int:
    """
    Undo ndicapi's sign extension of a BX status field of ``nbytes`` bytes.

    ndicapi widens each byte as a signed char: a byte with bit 7 set fills
    every byte above it with ones, so those are lost and read as zero here.
    """
    value = 0
    for k in range(nbytes):
        byte = (raw >> (8 * k)) & 0xFF
        value |= byte << (8 * k)
        if byte & 0x80:
            break
    return value


def _void_reason(port_status: int, system_status: int) -> Optional[str]:
    bad_system = system_status & ts.SYSTEM_INVALID
    if bad_system:
        return ', '.join(ts.names(bad_system, ts.SYSTEM_BITS))
    bad_port = port_status & ts.PORT_INVALID
    return ', '.join(ts.names(bad_port, ts.PORT_BITS)) if bad_port else None


def decode_coil(handle: int, transform, port_status: int, frame_number: Optional[int],
                system_status: int, coil_axis) -> Coil:
    """
    Decode one coil into a :class:`Coil`.

    ``transform`` is ndicapy's (q0 qx qy qz, x y z [mm], error [mm]) or its
    string ``MISSING``/``DISABLED``; the port and system status void it. Scalar
    arithmetic, not numpy: on 3-vectors it costs a fifth of the time, and this runs
    between reading a reply and publishing its sample.
    """
    if isinstance(transform, str):
        state = MISSING if transform == 'MISSING' else DISABLED
        return Coil(handle, state, np.full(3, np.nan), np.full(3, np.nan), math.nan,
                    port_status, frame_number)
    w, x, y, z, px, py, pz, err = map(float, transform)
    why = _void_reason(port_status, system_status)
    n2 = w * w + x * x + y * y + z * z
    if why is None and not (all(map(math.isfinite, (w, x, y, z, px, py, pz, err)))
                            and 0.25 < n2 < 2.25):
        why = 'transform not finite or not a rotation'
    if why:
        return Coil(handle, why, np.full(3, np.nan), np.full(3, np.nan), math.nan,
                    port_status, frame_number)
    return Coil(handle, VISIBLE, np.array((px * 1e-3, py * 1e-3, pz * 1e-3)),
                _rotated(2.0 / n2, w, x, y, z, *coil_axis), err * 1e-3, port_status,
                frame_number)


def _rotated(s, w, x, y, z, vx, vy, vz):
    """
    Return v rotated by the quaternion (w, x, y, z), ``s = 2 / |q|^2``: q need not be unit.

    The matrix with that ``s`` is orthogonal for any q != 0: a unit v stays unit.
    """
    return np.array((
        (1 - s * (y * y + z * z)) * vx + s * (x * y - w * z) * vy + s * (x * z + w * y) * vz,
        s * (x * y + w * z) * vx + (1 - s * (x * x + z * z)) * vy + s * (y * z - w * x) * vz,
        s * (x * z - w * y) * vx + s * (y * z + w * x) * vy + (1 - s * (x * x + y * y)) * vz))


class AuroraLink:
    """The connect sequence, polling and closing over ndicapy (``api``: the module)."""

    def __init__(self, config: LinkConfig, api=None):
        """Check ``config``; nothing is opened yet."""
        if config.baud not in BAUD_CODES:
            raise ValueError(f'baud {config.baud} not one of {sorted(BAUD_CODES)}')
        if config.reply_format not in POLL_COMMANDS:
            raise ValueError(f"reply_format {config.reply_format!r} not 'tx' or 'bx'")
        if api is None:
            import ndicapy as api
        self.config, self.api = config, api
        self.axis = COIL_AXES[config.coil_axis]
        self.binary = config.reply_format == 'bx'
        self._dev = None
        self._tracking = False

    @property
    def is_open(self) -> bool:
        """Return True between a successful :meth:`open` and :meth:`close` or a failure."""
        return self._dev is not None

    def open(self) -> Frame:  # noqa: A003 (the link's public open/close pair)
        """
        Open the device and run the connect sequence; on failure the link is closed.

        Returns the frame of the sequence's poll: the one current when tracking
        started, measured before the link could see it, so its receive time
        tells little of when; it is no new frame to a caller.
        """
        dev = self.api.ndiOpen(self.config.device)
        if dev is None:
            raise DeviceGone(f'cannot open {self.config.device}')
        self._dev = dev
        try:
            return self._connect()
        except LinkError:
            self.close()
            raise

    def _connect(self) -> Frame:
        try:
            reply = self._command('INIT:')
        except (LinkTimeout, CrcError, ErrorReply):
            try:
                self._command(None)             # serial break: the unit to 9600 baud
            except (LinkTimeout, CrcError, ErrorReply, SetupError):
                pass                            # a pty carries no break: INIT again regardless
            reply = self._command('INIT:')
        self._expect('INIT:', reply, 'OKAY')
        comm = f'COMM:{BAUD_CODES[self.config.baud]}0000'
        self._expect(comm, self._command(comm), 'OKAY')
        for handle in self._handles('02'):
            self._command(f'PINIT:{handle:02X}')
        for handle in self._handles('03'):
            self._command(f'PENA:{handle:02X}D')
        enabled = self._handles('04')
        absent = [h for h in self.config.handles if h not in enabled]
        if absent:
            raise SetupError('handle(s) ' + ', '.join(f'{h:02X}' for h in absent)
                             + ' not enabled; enabled: '
                             + (', '.join(f'{h:02X}' for h in enabled) or 'none'))
        self._expect('TSTART:80', self._command('TSTART:80'), 'OKAY')
        self._tracking = True
        poll = POLL_COMMANDS[self.config.reply_format]
        try:
            self._command(poll)
        except (ErrorReply, CrcError) as exc:
            raise SetupError(f'{poll} refused ({exc}): does the unit offer '
                             f'{self.config.reply_format.upper()} replies? (ndicapi reads an '
                             'ERROR reply to BX as a bad CRC)') from None
        return self._decode(time.monotonic(), time.time())

    def _handles(self, kind: str) -> list:
        self._command(f'PHSR:{kind}')
        n = self.api.ndiGetPHSRNumberOfHandles(self._dev)
        return [self.api.ndiGetPHSRHandle(self._dev, i) for i in range(n)]

    @staticmethod
    def _expect(command: str, reply, want: str) -> None:
        if not (isinstance(reply, str) and reply.startswith(want)):
            raise SetupError(f'{command} answered {reply!r}, not {want}')

    def _command(self, command: Optional[str]):
        """Send ``command`` (None: a serial break); the reply without CRC, typed errors."""
        api, dev = self.api, self._dev
        try:
            return api.ndiCommand(dev, command)
        except UnicodeDecodeError:
            if self.binary and int(api.ndiGetError(dev)) == 0:
                return None                     # a long BX reply, decoded by ndicapi
            raise CrcError(f'{command}: reply not decodable') from None
        except OSError:
            code = int(api.ndiGetError(dev))
        text = f'{command or "serial break"}: {api.ndiErrorString(code)} (0x{code:02X})'
        if code == _TIMEOUT:
            raise LinkTimeout(text)
        if code == _BAD_CRC:
            raise CrcError(text)
        if code in (_OPEN_ERROR, _WRITE_ERROR, _READ_ERROR):
            raise DeviceGone(text)
        if code < 0x100:
            raise ErrorReply(text, code)
        raise SetupError(text)

    def poll(self, seen: Optional[int] = None) -> Frame:
        """
        One TX or BX exchange, decoded; a :class:`LinkError` but a CRC error closes the link.

        A reply of frame number ``seen`` (the last one decoded) is a repeat: its
        coils are not decoded (empty), as polls outnumber the frames many times.
        """
        if self._dev is None:
            raise DeviceGone('link not open')
        try:
            self._command(POLL_COMMANDS[self.config.reply_format])
        except CrcError:
            raise                               # the link stays open: poll again
        except LinkError:
            self._tracking = False
            self.close()
            raise
        mono, wall = time.monotonic(), time.time()
        return self._decode(mono, wall, seen)

    def _decode(self, mono: float, wall: float, seen: Optional[int] = None) -> Frame:
        api, dev = self.api, self._dev
        if self.binary:
            get_transform, get_port, get_frame = (
                api.ndiGetBXTransform, api.ndiGetBXPortStatus, api.ndiGetBXFrame)
            system = unextend(int(api.ndiGetBXSystemStatus(dev)), 2)
        else:
            get_transform, get_port, get_frame = (
                api.ndiGetTXTransform, api.ndiGetTXPortStatus, api.ndiGetTXFrame)
            system = int(api.ndiGetTXSystemStatus(dev)) & 0xFFFF
        raw = {}
        for handle in self.config.handles:
            key = bytes([handle])
            transform = get_transform(dev, key)
            if transform == 'DISABLED':         # a BX reply carries no status for it
                raw[handle] = (transform, 0, None)
            else:
                port = int(get_port(dev, key))
                raw[handle] = (transform, unextend(port, 4) if self.binary else port & 0xFFFFFFFF,
                               int(get_frame(dev, key)))
        numbers = [number for _, _, number in raw.values() if number is not None]
        number = max(numbers) if numbers else None
        if number is not None and number == seen:
            return Frame(mono, wall, system, number, {})
        coils = {handle: decode_coil(handle, transform, port, n, system, self.axis)
                 for handle, (transform, port, n) in raw.items()}
        return Frame(mono, wall, system, number, coils)

    def close(self) -> None:
        """Stop tracking if the link is healthy, and close the device; idempotent."""
        if self._dev is None:
            return
        if self._tracking:
            self._tracking = False
            try:
                self._command('TSTOP:')
            except LinkError:
                pass                            # closing regardless
        dev, self._dev = self._dev, None
        self.api.ndiClose(dev)
