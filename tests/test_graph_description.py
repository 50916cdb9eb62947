"""
Bring-up and the experiment graph start exactly the nodes of the one graph description.

The node processes and the readiness probe are replaced by recorders, so
these tests start nothing: they show which nodes, in which order, with which
parameter files each start path would start.
"""

import ast
from pathlib import Path

from needle_bringup import bringup, description, launch, processes, profiles
from needle_experiments import graph
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]  # the checkout (tests only)


class FakeProcess:
    """Records the start of a node instead of starting it; exits at once."""

    started = []
    #: package: (namespace, the parameters its files give it there)
    namespaced = {}

    def __init__(
        self, package, executable, domain_id, params=None, args=(), log_path=None, env=None,
        namespace='/',
    ):
        FakeProcess.started.append((package, executable, [str(p) for p in params or []]))
        FakeProcess.namespaced[package] = (namespace, [profiles.file_params(p, package, namespace)
                                                       for p in params or []])
        self.proc = type('P', (), {'pid': 0})()

    def alive(self):
        return False

    def stop(self):
        return 0


class FakeReadiness:
    """Every check holds at once; records which ones were asked for."""

    asked = []

    def __init__(self, domain_id, namespace='/'):
        pass

    def wait(self, name, params, timeout, alive):
        FakeReadiness.asked.append(name)

    def close(self):
        pass


@pytest.fixture
def fakes(monkeypatch):
    """Node starts and readiness checks recorded, not run."""
    FakeProcess.started, FakeProcess.namespaced, FakeReadiness.asked = [], {}, []
    monkeypatch.setattr(launch, 'NodeProcess', FakeProcess)
    monkeypatch.setattr(launch, 'Readiness', FakeReadiness)
    monkeypatch.setattr(launch, 'INHERIT', None)
    return FakeProcess.started


def described(profile):
    return [(s.package, s.executable) for s in description.nodes(profile)]


@pytest.mark.parametrize('profile', profiles.PROFILES)
def test_bringup_starts_exactly_the_described_nodes_in_order(fakes, profile):
    bringup.main([profile])
    assert [(p, e) for p, e, _ in fakes] == described(profile)


def test_the_experiment_graph_starts_exactly_the_described_sim_nodes_in_order(fakes, tmp_path):
    params = graph.write_params(tmp_path / 'params', {})
    graph.Graph(params, 1, tmp_path / 'logs').stop()
    assert [(p, e) for p, e, _ in fakes] == described('sim')


def test_write_params_writes_a_file_for_every_described_node_and_no_other(tmp_path):
    params = graph.write_params(tmp_path / 'params', {})
    assert sorted(p.stem for p in params.glob('*.yaml')) == sorted(p for p, _ in described('sim'))


@pytest.mark.parametrize('profile', profiles.PROFILES)
def test_every_readiness_check_of_the_description_is_waited_for(fakes, profile):
    bringup.main([profile])
    assert set(FakeReadiness.asked) == {s.ready_check(profile) for s in description.nodes(profile)}


def node_executables():
    """(package, executable) of every console script named *_node in src/*/setup.py."""
    out = []
    for setup in sorted((REPO / 'src').glob('*/setup.py')):
        for node in ast.walk(ast.parse(setup.read_text())):
            if (
                isinstance(node, ast.Constant)
                and isinstance(node.value, str)
                and ' = ' in node.value
            ):
                name = node.value.split(' = ')[0].strip()
                if name.endswith('_node'):
                    out.append((setup.parent.name, name))
    return out


def test_every_node_executable_of_the_packages_is_in_the_description():
    assert sorted(node_executables()) == sorted(
        (s.package, s.executable) for s in description.NODES
    )


def test_every_described_node_is_installed_where_ros2_run_looks():
    for spec in description.NODES:
        assert profiles.executable(spec.package, spec.executable).is_file(), spec


def test_bringup_gives_a_node_the_profile_then_the_user_overrides_in_that_order(fakes, tmp_path):
    user = tmp_path / 'mine.yaml'
    user.write_text(yaml.safe_dump({'needle_estimator': {'ros__parameters': {'curvature': 7.0}}}))
    bringup.main(['sim', str(user)])
    files = {p: f for p, _, f in fakes}
    base, sim = profiles.params_files('sim', 'needle_estimator')[0], None
    assert files['needle_estimator'] == [str(base), str(user)]
    sim = profiles.params_files('sim', 'robot_driver')
    assert files['robot_driver'] == [str(p) for p in sim]  # no section for it: not given
    assert [Path(p).parent.name for p in sim] == ['config', 'sim']  # shared base, then the profile


def test_bringup_in_a_namespace_gives_each_node_its_values_in_a_section_there(fakes, tmp_path):
    user = tmp_path / 'mine.yaml'
    user.write_text(yaml.safe_dump({'needle_estimator': {'ros__parameters': {'curvature': 7.0}}}))
    bringup.main(['sim', str(user), '--namespace', 'rig1'])
    assert [(p, e) for p, e, _ in fakes] == described('sim')
    for spec in description.nodes('sim'):
        namespace, given = FakeProcess.namespaced[spec.package]
        expected = profiles.load('sim', spec.package,
                                 [user] if spec.package == 'needle_estimator' else [])
        assert namespace == '/rig1' and given == [expected], spec.package
    assert FakeProcess.namespaced['needle_estimator'][1][0]['curvature'] == 7.0


def test_a_node_in_a_namespace_is_started_there_and_its_files_written_for_it(tmp_path):
    node = ('needle_estimator', 'estimator_node')
    assert processes.command(*node, ['a.yaml'], namespace='rig1')[-5:] == [
        '--ros-args', '--params-file', 'a.yaml', '-r', '__ns:=/rig1']
    assert '-r' not in processes.command(*node, ['a.yaml'])
    link = {'sim_plant': {'aurora.device': 'aurora'}, 'needle_tracker': {'device': 'aurora'}}
    root = graph.write_params(tmp_path / 'root', link)
    rig = graph.write_params(tmp_path / 'rig', link, namespace='/rig1')
    for spec in description.nodes('sim'):
        name = f'{spec.package}.yaml'
        assert profiles.file_params(rig / name, spec.package, '/rig1') == \
            profiles.file_params(root / name, spec.package) != {}
        assert profiles.file_params(rig / name, spec.package) == {}   # not for the root's node


def test_a_rig_override_that_leaves_the_safety_bounds_is_refused(fakes, tmp_path):
    user = tmp_path / 'slow.yaml'
    user.write_text(
        yaml.safe_dump(
            {'robot_driver': {'ros__parameters': {'bus': {'heartbeat_multiplier': 20.0}}}}
        )
    )
    assert bringup.main(['rig', str(user)]) == 2
    assert fakes == []


def test_a_node_never_ready_is_named_with_what_its_threads_did_and_stopped(tmp_path, domain_id):
    """A start that times out says which node, what it waited for, and its threads' state."""
    with pytest.raises(TimeoutError) as failed:
        launch.GraphProcesses('sim', domain_id,
                              lambda spec: profiles.params_files('sim', spec.package),
                              log=lambda spec: tmp_path / f'{spec.package}.log',
                              only=['needle_estimator'], ready_timeout=3.0)
    text = str(failed.value)
    assert text.startswith('needle_estimator: not ready after 3 s: waiting for a ')
    census = text.split('needle_estimator (pid ')[1]
    pid = int(census.split(')')[0])
    assert ' threads (OTHER) on core(s) [' in census and ' running; CPU in 0.5 s: ' in census
    assert not Path(f'/proc/{pid}').exists()       # stopped and reaped: no half graph
