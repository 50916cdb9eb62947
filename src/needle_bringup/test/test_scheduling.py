"""Scheduling of the described nodes: real time on the latency path where allowed, else said."""

import os
import subprocess

from needle_bringup import description, scheduling
import pytest


@pytest.fixture
def child():
    """Start a sleeping child process to schedule."""
    proc = subprocess.Popen(['sleep', '30'])
    yield proc.pid
    proc.kill()
    proc.wait()


def test_the_latency_path_is_the_tracker_the_driver_the_estimator_and_the_controller():
    assert {s.package for s in description.NODES if s.latency_path} == {
        'needle_tracker',
        'robot_driver',
        'needle_estimator',
        'needle_controller',
    }


def test_the_estimator_and_controller_get_a_raised_nice_level_not_real_time(child):
    """At SCHED_FIFO their CPU-bound start-up starves the kernel's SCHED_OTHER threads."""
    line = scheduling.apply(description.node('needle_estimator'), child)
    assert os.sched_getscheduler(child) == os.SCHED_OTHER
    if os.getpriority(os.PRIO_PROCESS, child) == scheduling.RAISED_NICE:
        assert line == f'needle_estimator: nice {scheduling.RAISED_NICE}'
    else:
        assert 'refused' in line


def test_the_driver_runs_real_time_where_allowed(child):
    """Its heartbeat keeps the drives enabled."""
    line = scheduling.apply(description.node('robot_driver'), child)
    if os.sched_getscheduler(child) == os.SCHED_FIFO:
        assert os.sched_getparam(child).sched_priority == scheduling.MOTION_GUARD_RT_PRIORITY
        assert line == f'robot_driver: SCHED_FIFO priority {scheduling.MOTION_GUARD_RT_PRIORITY}'
    else:
        assert 'refused' in line


def test_a_refused_real_time_policy_falls_back_to_a_raised_nice_level_and_says_so(
    child, monkeypatch
):
    def refuse(*args):
        raise PermissionError(1, 'Operation not permitted')

    monkeypatch.setattr(os, 'sched_setscheduler', refuse)
    monkeypatch.setattr(os, 'setpriority', lambda *args: None)
    line = scheduling.apply(description.node('robot_driver'), child)
    assert f'SCHED_FIFO {scheduling.MOTION_GUARD_RT_PRIORITY} refused' in line
    assert f'nice {scheduling.RAISED_NICE} instead' in line


def test_the_simulated_hardware_runs_above_the_latency_path_where_allowed(child):
    line = scheduling.apply(description.node('sim_plant'), child)
    if os.sched_getscheduler(child) == os.SCHED_FIFO:
        assert os.sched_getparam(child).sched_priority > scheduling.MOTION_GUARD_RT_PRIORITY
    else:
        assert 'refused' in line


def test_a_node_neither_on_the_latency_path_nor_hardware_keeps_the_default_policy(child):
    spec = description.NodeSpec('viewer', 'viewer_node', ('sim',), 'tip_state_valid')
    assert scheduling.apply(spec, child) == 'viewer: default scheduling'
    assert os.sched_getscheduler(child) == os.SCHED_OTHER
