"""
The Aurora emulator's parts from the node's ``aurora.*`` parameters (parameters.py).

Use, with ``p`` the validated parameters::

    generator = field_generator(p)          # needle_base -> aurora readings
    link = AuroraPty(emulator(p), link_path=p['aurora.device'])
    ...each tracker frame (the AuroraTracker sample s of the tip, target position t):
    link.emulator.set_frame(s.frame_number, s.stamp, {
        p['aurora.tip_handle']: generator.sample_reading(s),
        p['aurora.target_handle']: generator.reading(t, p['aurora.target_axis'], s.visible,
                                                     s.rms_error)})
    link.inject(fault(p))                   # at aurora.fault.at_time, unless fault(p) is None
    link.stop()
"""
from typing import Optional

from .aurora_emulator import AuroraEmulator, AuroraFault
from .aurora_frame import FieldGenerator

_FORMATS = {'tx_bx': ('TX', 'BX'), 'tx': ('TX',), 'bx': ('BX',)}


def field_generator(p) -> FieldGenerator:
    """Build the field generator's frame and coil readings of ``p``."""
    return FieldGenerator(p['aurora.field_generator.position'], p['aurora.field_generator.rpy'],
                          p['aurora.coil_axis'], p['aurora.seed'])


def emulator(p) -> AuroraEmulator:
    """Build the emulator of ``p``: the tip and target handles, the reply formats offered."""
    return AuroraEmulator((p['aurora.tip_handle'], p['aurora.target_handle']),
                          _FORMATS[p['aurora.reply_formats']], p['aurora.seed'])


def fault(p) -> Optional[AuroraFault]:
    """Build the fault ``aurora.fault.*`` of ``p``, None for kind 'none'."""
    if p['aurora.fault.kind'] == 'none':
        return None
    return make_fault(p, p['aurora.fault.kind'], p['aurora.fault.duration'],
                      p['aurora.fault.coil'], p['aurora.fault.crc_fraction'],
                      p['aurora.fault.delay'], p['aurora.fault.same_data'])


def make_fault(p, kind: str, duration: float, coil: str, crc_fraction: float, delay: float,
               same_data: bool) -> AuroraFault:
    """
    Build a fault on the coil(s) ``coil`` (tip, target, both) of ``p``.

    ValueError naming a bad value.
    """
    if coil not in ('tip', 'target', 'both'):
        raise ValueError(f"coil {coil!r}: not 'tip', 'target' or 'both'")
    handles = () if coil == 'both' else (p[f'aurora.{coil}_handle'],)
    return AuroraFault(kind, duration, handles, crc_fraction, delay, same_data)
