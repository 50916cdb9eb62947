"""The installed profiles: complete, declared, and the rig's safety values in bounds."""

import copy
import importlib

from needle_bringup import profiles, rig_bounds
from needle_common import param_files
import pytest


def rig_driver():
    """Return the rig profile's merged driver parameters, as installed."""
    return profiles.load('rig', 'robot_driver')


def test_profiles_are_found_in_the_installed_share_not_the_checkout():
    assert 'install' in profiles.config_dir().parts or 'share' in profiles.config_dir().parts
    assert profiles.config_dir().parts[-3:] == ('share', 'needle_bringup', 'config')


def test_the_installed_rig_profile_keeps_every_safety_value_in_its_bounds():
    assert rig_bounds.violations(rig_driver()) == []


def test_the_rig_profile_notices_a_lost_drive_within_200_ms():
    p = rig_driver()
    for drive in rig_bounds.DRIVES:
        assert p[drive]['heartbeat_period'] * p['bus']['heartbeat_multiplier'] <= 0.2


@pytest.mark.parametrize(
    'path, value',
    [
        (('bus', 'heartbeat_multiplier'), 20.0),
        (('bus', 'heartbeat_multiplier'), 1.5),
        (('insertion', 'heartbeat_period'), 0.1),
        (('rotation', 'consumer_heartbeat_timeout'), 0.5),
        (('insertion', 'consumer_heartbeat_timeout'), 0.08),
        (('bus', 'interface'), 'remote'),
        (('bus', 'channel'), 'can1'),
        (('command_timeout',), 0.5),
    ],
    ids=lambda v: '.'.join(v) if isinstance(v, tuple) else repr(v),
)
def test_a_rig_value_out_of_bounds_is_named(path, value):
    p = copy.deepcopy(rig_driver())
    node = p
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    found = rig_bounds.violations(p)
    assert len(found) >= 1 and any(path[-1] in v for v in found), found


def test_the_rig_controller_requires_a_registration_and_the_sim_controller_does_not():
    assert profiles.load('rig', 'needle_controller')['require_registration'] is True
    assert profiles.load('sim', 'needle_controller')['require_registration'] is False


def test_the_sim_profile_is_outside_the_rig_bounds():
    assert rig_bounds.violations(profiles.load('sim', 'robot_driver'))


@pytest.mark.parametrize('profile', profiles.PROFILES)
@pytest.mark.parametrize(
    'package, names',
    [
        ('robot_driver', 'robot_driver.parameters'),
        ('needle_estimator', 'needle_estimator.parameters'),
        ('needle_controller', 'needle_controller.parameters'),
        ('sim_plant', 'sim_plant.parameters'),
        ('needle_visualization', 'needle_visualization.parameters'),
    ],
)
def test_every_profile_file_holds_only_declared_parameters(profile, package, names):
    module = importlib.import_module(names)
    declared = {p.name for p in getattr(module, 'SPEC')} | {
        p.name for p in getattr(module, 'NODE_SPEC', [])
    }
    try:
        files = profiles.params_files(profile, package)
    except LookupError:
        pytest.skip(f'{package} is not in the {profile} profile')
    problems = [
        q for path in files for q in param_files.file_problems(str(path), '/' + package, declared)
    ]
    assert problems == []
