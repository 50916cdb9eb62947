"""
Fixtures for tests that run ROS nodes.

A fresh DDS domain per test, a test node, a trial graph.
"""
import itertools
import os
import threading
import time

from needle_bringup import description
from needle_experiments.background_node import BackgroundNode
from needle_experiments.experiment_config import Goal, load
from needle_experiments.graph import Graph, write_params
from needle_experiments.node_processes import wait_for
from needle_experiments.run_experiment import experiment_path, trial_overrides
from needle_experiments.trial_client import goal_message, TrialClient
import pytest
from sim_plant.can_server import free_port

_domains = itertools.count()
#: The target of Table I's trial 3 [m], in needle_base
TRIAL3 = (0.02, -0.02, 0.085)


def _domain_id():
    return 1 + (os.getpid() * 7 + next(_domains)) % 200


@pytest.fixture
def domain_id():
    """
    Return a ROS_DOMAIN_ID for this test alone.

    1..200; spread by PID across concurrent runs.
    """
    return _domain_id()


@pytest.fixture
def test_node(domain_id):
    """A spinning rclpy node (``.node``) on this test's domain."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    n = BackgroundNode('test_probe', domain_id)
    yield n
    n.close()


class Trial:
    """
    The graph of Table I (seed 11) with one point goal (trial 3's), recording to ``tmp/bag``.

    Its goal runs in a thread from the start (``go=False``: from :meth:`go`). ``overrides``:
    extra parameters per package (dotted keys); ``namespace``: the graph's; ``use_sim_time``:
    every node and the client on /clock (which the test publishes); ``record=False``: no
    recorder.
    """

    OPTIONS = ('target', 'namespace', 'use_sim_time', 'go', 'record')

    def __init__(self, tmp, domain_id, overrides, target=TRIAL3, namespace='/',
                 use_sim_time=False, go=True, record=True):
        exp = load(experiment_path('table1'))
        self.goal = Goal(target=tuple(target))
        port = free_port()
        values = trial_overrides(exp, self.goal, 11, port)
        for pkg, extra in overrides.items():
            values.setdefault(pkg, {}).update(extra)
        if use_sim_time:
            for spec in description.nodes('sim'):
                values.setdefault(spec.package, {})['use_sim_time'] = True
        self.params = write_params(tmp / 'params', values, namespace=namespace)
        self.domain_id, self.logs = domain_id, tmp / 'logs'
        self.graph = Graph(self.params, domain_id, self.logs, bag=tmp / 'bag' if record else None,
                           namespace=namespace)
        self.client = TrialClient(domain_id, namespace=namespace, use_sim_time=use_sim_time)
        self.codes = None
        try:
            self.client.wait_ready(60.0, alive=lambda: not self.graph.dead(),
                                   recorded=TrialClient.RECORDED if record else ())
        except BaseException:
            self.close()                    # no graph left behind
            raise
        self.depth0 = self.client.state.insertion_depth
        self.results = []
        self.ended = None                   # time.time() when the result came
        self.thread = threading.Thread(target=self._run, daemon=True)
        if go:
            self.go()

    def go(self):
        """Send the goal, in a thread of its own (once)."""
        self.thread.start()

    def _run(self):
        try:
            self.results.append(self.client.run(goal_message(self.goal), timeout=120.0))
        # a killed node leaves the client waiting until its timeout
        except Exception as exc:
            self.results.append(exc)
        self.ended = time.time()

    def wait_depth(self, depth, timeout=30.0):
        """
        Until the estimator reports ``depth`` [m] inserted since the start.

        A goal that ended before fails the wait at once, with its result (a refusal names why).
        """
        def inserted():
            if self.results:
                raise AssertionError(f'the goal ended before {depth * 1e3:.0f} mm of insertion: '
                                     f'{self.results[0]}')
            return (self.client.state is not None
                    and self.client.state.insertion_depth - self.depth0 > depth)
        wait_for(inserted, timeout, what=f'{depth * 1e3:.0f} mm of insertion')

    def result(self, timeout=130.0):
        """Return the goal's result; raise what the goal raised."""
        self.thread.join(timeout)
        assert self.results, f'no result within {timeout} s'
        if isinstance(self.results[0], Exception):
            raise self.results[0]
        return self.results[0]

    def close(self):
        """Stop the client and the graph (once); the graph's exit codes."""
        if self.codes is None:
            self.client.close()
            self.codes = self.graph.stop()
        return self.codes


@pytest.fixture
def table1_trial(tmp_path, domain_id):
    """
    Provide a factory that starts a :class:`Trial`.

    ``table1_trial(sim_plant={...}, needle_controller={...})``; ``folder`` (under tmp_path) and
    :attr:`Trial.OPTIONS` go to the :class:`Trial`. Whatever it started is stopped at teardown.
    """
    made = []

    def start(folder='', **overrides):
        options = {k: overrides.pop(k) for k in Trial.OPTIONS if k in overrides}
        made.append(Trial(tmp_path / folder, domain_id, overrides, **options))
        return made[-1]
    yield start
    for trial in made:
        trial.close()


@pytest.fixture(scope='module')
def module_trial():
    """
    Provide a factory for a :class:`Trial` that the tests of one module share.

    ``module_trial(tmp, **overrides)``, on a domain of its own; stopped after the module.
    """
    made = []

    def start(tmp, **overrides):
        made.append(Trial(tmp, _domain_id(), overrides))
        return made[-1]
    yield start
    for trial in made:
        trial.close()
