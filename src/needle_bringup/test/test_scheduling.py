"""Scheduling of the described nodes: real time on the latency path where allowed, else said."""

import os
import subprocess
import sys
import time

from needle_bringup import description, processes, scheduling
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


def test_the_estimator_and_controller_start_at_a_raised_nice_level_not_real_time(child):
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
    allowed = os.sched_setscheduler

    def refuse(tid, policy, param):
        if policy == os.SCHED_FIFO:
            raise PermissionError(1, 'Operation not permitted')
        allowed(tid, policy, param)

    monkeypatch.setattr(os, 'sched_setscheduler', refuse)
    monkeypatch.setattr(os, 'setpriority', lambda *args: None)
    line = scheduling.apply(description.node('robot_driver'), child)
    assert f'SCHED_FIFO {scheduling.MOTION_GUARD_RT_PRIORITY} refused' in line
    assert f'nice {scheduling.RAISED_NICE} instead' in line


def test_the_simulated_hardware_runs_above_the_latency_path_where_allowed(child):
    line = scheduling.apply(description.node('sim_plant'), child)
    if os.sched_getscheduler(child) == scheduling.HARDWARE_RT_POLICY:
        assert os.sched_getparam(child).sched_priority > scheduling.MOTION_GUARD_RT_PRIORITY
    else:
        assert 'refused' in line


def test_the_simulated_hardware_keeps_to_one_core_where_the_host_has_more(child):
    """Real drives and a real tracker have processors of their own: one core, not the graph's."""
    cores = sorted(os.sched_getaffinity(child))
    line = scheduling.apply(description.node('sim_plant'), child)
    if len(cores) < 2 or os.sched_getscheduler(child) != scheduling.HARDWARE_RT_POLICY:
        assert os.sched_getaffinity(child) == set(cores)
    else:
        assert os.sched_getaffinity(child) == {cores[-1]}
        assert line.endswith(f', core {cores[-1]} only')


@pytest.mark.parametrize('package', ['robot_driver', 'needle_tracker', 'needle_controller'])
def test_the_graph_s_own_nodes_may_run_on_every_core(package, child):
    cores = os.sched_getaffinity(child)
    scheduling.apply(description.node(package), child)
    scheduling.apply_ready(description.node(package), child)
    assert os.sched_getaffinity(child) == cores


def test_a_node_neither_on_the_latency_path_nor_hardware_keeps_the_default_policy(child):
    spec = description.NodeSpec('viewer', 'viewer_node', ('sim',), 'tip_state_valid')
    assert scheduling.apply(spec, child) == 'viewer: default scheduling'
    assert os.sched_getscheduler(child) == os.SCHED_OTHER


@pytest.mark.parametrize('package, priority', [
    ('needle_tracker', scheduling.DEVICE_READER_RT_PRIORITY),
    ('needle_estimator', scheduling.LATENCY_RT_PRIORITY),
    ('needle_controller', scheduling.LATENCY_RT_PRIORITY)])
def test_once_ready_the_rest_of_the_latency_path_runs_real_time_the_tracker_above_the_driver(
        package, priority, child):
    """The tracker reads frames above the nodes that wait for its samples and the driver."""
    line = scheduling.apply_ready(description.node(package), child)
    assert scheduling.LATENCY_RT_PRIORITY < scheduling.MOTION_GUARD_RT_PRIORITY \
        < scheduling.DEVICE_READER_RT_PRIORITY < scheduling.HARDWARE_RT_PRIORITY
    if os.sched_getscheduler(child) == os.SCHED_FIFO:
        assert os.sched_getparam(child).sched_priority == priority
        assert line == f'{package}: SCHED_FIFO priority {priority} (graph ready)'
    else:
        assert 'refused' in line and f'keeps nice {scheduling.RAISED_NICE}' in line


@pytest.mark.parametrize('package', ['robot_driver', 'sim_plant'])
def test_once_ready_the_driver_and_the_hardware_keep_their_priority(package, child):
    assert scheduling.apply_ready(description.node(package), child) == ''
    assert os.sched_getscheduler(child) == os.SCHED_OTHER


def test_a_process_is_scheduled_with_its_worker_processes():
    """The tracker node's link runs in a child process: it is on the path too."""
    parent = subprocess.Popen(['sh', '-c', 'sleep 30 & sleep 30 & wait'])
    try:
        deadline = time.monotonic() + 5
        while len(scheduling.processes(parent.pid)) < 3:
            assert time.monotonic() < deadline, scheduling.processes(parent.pid)
            time.sleep(0.01)
        tree = scheduling.processes(parent.pid)
        assert tree[0] == parent.pid and len(tree) == 3
        assert set(scheduling.threads(parent.pid)) >= set(tree)
    finally:
        parent.kill()
        parent.wait()


