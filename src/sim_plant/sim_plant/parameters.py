"""Parameters of the simulated plant node (config/sim/sim_plant.yaml), SI units."""
import math
from pathlib import Path

from can.io.logger import MESSAGE_WRITERS
from needle_common.param_spec import Param
import numpy as np

from .aurora_emulator import FAULT_KINDS
from .aurora_frame import COIL_AXES, DEFAULT_POSITION, DEFAULT_RPY


def _vector3(value):
    ok = isinstance(value, (list, tuple)) and len(value) == 3 and all(np.isfinite(value))
    return None if ok else 'must be three finite numbers'


def _direction(value):
    return _vector3(value) or (None if np.linalg.norm(value) > 0 else 'must not be zero')


def _link_path(value):
    if value == '':
        return None
    path = Path(value)
    if not path.is_absolute():
        return 'must be an absolute path'
    if not path.parent.is_dir():
        return f'folder {path.parent} does not exist'
    if path.exists() and not path.is_symlink():
        return 'exists and is not a symlink'
    return None


def _trace_file(value):
    if value == '':
        return None
    path = Path(value)
    if path.suffix.lower() not in MESSAGE_WRITERS:
        return (f"needs a python-can log suffix ({', '.join(sorted(MESSAGE_WRITERS))}), "
                f"not '{path.suffix}'")
    if not path.parent.is_dir():
        return f'folder {path.parent} does not exist'
    return None


