"""Every node executable starts, declares its parameters, stops cleanly; bad parameters are named."""
import ast
import signal
import time
from pathlib import Path

import pytest

from needle_experiments.node_processes import REPO, NodeProcess

NODE_SUFFIX = '_node'


def console_scripts():
    """(package, executable) of every console script declared in src/*/setup.py."""
    out = []
    for setup in sorted((REPO / 'src').glob('*/setup.py')):
        tree = ast.parse(setup.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and ' = ' in node.value \
                    and ':' in node.value:
                out.append((setup.parent.name, node.value.split(' = ')[0].strip()))
    return out


NODES = [(p, e) for p, e in console_scripts() if e.endswith(NODE_SUFFIX)]


def test_every_package_has_a_node():
    pkgs = {p for p, _ in NODES}
    assert {'needle_controller', 'needle_estimator', 'robot_driver', 'sim_plant'} <= pkgs


@pytest.mark.parametrize('pkg, exe', console_scripts())
def test_colcon_installed_executable(pkg, exe):
    assert (REPO / 'ros2_ws' / 'install' / pkg / 'lib' / pkg / exe).is_file()


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
@pytest.mark.parametrize('pkg, exe', NODES)
def test_starts_and_stops_cleanly(pkg, exe, sig, domain_id, tmp_path):
    log = tmp_path / 'node.log'
    node = NodeProcess(pkg, exe, domain_id, log_path=log)
    time.sleep(2.0)
    assert node.alive(), log.read_text()
    assert node.stop(sig) == 0, log.read_text()


BAD = {
    'needle_controller': ('lambda1', -0.005),
    'needle_estimator': ('position_noise', -1e-3),
    'robot_driver': ('command_timeout', -0.1),
    'sim_plant': ('tracker.rate', -40.0),
}


@pytest.mark.parametrize('pkg, exe', NODES)
def test_invalid_parameter_is_refused_by_name(pkg, exe, domain_id, tmp_path):
    name, value = BAD[pkg]
    params = tmp_path / 'bad.yaml'
    params.write_text(f'{pkg}:\n  ros__parameters:\n    {name}: {value}\n')
    node = NodeProcess(pkg, exe, domain_id, params=params)
    code = node.proc.wait(30)
    out = node.output()
    assert code != 0
    assert name in out and str(value) in out, out