def test_run_when_idle_leaves_the_processes_started_before_as_they_were():
    """The benchmark idles itself, not the graph it started."""
    parent = subprocess.Popen(['sh', '-c', 'sleep 30 & wait'])
    try:
        deadline = time.monotonic() + 5
        while len(scheduling.processes(parent.pid)) < 2:
            assert time.monotonic() < deadline
            time.sleep(0.01)
        started = scheduling.processes(parent.pid)[1]
        scheduling.run_when_idle(parent.pid)
        assert os.sched_getscheduler(parent.pid) == os.SCHED_IDLE
        assert os.sched_getscheduler(started) == os.SCHED_OTHER
    finally:
        parent.kill()
        parent.wait()


@pytest.mark.parametrize('package, niceness', [('needle_estimator', scheduling.RAISED_NICE),
                                               ('viewer', 0)])
def test_a_node_started_by_an_idle_process_gets_the_policy_of_its_description(
        package, niceness, child):
    """Children inherit SCHED_IDLE from a benchmark that idles itself; apply() sets it back."""
    os.sched_setscheduler(child, os.SCHED_IDLE, os.sched_param(0))
    spec = description.node(package) if package != 'viewer' else \
        description.NodeSpec('viewer', 'viewer_node', ('sim',), 'tip_state_valid')
    line = scheduling.apply(spec, child)
    if 'refused' in line:
        pytest.skip(line)
    assert os.sched_getscheduler(child) == os.SCHED_OTHER
    assert os.getpriority(os.PRIO_PROCESS, child) == niceness


def _answers(proc, expected, timeout, failure):
    """Send ``proc`` a line: it must print ``expected`` within ``timeout`` s, else ``failure``."""
    try:
        out, _ = proc.communicate('\n', timeout=timeout)
    except subprocess.TimeoutExpired:
        pytest.fail(f'{failure} within {timeout} s')
    assert out == expected


def test_a_thread_that_spins_on_the_simulated_hardwares_core_leaves_the_others_a_turn():
    """
    Under the hardware's scheduling a spinner never keeps the threads beside it off for good.

    Two processes scheduled as the sim plant (one priority, one core): one spins, the other
    wakes from a sleep and must get the core (under SCHED_FIFO it never would).
    """
    spinner = subprocess.Popen([sys.executable, '-c', 'while True: pass'])
    waker = subprocess.Popen([sys.executable, '-c', 'import sys, time; sys.stdin.readline(); '
                              'time.sleep(0.2); print("ran", flush=True)'],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        lines = [scheduling.apply(description.node('sim_plant'), p.pid) for p in (waker, spinner)]
        if any('refused' in line or not line.endswith('only') for line in lines):
            pytest.skip(f'needs real time and two cores: {lines}')
        _answers(waker, 'ran\n', 5, 'the sleeper beside a spinner on its core did not run')
    finally:
        for p in (spinner, waker):
            p.kill()
            p.wait()


def test_linear_algebra_of_a_node_process_completes_at_sched_fifo_on_one_core():
    """
    A node process's BLAS never waits for worker threads that its scheduling keeps from running.

    numpy loaded first, then every thread at the hardware's SCHED_FIFO priority on one core,
    as a process that imports numpy before bring-up schedules it ends up; then a product
    large enough for OpenBLAS to split among its threads.
    """
    script = ('import sys, numpy; print("loaded", flush=True); sys.stdin.readline(); '
              'a = numpy.ones((256, 256)); a @ a; print("done", flush=True)')
    proc = subprocess.Popen([sys.executable, '-c', script], env=processes.ros_env(0),
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline() == 'loaded\n'
        refused = scheduling.realtime(proc.pid, scheduling.HARDWARE_RT_PRIORITY)
        pinned = scheduling.own_core(proc.pid)
        if refused or not pinned.endswith('only'):
            pytest.skip(f'needs SCHED_FIFO and two cores: {refused or pinned or "one core"}')
        _answers(proc, 'done\n', 20, 'a 256x256 product did not complete, SCHED_FIFO, one core')
    finally:
        proc.kill()
        proc.wait()


def test_the_census_of_a_process_names_the_thread_that_spins_and_not_those_that_sleep():
    script = ('import threading, time\n'
              'threading.Thread(target=time.sleep, args=(30,), daemon=True).start()\n'
              'print(threading.get_native_id(), flush=True)\n'
              'while True: pass\n')
    proc = subprocess.Popen([sys.executable, '-c', script], stdout=subprocess.PIPE, text=True)
    try:
        spinner = int(proc.stdout.readline())
        with open(f'/proc/{proc.pid}/task/{spinner}/comm') as f:
            name = f.read().strip()
        line = scheduling.census(proc.pid, interval=0.5)
    finally:
        proc.kill()
        proc.wait()
    assert line.startswith('2 threads (OTHER) on core(s) [')
    assert ', 1 running; CPU in 0.5 s: ' in line
    busy = line.split('CPU in 0.5 s: ')[1].split(', ')
    assert len(busy) == 1 and busy[0].startswith(f"{spinner} '{name}' 0.")
