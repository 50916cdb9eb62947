"""Scheduling of the described nodes: real time on the latency path where allowed, else said."""

import os
import subprocess

import pytest

from needle_bringup import description, scheduling


@pytest.fixture
def child():
    """Start a sleeping child process to schedule."""
    proc = subprocess.Popen(['sleep', '30'])
    yield proc.pid
    proc.kill()
    proc.wait()


def test_the_latency_path_is_the_driver_the_estimator_and_the_controller():
    assert {s.package for s in description.NODES if s.latency_path} == {
        'robot_driver',
        'needle_estimator',
        'needle_controller',
    }


def test_a_latency_path_node_gets_sched_fifo_or_the_log_says_why_not(child):
    line = scheduling.apply(description.node('needle_estimator'), child)
    if os.sched_getscheduler(child) == os.SCHED_FIFO:
        assert line == f'needle_estimator: SCHED_FIFO priority {scheduling.RT_PRIORITY}'
    else:
        assert 'refused' in line


def test_the_driver_runs_above_the_rest_of_the_latency_path_where_allowed(child):
    """Its heartbeat keeps the drives enabled: the others' CPU-bound start-up at the same FIFO
    priority must not keep it off the cores."""
    line = scheduling.apply(description.node('robot_driver'), child)
    if os.sched_getscheduler(child) == os.SCHED_FIFO:
        assert scheduling.RT_PRIORITY < os.sched_getparam(child).sched_priority \
            < scheduling.HARDWARE_RT_PRIORITY
    else:
        assert 'refused' in line


def test_a_refused_real_time_policy_falls_back_to_a_raised_nice_level_and_says_so(
    child, monkeypatch
):
    def refuse(*args):
        raise PermissionError(1, 'Operation not permitted')

    monkeypatch.setattr(os, 'sched_setscheduler', refuse)
    monkeypatch.setattr(os, 'setpriority', lambda *args: None)
    line = scheduling.apply(description.node('needle_estimator'), child)
    assert 'SCHED_FIFO 20 refused' in line and f'nice {scheduling.RAISED_NICE} instead' in line


def test_the_simulated_hardware_runs_above_the_latency_path_where_allowed(child):
    line = scheduling.apply(description.node('sim_plant'), child)
    if os.sched_getscheduler(child) == os.SCHED_FIFO:
        assert os.sched_getparam(child).sched_priority > scheduling.RT_PRIORITY
    else:
        assert 'refused' in line


def test_a_node_neither_on_the_latency_path_nor_hardware_keeps_the_default_policy(child):
    spec = description.NodeSpec('viewer', 'viewer_node', ('sim',), 'tip_state_valid')
    assert scheduling.apply(spec, child) == 'viewer: default scheduling'
    assert os.sched_getscheduler(child) == os.SCHED_OTHER
