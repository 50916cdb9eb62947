"""
Parameters of the controller node (config/needle_controller.yaml), paper names.

:data:`SPEC` lists them with units and ranges; :func:`check_rules` checks the
rules that tie several of them together (``ConfigError`` naming them);
:func:`bound_warning` says when the error bound (14) does not hold.
"""
import math

from needle_common.param_spec import ConfigError, Param

SPEC = [
    Param('law', 'boundary_layer',
          'control law for point goals: sign (5), boundary_layer (19), rotation_limited (21)',
          choices=('sign', 'boundary_layer', 'rotation_limited')),
    Param('lambda1', 0.005, 'insertion speed lambda1 of (5)', 'm/s', min=0.0, max=0.05,
          min_exclusive=True),
    Param('lambda2', 2 * math.pi, 'rotation speed lambda2 of (5)', 'rad/s', min=0.0, max=50.0,
          min_exclusive=True),
    Param('epsilon', math.radians(10), 'boundary layer thickness epsilon of (19), (21) and (22)',
          'rad', min=0.0,
          max=math.pi, min_exclusive=True),
    Param('theta_max', math.radians(270), 'rotation limit theta_max of (21)', 'rad', min=0.0,
          min_exclusive=True),
    Param('alpha', math.radians(45), 'unwinding threshold alpha of (21), below theta_max', 'rad',
          min=0.0,
          min_exclusive=True),
    Param('k_p', 2.0, 'insertion gain k_p of the tracking law (22)', '1/s', min=0.0),
    Param('u1_max', 0.01, 'insertion speed limit of the tracking law (22)', 'm/s', min=0.0,
          max=0.05,
          min_exclusive=True),
    Param('curvature', 1 / 0.128,
          'expected path curvature k, only for the bound (14) and reachability (6)', '1/m',
          min=0.0, min_exclusive=True),
    Param('rate', 100.0,
          'status rate and minimum command rate (zero or held commands); commands follow the tip '
          'states, so set it to their rate (the boundary layer rules assume updates every 1/rate)',
          'Hz',
          min=1.0, max=1000.0),
    Param('state_timeout', 0.1, 'tip state older than this (by its header stamp) commands zero',
          's', min=0.0,
          max=5.0, min_exclusive=True),
    Param('hold_timeout', 5.0,
          'a goal whose tip state stays stale or invalid this long is aborted, and one '
          'whose driver is silent this long in all', 's', min=0.0, max=600.0, min_exclusive=True),
    Param('driver_timeout', 0.5,
          'driver status (10 Hz) or joint states older than this: the goal holds, '
          'the time counting towards hold_timeout', 's', min=0.0, max=5.0, min_exclusive=True),
    Param('success_tolerance', 0.001,
          'a point goal stopping at e_z <= 0 succeeds only with ||e|| within this '
          '(or the bound (14) if larger); a goal tolerance replaces it', 'm', min=0.0, max=0.05,
          min_exclusive=True),
    Param('settle_time', 0.25,
          'a goal succeeds only if its tip states were valid without a hold this long '
          'before the end', 's', min=0.0, max=5.0),
    Param('max_unexplained_jump', 0.003,
          'a tip estimate that moves this much (plus 5 of its position '
          'standard deviations) further than the insertion between two states aborts the goal',
          'm',
          min=0.0, max=0.05, min_exclusive=True),
    Param('tolerance', 0.0,
          'default stop tolerance on ||e|| of point goals; 0 = stop only at e_z <= 0', 'm',
          min=0.0, max=0.05),
    Param('max_insertion_depth', 0.15, 'insertion depth limit of any goal', 'm', min=0.0, max=0.5,
          min_exclusive=True),
    Param('require_registration', True,
          'refuse a goal (NOT_REGISTERED) unless a Registration of the tracker to needle_base '
          '(/tracker/registration) was taken after the previous goal ended: targets are in the '
          'initial tip frame (Sec. IX-B); false where no tracker registers (sim)'),
]

# law (19) sampled every dt = 1/rate is stable in the boundary layer only if
# (gain of u2 in sigma) * dt < 2, i.e. lambda2 dt / epsilon < 2 (the core's finding)
SAMPLED_LAYER_LIMIT = 2.0


def check_rules(v: dict) -> None:
    """Raise ConfigError naming the parameters when validated values ``v`` break a rule."""
    if not v['alpha'] < v['theta_max']:
        raise ConfigError(f"parameters 'alpha' = {v['alpha']!r} and 'theta_max' = "
                          f"{v['theta_max']!r}: law (21) needs alpha < theta_max [rad]")
    dt = 1.0 / v['rate']
    layer = v['lambda2'] * dt / v['epsilon']
    if v['law'] != 'sign' and not layer < SAMPLED_LAYER_LIMIT:
        raise ConfigError(f"parameters 'lambda2' = {v['lambda2']!r}, 'rate' = {v['rate']!r}, "
                          f"'epsilon' = {v['epsilon']!r}: the sampled boundary layer of law (19) "
                          f'needs lambda2 / rate / epsilon < {SAMPLED_LAYER_LIMIT:g}, got '
                          f'{layer:.3f}')
    tracking = v['lambda2'] / v['lambda1'] * v['u1_max'] * dt / v['epsilon']
    if not tracking < SAMPLED_LAYER_LIMIT:
        raise ConfigError(f"parameters 'lambda2' = {v['lambda2']!r}, 'lambda1' = "
                          f"{v['lambda1']!r}, 'u1_max' = {v['u1_max']!r}, 'rate' = {v['rate']!r}, "
                          f"'epsilon' = {v['epsilon']!r}: the sampled boundary layer of law (22) "
                          'needs (lambda2 / lambda1) u1_max / rate / epsilon < '
                          f'{SAMPLED_LAYER_LIMIT:g}, got {tracking:.3f}')


def bound_warning(lambda1: float, lambda2: float, k: float):
    """Why the bound (14) does not hold for these gains and curvature, or None."""
    ratio = lambda2 / lambda1
    if ratio <= k:
        return (f'lambda2/lambda1 = {ratio:.4g} rad/m <= k = {k:.4g} 1/m: '
                f'the error bound (14) does not hold')
    return None
