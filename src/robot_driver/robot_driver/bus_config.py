"""
Bus and drive description of the driver (``config/robot_driver.yaml``), validated.

Parameter names nest with dots as ROS flattens the YAML under
``ros__parameters`` (``bus.interface``, ``insertion.node_id``, ...), in the
spirit of ros2_canopen's bus.yml. :data:`SPEC` declares them all;
:func:`load` checks a nested or flat dict and returns a :class:`DriverConfig`,
refusing bad values with a :class:`ConfigError` that names the parameter.
"""
from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any, Mapping

import can
from needle_common.param_spec import ConfigError, Param, validate
import yaml

from .command_shaper import AxisLimits
from .scaling import AxisScaling

INT32_MAX = 2 ** 31 - 1
UINT32_MAX = 2 ** 32 - 1


def _known_interface(name: str):
    if name not in can.VALID_INTERFACES:
        return 'unknown python-can interface; one of ' + ', '.join(sorted(can.VALID_INTERFACES))
    return None


def _drive_spec(name: str, node_id: int, max_velocity: float, max_acceleration: float, unit: str,
                tolerance: float) -> list:
    identity = ('the set-up refuses a drive whose {} differs; -1: not checked')
    return [
        Param(f'{name}.node_id', node_id, 'CANopen node id of the drive', min=1, max=127),
        Param(f'{name}.heartbeat_period', 0.05, 'heartbeat period the drive produces (0x1017)',
              's',
              min=0.001, max=65.535),
        Param(f'{name}.consumer_heartbeat_timeout', 0.2,
              "the drive stops when the master's heartbeat is missing this long (0x1016)", 's',
              min=0.001, max=65.535),
        Param(f'{name}.counts_per_rev', 4096, 'motor encoder counts per motor revolution', min=1),
        Param(f'{name}.gear_ratio', 1.0, 'motor revolutions per output revolution', min=0.0,
              min_exclusive=True),
        Param(f'{name}.max_velocity', max_velocity, 'speed limit', f'{unit}/s', min=0.0,
              min_exclusive=True),
        Param(f'{name}.max_acceleration', max_acceleration, 'acceleration and deceleration limit',
              f'{unit}/s^2',
              min=0.0, min_exclusive=True),
        Param(f'{name}.following_tolerance', tolerance,
              'following monitor: the actual velocity (0x606C) may leave the target by this much',
              f'{unit}/s', min=0.0, min_exclusive=True),
        Param(f'{name}.following_time', 0.1,
              'following monitor: both axes halt when the actual velocity stays out of tolerance '
              'this long', 's', min=0.0, max=2.0, min_exclusive=True),
        Param(f'{name}.device_type', -1, identity.format('device type (0x1000)'), min=-1,
              max=UINT32_MAX),
        Param(f'{name}.vendor_id', -1, identity.format('vendor id (0x1018:1)'), min=-1,
              max=UINT32_MAX),
        Param(f'{name}.product_code', -1, identity.format('product code (0x1018:2)'), min=-1,
              max=UINT32_MAX),
    ]


SPEC = [
    Param('command_timeout', 0.1, 'no command for this long means zero velocity on both axes', 's',
          min=0.0, max=1.0, min_exclusive=True),
    Param('bus.interface', 'remote', 'python-can interface (rig: socketcan)',
          check=_known_interface),
    Param('bus.channel', 'ws://127.0.0.1:54321/', 'python-can channel (rig: can0)'),
    Param('bus.bitrate', 1000000, 'CAN bit rate', 'bit/s', min=10000, max=1000000),
    Param('bus.sync_period', 0.01, 'SYNC period; the drives send their feedback on every SYNC',
          's',
          min=0.001, max=1.0),
    Param('bus.master_node_id', 1, "node id of the master's heartbeat", min=1, max=127),
    Param('bus.master_heartbeat_period', 0.05, 'heartbeat period the master produces', 's',
          min=0.001, max=65.535),
    Param('bus.heartbeat_multiplier', 3.0,
          'a drive is lost after this many of its heartbeat periods of silence',
          min=1.0, min_exclusive=True),
    Param('bus.sdo_timeout', 0.5, 'an SDO without answer this long is tried again', 's', min=0.01,
          max=5.0),
    Param('bus.sdo_attempts', 3,
          'tries of one set-up SDO that got no answer (an abort is not tried again)',
          min=1, max=10),
    Param('bus.setup_timeout', 30.0,
          'deadline of a set-up (SDO and state machine of both drives, in '
          'parallel)', 's', min=1.0, max=300.0),
    Param('bus.reconnect_period', 0.5, 'after the bus is lost, it is opened again this often', 's',
          min=0.05, max=10.0),
    *_drive_spec('insertion', 2, 0.02, 0.5, 'm', 0.002),
    Param('insertion.pitch', 0.002, 'lead screw pitch', 'm/rev', min=0.0, min_exclusive=True),
    Param('insertion.min_position', 0.0, 'soft limit: carriage travel minimum', 'm'),
    Param('insertion.max_position', 0.15, 'soft limit: carriage travel maximum', 'm'),
    *_drive_spec('rotation', 3, 4 * math.pi, 1000.0, 'rad', 1.0),
]


