"""
Installed tools work from any directory: nothing is found through the checkout.

A node started from a scratch directory reads its installed profile and then
a user file named relative to that directory; an experiment run from there
writes its results to ./results there; the curvature calibration writes a
file the user names or the user configuration directory, never the installed
profiles.
"""

import os
import subprocess

from needle_bringup import profiles
from needle_experiments import calibrate_curvature
from needle_experiments.node_processes import command, ros_env, wait_for
import pytest
from rcl_interfaces.srv import GetParameters
import yaml


def test_a_node_started_elsewhere_merges_its_profile_then_the_user_file(
    tmp_path, test_node, domain_id
):
    (tmp_path / 'mine.yaml').write_text(
        yaml.safe_dump({'needle_controller': {'ros__parameters': {'lambda1': 0.004}}})
    )
    files = [
        *profiles.params_files('sim', 'needle_controller'),
        'mine.yaml',
    ]  # relative: the cwd's
    proc = subprocess.Popen(
        command('needle_controller', 'controller_node', files),
        cwd=tmp_path,
        env=ros_env(domain_id),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.STDOUT,
    )
    try:
        client = test_node.node.create_client(GetParameters, '/needle_controller/get_parameters')
        wait_for(lambda: client.service_is_ready(), 30, what='the controller parameter service')
        future = client.call_async(GetParameters.Request(names=['lambda1', 'law']))
        wait_for(future.done, 10, what='the parameter values')
        lambda1, law = future.result().values
        assert (lambda1.double_value, law.string_value) == (0.004, 'boundary_layer')
    finally:
        proc.terminate()
        proc.wait(10)


@pytest.mark.slow
def test_an_experiment_run_elsewhere_writes_its_results_to_that_directorys_results(
    tmp_path, domain_id
):
    exe = profiles.executable('needle_experiments', 'run_experiment')
    run = subprocess.run(
        [str(exe), 'table1', '--trials', '1', '--domain', str(domain_id)],
        cwd=tmp_path,
        env=ros_env(domain_id),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert len(list((tmp_path / 'results').glob('table1-*/trial_01/trial.yaml'))) == 1


def test_calibration_writes_to_the_user_config_dir_by_default(tmp_path, monkeypatch):
    monkeypatch.setenv(profiles.USER_CONFIG_ENV, str(tmp_path / 'cfg'))
    out = calibrate_curvature.default_output()
    calibrate_curvature.write_parameter(out, 'needle_estimator', 'curvature', 7.5, '1/m', 'test')
    assert out == tmp_path / 'cfg' / 'needle_estimator.yaml'
    assert profiles.file_params(out, 'needle_estimator') == {'curvature': 7.5}
    bevel = calibrate_curvature.default_output('needle_tracker')
    calibrate_curvature.write_parameter(bevel, 'needle_tracker', 'bevel_offset', -0.43, 'rad',
                                        'test')
    calibrate_curvature.write_parameter(bevel, 'needle_tracker', 'bevel_offset', 0.25, 'rad',
                                        'again')
    assert bevel == tmp_path / 'cfg' / 'needle_tracker.yaml'
    assert profiles.file_params(bevel, 'needle_tracker') == {'bevel_offset': 0.25}


def test_calibration_refuses_to_write_an_installed_profile_file():
    installed = profiles.params_files('sim', 'needle_estimator')[0]
    before = installed.read_text()
    with pytest.raises(ValueError, match='installed profile'):
        calibrate_curvature.write_parameter(installed, 'needle_estimator', 'curvature', 7.5, '1/m',
                                            'test')
    assert installed.read_text() == before


def test_the_user_config_dir_follows_xdg_config_home(tmp_path, monkeypatch):
    monkeypatch.delenv(profiles.USER_CONFIG_ENV, raising=False)
    monkeypatch.setenv('XDG_CONFIG_HOME', str(tmp_path))
    assert profiles.user_config_dir() == tmp_path / 'needle_steering'
    assert os.path.commonpath([profiles.user_config_dir(), profiles.config_dir()]) != str(
        profiles.config_dir()
    )