SPEC = [
    Param('true_curvature', 1 / 0.128,
          'true path curvature k of the simulated needle (unknown to the graph)',
          '1/m', min=0.0),
    # the CAN bus the driver reaches: a python-can-remote server on loopback serving a virtual
    # channel
    Param('can.port', 54321, 'TCP port of the CAN server (bound to 127.0.0.1)', min=1024,
          max=65535),
    Param('can.channel', 'sim_can', 'virtual channel the simulated drives sit on'),
    Param('can.bitrate', 1000000, 'bit rate', 'bit/s', min=10000, max=1000000),
    Param('can.trace', '',
          'file that receives every frame on the bus with its time (as candump -l on a rig; '
          'the format by the suffix, .log = candump); empty: no trace', check=_trace_file),
    # true mechanics of the simulated robot
    Param('insertion.node_id', 2, 'node id of the insertion drive', min=1, max=127),
    Param('insertion.pitch', 0.002, 'lead screw pitch', 'm/rev', min=0.0, min_exclusive=True),
    Param('insertion.counts_per_rev', 4096, 'motor encoder counts per revolution', min=1),
    Param('insertion.gear_ratio', 1.0, 'motor revolutions per screw revolution', min=0.0,
          min_exclusive=True),
    Param('insertion.lag', 0.002, 'shaft velocity time constant', 's', min=0.0),
    Param('rotation.node_id', 3, 'node id of the rotation drive', min=1, max=127),
    Param('rotation.counts_per_rev', 4096, 'motor encoder counts per revolution', min=1),
    Param('rotation.gear_ratio', 1.0, 'motor revolutions per collet revolution', min=0.0,
          min_exclusive=True),
    Param('rotation.lag', 0.002, 'shaft velocity time constant', 's', min=0.0),
    Param('step_period', 0.004, 'period of the simulation loop (sub-steps of at most 1 ms)', 's',
          min=0.0005, max=0.005),
    # the Aurora-like tracker
    Param('tracker.rate', 40.0, 'sample rate', 'Hz', min=1.0, max=1000.0),
    Param('tracker.position_noise', 0.25e-3, 'position noise, standard deviation per axis', 'm',
          min=0.0),
    Param('tracker.tangent_noise', math.radians(0.3),
          'tangent noise, standard deviation per tilt axis', 'rad',
          min=0.0),
    Param('tracker.latency', 0.004, 'delay from measurement to publication', 's', min=0.0,
          max=0.5),
    Param('tracker.dropout_probability', 0.005, 'chance per sample that the coil drops out',
          min=0.0, max=1.0),
    Param('tracker.dropout_duration', 0.05, 'length of a dropout', 's', min=0.0),
    Param('tracker.outlier_probability', 0.002, 'chance per sample of an outlier', min=0.0,
          max=1.0),
    Param('tracker.outlier_magnitude', 0.005, 'offset of an outlier', 'm', min=0.0),
    Param('tracker.seed', 1, 'random seed of the tracker noise', min=0),
    Param('tracker.silent_from', -1.0,
          'tracker silent from this time after the insertion starts (< 0: never)',
          's'),
    Param('tracker.silent_for', 0.0, 'length of that silence', 's', min=0.0),
    # disturbances (all off by default)
    Param('disturbance.torsion_tau', 0.0, 'torsional lag of the tip behind the base rotation', 's',
          min=0.0),
    Param('disturbance.curvature_slope', 0.0,
          'relative curvature change per metre of depth', '1/m'),
    Param('disturbance.buckle_start', -1.0,
          'carriage travel at which the shaft buckles (< 0: never)', 'm'),
    Param('disturbance.buckle_length', 0.0, 'carriage travel lost to buckling', 'm', min=0.0),
    Param('disturbance.windup_at_100mm', 0.0,
          'twist between base and tip that friction holds at 100 mm of depth, growing with '
          'depth (0: no windup; replaces torsion_tau when set)', 'rad', min=0.0),
    Param('disturbance.windup_slip_ratio', 1.0,
          'twist left after the tip slips, as a fraction of the limit (1: no stick-slip)',
          min=0.01, max=1.0),
    Param('disturbance.curvature_variation', 0.0,
          'RMS of the seeded relative curvature variation along the path', min=0.0, max=0.5),
    Param('disturbance.curvature_wavelength', 0.03,
          'length scale of that variation along the path', 'm', min=0.001),
    Param('disturbance.curvature_seed', 0, 'random seed of the curvature profile', min=0),
    Param('target.enabled', False,
          'simulate a target coil and publish its samples on /tracker/target'),
    Param('target.position', [0.0, 0.0, 0.085], 'initial target position in needle_base', 'm',
          check=_vector3),
    Param('target.displacement', [0.0, 0.0, 0.0], 'target displacement by tissue deformation', 'm',
          check=_vector3),
    Param('target.start', 2.0, 'deformation starts this long after the insertion starts', 's',
          min=0.0),
    Param('target.duration', 10.0, 'deformation lasts this long', 's', min=0.0),
    # fault injection (also through the ~/inject_fault service)
    Param('fault.axis', 'insertion', 'drive the fault hits', choices=('insertion', 'rotation')),
    Param('fault.kind', 'none',
          'fault to inject: EMCY, a jammed shaft, a pulled cable, RPDOs ignored for '
          'fault.duration, SDO answers fault.sdo_delay late, the mode of operation switched to '
          'fault.mode',
          choices=('none', 'emcy', 'following_error', 'silent', 'drop_rpdo', 'slow_sdo',
                   'mode_change')),
    Param('fault.duration', 0.3, 'drop_rpdo: how long the drive ignores RPDOs', 's', min=0.0),
    Param('fault.sdo_delay', 0.2, 'slow_sdo: how late the drive answers each SDO', 's', min=0.0,
          max=5.0),
    Param('fault.mode', 1,
          'mode_change: the mode of operation the drive switches to (1: profile position)',
          min=-128, max=127),
    Param('fault.at_time', -1.0,
          'inject the fault this long after the insertion starts (< 0: only by service)',
          's'),
    # the tracker on the wire: an NDI Aurora emulator (combined API) on a pty; SI but on the wire
    Param('aurora.device', '', "symlink kept pointing at the emulator's pty (the tracker node's "
          'device path); empty: none', check=_link_path),
    Param('aurora.reply_formats', 'tx_bx', 'reply formats offered (the other answers ERROR01)',
          choices=('tx_bx', 'tx', 'bx')),
    Param('aurora.tip_handle', 10, 'port handle of the tip coil', min=1, max=255),
    Param('aurora.target_handle', 11, 'port handle of the target coil', min=1, max=255),
    Param('aurora.field_generator.position', list(DEFAULT_POSITION),
          'origin of the field generator frame aurora in needle_base', 'm', check=_vector3),
    Param('aurora.field_generator.rpy', list(DEFAULT_RPY),
          'roll, pitch, yaw of aurora relative to needle_base (R = Rz Ry Rx)', 'rad',
          check=_vector3),
    Param('aurora.coil_axis', 'z', 'local axis of the reported quaternion along the coil',
          choices=tuple(COIL_AXES)),
    Param('aurora.target_axis', [0.0, 0.0, 1.0], 'axis of the target coil in needle_base',
          check=_direction),
    Param('aurora.seed', 1, 'seed of the coil roll and of the replies a crc_errors fault hits',
          min=0),
    Param('aurora.fault.kind', 'none', 'Aurora fault to inject (aurora_emulator.AuroraFault)',
          choices=('none',) + FAULT_KINDS + ('link_closed',)),
    Param('aurora.fault.at_time', -1.0, 'inject it this long after the insertion starts '
          '(< 0: never by time)', 's'),
    Param('aurora.fault.duration', 0.5, 'length of the fault', 's', min=0.0),
    Param('aurora.fault.coil', 'both', 'coil_missing, out_of_volume, partly_out_of_volume: '
          'the coil hit', choices=('tip', 'target', 'both')),
    Param('aurora.fault.crc_fraction', 0.5, 'crc_errors: share of the replies with a wrong CRC',
          min=0.0, max=1.0),
    Param('aurora.fault.delay', 0.3, 'slow_replies: how late each reply comes', 's', min=0.0,
          max=10.0),
    Param('aurora.fault.same_data', False, 'repeated_frames: the readings repeat too'),
    Param('ground_truth_rate', 100.0, 'rate of /sim_plant/ground_truth', 'Hz', min=1.0,
          max=1000.0),
]