@dataclass(frozen=True)
class BusConfig:
    interface: str
    channel: str
    bitrate: int
    sync_period: float
    master_node_id: int
    master_heartbeat_period: float
    heartbeat_multiplier: float
    sdo_timeout: float
    sdo_attempts: int
    setup_timeout: float
    reconnect_period: float


@dataclass(frozen=True)
class DriveConfig:
    """One axis; positions in m (insertion) or rad (rotation), rotation without travel limits."""

    name: str
    node_id: int
    heartbeat_period: float
    consumer_heartbeat_timeout: float
    scaling: AxisScaling
    limits: AxisLimits
    following_tolerance: float = math.inf
    following_time: float = 0.1
    device_type: int = -1           # identity the set-up checks; -1: not checked
    vendor_id: int = -1
    product_code: int = -1


@dataclass(frozen=True)
class DriverConfig:
    bus: BusConfig
    insertion: DriveConfig
    rotation: DriveConfig
    command_timeout: float

    @property
    def drives(self) -> tuple:
        return self.insertion, self.rotation


def _flatten(values: Mapping[str, Any], prefix: str = '') -> dict:
    flat = {}
    for key, value in values.items():
        if isinstance(value, Mapping):
            flat.update(_flatten(value, f'{prefix}{key}.'))
        else:
            flat[f'{prefix}{key}'] = value
    return flat


def _drive(v: dict, name: str, scaling: AxisScaling, **travel) -> DriveConfig:
    g = {k.split('.', 1)[1]: x for k, x in v.items() if k.startswith(name + '.')}
    limits = AxisLimits(g['max_velocity'], g['max_acceleration'], **travel)
    drive = DriveConfig(name, g['node_id'], g['heartbeat_period'], g['consumer_heartbeat_timeout'],
                        scaling,
                        limits, g['following_tolerance'], g['following_time'], g['device_type'],
                        g['vendor_id'], g['product_code'])
    for key, value, limit in (('max_velocity', limits.max_velocity, INT32_MAX),
                              ('max_acceleration', limits.max_acceleration, UINT32_MAX)):
        if scaling.to_counts(value) > limit:
            raise ConfigError(f"parameter '{name}.{key}' = {value!r}: too large for the drive "
                              f'({scaling.to_counts(value)} counts exceed {limit})')
    return drive


def _check_consistency(cfg: DriverConfig) -> None:
    ids = {'bus.master_node_id': cfg.bus.master_node_id}
    for drive in cfg.drives:
        key = f'{drive.name}.node_id'
        for other, node_id in ids.items():
            if node_id == drive.node_id:
                raise ConfigError(f"parameter '{key}' = {drive.node_id}: duplicate of '{other}'")
        ids[key] = drive.node_id
        if drive.consumer_heartbeat_timeout <= cfg.bus.master_heartbeat_period:
            raise ConfigError(f"parameter '{drive.name}.consumer_heartbeat_timeout' = "
                              f'{drive.consumer_heartbeat_timeout!r}: must exceed '
                              f'bus.master_heartbeat_period ({cfg.bus.master_heartbeat_period!r})')
    ins = cfg.insertion.limits
    if not ins.min_position < ins.max_position:
        raise ConfigError(f"parameter 'insertion.max_position' = {ins.max_position!r}: must "
                          f'exceed insertion.min_position ({ins.min_position!r})')


def load(values: Mapping[str, Any]) -> DriverConfig:
    """Validate the parameters (nested as in the YAML, or flat with dots) into a DriverConfig."""
    v = validate(SPEC, _flatten(values))
    bus = BusConfig(**{k.split('.', 1)[1]: x for k, x in v.items() if k.startswith('bus.')})
    insertion = _drive(v, 'insertion', AxisScaling.lead_screw(v['insertion.pitch'],
                                                              v['insertion.counts_per_rev'],
                                                              v['insertion.gear_ratio']),
                       min_position=v['insertion.min_position'],
                       max_position=v['insertion.max_position'])
    rotation = _drive(v, 'rotation',
                      AxisScaling.rotary(v['rotation.counts_per_rev'], v['rotation.gear_ratio']))
    cfg = DriverConfig(bus, insertion, rotation, v['command_timeout'])
    _check_consistency(cfg)
    return cfg


def load_file(path: Path, node_name: str = 'robot_driver') -> DriverConfig:
    """Load ``node_name: ros__parameters:`` of a ROS parameter YAML file."""
    with open(path) as f:
        return load(yaml.safe_load(f)[node_name]['ros__parameters'])
