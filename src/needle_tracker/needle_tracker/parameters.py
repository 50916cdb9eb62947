"""Parameters of the tracker node (config/needle_tracker.yaml), SI units."""
import math

from needle_common.param_spec import Param

from .aurora_link import BAUD_CODES, COIL_AXES, POLL_COMMANDS
from .registration import RestLimits

_R = RestLimits()


def _device_path(value):
    return None if value.startswith('/') else 'must be an absolute device path'


SPEC = [
    Param('device', '/dev/ttyUSB0',
          'serial device of the Aurora (the slave of a pty for an emulator)', check=_device_path),
    Param('baud', 115200, 'baud rate set by COMM after INIT', 'Bd',
          choices=tuple(sorted(BAUD_CODES))),
    Param('tip_handle', 10, 'port handle of the tip coil (10 = 0x0A)', min=1, max=255),
    Param('target_handle', 0, 'port handle of the target coil; 0: none', min=0, max=255),
    Param('coil_axis', 'z', "the coils' local axis along which they lie: the tangent",
          choices=tuple(COIL_AXES)),
    Param('reply_format', 'tx', 'poll command: tx (TX:0801, text) or bx (BX:0801, binary)',
          choices=tuple(POLL_COMMANDS)),
    Param('poll_period', 0.002,
          'time from one poll to the next; repeated frames are not published', 's',
          min=0.0005, max=0.1),
    Param('reconnect_period', 1.0, 'after a link failure, the link is reopened this often', 's',
          min=0.1, max=60.0),
    Param('reply_timeout', 2.0,
          'while tracking, no reply to a poll for this long: the link process is killed and '
          'a new one opens the link at once (ndicapi itself waits 5 s); no sample means no '
          'motion already, so this only speeds up the recovery and must not fire on a host '
          'stall; also the longest spell of bad CRCs alone before the link is reopened', 's',
          min=0.1, max=10.0),
    Param('connect_timeout', 15.0,
          'the connect sequence (INIT, a serial break and INIT again, PINIT, PENA, TSTART) '
          'taking longer: its process is killed and a new one tries', 's', min=0.5, max=60.0),
    Param('frame_clock.window', 5.0, 'frame clock: frames received within this long are fitted',
          's', min=0.5, max=60.0),
    Param('frame_clock.reset_tolerance', 0.005,
          'frame clock: a frame received earlier than the fit allows by more restarts it', 's',
          min=1e-4, max=0.1),
    Param('frame_clock.latency', 0.0,
          'least delay from a measurement to its reply, which receive times cannot reveal; '
          'subtracted from every stamp', 's', min=0.0, max=0.1),
    Param('registration.samples', 40, 'visible tip samples averaged by ~/register', min=2),
    Param('registration.duration', 3.0, 'longest ~/register waits for them', 's',
          min=0.1, max=60.0),
    Param('registration.max_position_spread', _R.max_position_spread,
          'refused above this RMS distance of the positions from their mean (not at rest); also '
          'the most the insertion joint may move meanwhile', 'm', min=0.0, min_exclusive=True),
    Param('registration.max_tangent_spread', _R.max_tangent_spread,
          'refused above this RMS angle of the tangents from their mean (not at rest); also '
          'the most the rotation joint may move meanwhile', 'rad', min=0.0, min_exclusive=True),
    Param('registration.on_start', False,
          'take the registration by itself once tracking with fresh joints (the sim, where '
          'every graph starts with the needle at rest at its entry point); on the rig the '
          'operator calls ~/register with the needle in place'),
    Param('registration.max_joint_age', 0.5,
          'refused when the latest joint state is older than this', 's',
          min=0.0, min_exclusive=True),
    Param('bevel_offset', 0.0, 'phi0: the tip y axis at rotation joint zero about the tangent '
          'from the reference direction (registration.bevel_offset)', 'rad',
          min=-math.pi, max=math.pi),
]
