"""
The rig profile's safety bounds (documented in config/rig/robot_driver.yaml).

:func:`violations` lists, for the driver's merged parameters, every value
outside its bound; bring-up refuses a rig start while the list is not empty,
and a test keeps the installed rig profile inside them.
"""

from typing import List

#: A lost drive (no heartbeat) must be noticed within this [s].
DRIVE_LOSS_LIMIT = 0.2
#: A drive must stop within this after the master falls silent [s].
MASTER_LOSS_LIMIT = 0.2
#: No command this long must stop the drives [s].
COMMAND_TIMEOUT_LIMIT = 0.1
INTERFACE, CHANNEL = 'socketcan', 'can0'
DRIVES = ('insertion', 'rotation')


def violations(params: dict) -> List[str]:
    """Every rig safety rule the driver's nested parameters ``params`` break, as sentences."""
    out = []
    bus = params.get('bus', {})
    if bus.get('interface') != INTERFACE:
        out.append(f"bus.interface = {bus.get('interface')!r}: the rig uses {INTERFACE!r}")
    if bus.get('channel') != CHANNEL:
        out.append(f"bus.channel = {bus.get('channel')!r}: the rig uses {CHANNEL!r}")
    multiplier = float(bus.get('heartbeat_multiplier', 0.0))
    master = float(bus.get('master_heartbeat_period', 0.0))
    if multiplier < 2.0:
        out.append(
            f'bus.heartbeat_multiplier = {multiplier!r} < 2: '
            'one late heartbeat reads as a lost drive'
        )
    for name in DRIVES:
        drive = params.get(name, {})
        loss = float(drive.get('heartbeat_period', 0.0)) * multiplier
        if not 0.0 < loss <= DRIVE_LOSS_LIMIT:
            out.append(
                f'{name}.heartbeat_period * bus.heartbeat_multiplier = {loss:.3f} s: a lost drive '
                f'must be noticed within (0, {DRIVE_LOSS_LIMIT}] s'
            )
        consumer = float(drive.get('consumer_heartbeat_timeout', 0.0))
        if not 2.0 * master <= consumer <= MASTER_LOSS_LIMIT:
            out.append(
                f'{name}.consumer_heartbeat_timeout = {consumer!r} s: must lie in '
                f'[2 * bus.master_heartbeat_period = {2.0 * master:.3f}, {MASTER_LOSS_LIMIT}] s'
            )
    timeout = float(params.get('command_timeout', 0.0))
    if not 0.0 < timeout <= COMMAND_TIMEOUT_LIMIT:
        out.append(f'command_timeout = {timeout!r} s: must lie in (0, {COMMAND_TIMEOUT_LIMIT}] s')
    return out
