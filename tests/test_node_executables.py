"""Every node executable starts and stops cleanly, and exits 2 naming a bad parameter or file."""
import ast
import os
from pathlib import Path
import signal
import subprocess
import time

from needle_experiments.node_processes import NodeProcess, wait_for
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]   # the checkout (tests only)

NODE_SUFFIX = '_node'


def console_scripts():
    """(package, executable) of every console script declared in src/*/setup.py."""
    out = []
    for setup in sorted((REPO / 'src').glob('*/setup.py')):
        tree = ast.parse(setup.read_text())
        for node in ast.walk(tree):
            if (isinstance(node, ast.Constant) and isinstance(node.value, str)
                    and ' = ' in node.value and ':' in node.value):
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
def test_starts_and_stops_cleanly(pkg, exe, sig, domain_id, tmp_path, test_node):
    """
    Once its node is on the ROS graph, a signal ends the process with exit code 0.

    Its signal handlers are set from then on.
    """
    log = tmp_path / 'node.log'
    node = NodeProcess(pkg, exe, domain_id, log_path=log)
    wait_for(lambda: not node.alive() or set(test_node.node.get_node_names()) - {'test_probe'},
             30.0, what=f'{pkg}/{exe} on the ROS graph')
    time.sleep(1.0)
    assert node.alive(), log.read_text()
    assert node.stop(sig) == 0, log.read_text()


BAD = {
    'needle_controller': ('lambda1', -0.005),
    'needle_estimator': ('position_noise', -1e-3),
    'needle_tracker': ('poll_period', -0.002),
    'robot_driver': ('command_timeout', -0.1),
    'sim_plant': ('tracker.rate', -40.0),
    'needle_visualization': ('rate', -5.0),
}


@pytest.mark.parametrize('pkg, exe', NODES)
def test_invalid_parameter_is_refused_by_name(pkg, exe, domain_id, tmp_path):
    name, value = BAD[pkg]
    params = tmp_path / 'bad.yaml'
    params.write_text(f'{pkg}:\n  ros__parameters:\n    {name}: {value}\n')
    out = refused(NodeProcess(pkg, exe, domain_id, params=params))
    assert name in out and str(value) in out, out


def refused(node, timeout=30.0) -> str:
    """Return the output of a node process that must end by itself, with status 2, no traceback."""
    try:
        code = node.proc.wait(timeout)
    except subprocess.TimeoutExpired:
        node.kill()
        code = 'still running'
    out = node.output()
    assert code == 2, out
    assert 'Traceback' not in out, out
    return out


def nested(name: str, value) -> dict:
    """Nest ``value`` under the dotted ``name`` as the config files do: 'a.b' -> a: {b: v}."""
    head, _, rest = name.partition('.')
    return {head: nested(rest, value) if rest else value}


def write_params(path, pkg, name, value):
    path.write_text(yaml.safe_dump({pkg: {'ros__parameters': nested(name, value)}}))
    return path


#: A misspelled parameter of each node, and the name it should have been.
MISSPELLED = {
    'needle_controller': ('lamda1', 'lambda1'),
    'needle_estimator': ('positon_noise', 'position_noise'),
    'needle_tracker': ('pol_period', 'poll_period'),
    'robot_driver': ('bus.heartbeat_multiplyer', 'bus.heartbeat_multiplier'),
    'sim_plant': ('tracker.rte', 'tracker.rate'),
    'needle_visualization': ('path_spacng', 'path_spacing'),
}


@pytest.mark.parametrize('pkg, exe', NODES)
def test_misspelled_parameter_exits_2_naming_file_key_and_nearest_name(
        pkg, exe, domain_id, tmp_path):
    wrong, right = MISSPELLED[pkg]
    params = write_params(tmp_path / 'typo.yaml', pkg, wrong, 1.0)
    out = refused(NodeProcess(pkg, exe, domain_id, params=params))
    line = 3 + wrong.count('.')         # below the node name and ros__parameters, one per level
    assert f"{params}:{line}: unknown parameter '{wrong}'" in out, out
    assert f"did you mean '{right}'?" in out, out


@pytest.mark.parametrize('pkg, exe', NODES)
def test_yaml_syntax_error_exits_2_naming_file_and_line(pkg, exe, domain_id, tmp_path):
    params = tmp_path / 'syntax.yaml'
    params.write_text(f'{pkg}:\n  ros__parameters:\n    a: [1, 2\n    b: 3\n')
    out = refused(NodeProcess(pkg, exe, domain_id, params=params))
    assert f'{params}:4:6: not valid YAML' in out, out


@pytest.mark.parametrize('pkg, exe', NODES)
def test_wrong_node_name_exits_2_naming_it_and_the_node(pkg, exe, domain_id, tmp_path):
    wrong = pkg[:-1]
    params = write_params(tmp_path / 'other.yaml', wrong, MISSPELLED[pkg][1], 1.0)
    out = refused(NodeProcess(pkg, exe, domain_id, params=params))
    assert f"{params}: no section for node /{pkg}: sections found: '{wrong}' (line 1)" in out, out


@pytest.mark.parametrize('pkg, exe', NODES)
def test_empty_parameter_file_exits_2_naming_it(pkg, exe, domain_id, tmp_path):
    params = tmp_path / 'empty.yaml'
    params.write_text('# nothing\n')
    out = refused(NodeProcess(pkg, exe, domain_id, params=params))
    assert f'{params}: empty parameter file: no parameters for /{pkg}' in out, out


def test_empty_parameter_file_starts_on_defaults_when_allowed(domain_id, tmp_path):
    params = tmp_path / 'empty.yaml'
    params.write_text('')
    log = tmp_path / 'node.log'
    node = NodeProcess('needle_estimator', 'estimator_node', domain_id, params=params,
                       log_path=log, env=dict(os.environ, NEEDLE_ALLOW_EMPTY_PARAMS='1'))
    time.sleep(2.0)
    assert node.alive(), log.read_text()
    assert node.stop() == 0, log.read_text()


@pytest.mark.parametrize('pkg, exe', NODES)
def test_parameter_file_ros_refuses_exits_2_naming_it(pkg, exe, domain_id, tmp_path):
    params = tmp_path / 'mixed.yaml'
    write_params(params, pkg, MISSPELLED[pkg][1], [1, 'a'])  # ROS refuses mixed-type lists
    out = refused(NodeProcess(pkg, exe, domain_id, params=params))
    assert 'ROS refused the arguments' in out and f'--params-file {params}' in out, out


@pytest.mark.parametrize('pkg, exe', NODES)
def test_unknown_command_line_parameter_exits_2_naming_it(pkg, exe, domain_id):
    wrong, right = MISSPELLED[pkg]
    node = NodeProcess(pkg, exe, domain_id, args=['--ros-args', '-p', f'{wrong}:=1.0'])
    out = refused(node)
    assert f"-p {wrong}:=1.0: unknown parameter '{wrong}'" in out, out
    assert f"did you mean '{right}'?" in out, out
