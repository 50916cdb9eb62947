"""
CPU scheduling of the graph's processes, as bring-up and the experiment graph apply it.

The driver gets SCHED_FIFO (a rig PC also runs viewers and recorders, which
must not delay its heartbeat or a command), the rest of the latency path a
raised nice level while it starts and SCHED_FIFO below the driver once the
graph is ready, but the tracker above the driver (see :func:`apply` and
:func:`apply_ready`); processes that stand for hardware
(the sim plant's drives, bus and Aurora) get SCHED_RR above them and one
core, as real hardware keeps its timing whatever the PC does, on processors of
its own (starved, it misses heartbeats and the graph measures the simulator,
not itself). Where the system refuses (no
CAP_SYS_NICE, an RLIMIT_RTPRIO of 0) the process gets nice -10 or keeps its
policy, and the returned sentence says so, for the log.
"""

import os
import time

#: SCHED_FIFO priority of the node whose heartbeat keeps the drives enabled (the driver):
#: above the default threads, below the kernel's own real-time threads (50 for threaded IRQs).
MOTION_GUARD_RT_PRIORITY = 25
#: Real-time priority of the processes that stand for hardware: above the latency path.
HARDWARE_RT_PRIORITY = 30
#: Their policy. Every thread of such a process is at that priority on one core
#: (:func:`own_core`), where under SCHED_FIFO a thread that spins keeps every sibling off the
#: core for good (the process falls silent); SCHED_RR gives each of them a turn once the
#: spinner's time slice (``sched_rr_timeslice_ms``, 100 ms) is over.
HARDWARE_RT_POLICY = os.SCHED_RR
#: SCHED_FIFO priority of the rest of the latency path (tracker, estimator, controller) once
#: the graph is ready: below the driver, so that none of them can delay its heartbeat.
LATENCY_RT_PRIORITY = 20
#: SCHED_FIFO priority of the tracker once the graph is ready: above the estimator and the
#: controller, which wait for its samples (threads of one SCHED_FIFO priority never preempt
#: each other: a frame read would wait behind a filter update), and above the driver, whose
#: master cycles would otherwise hold a frame between its reply and its sample (the driver's
#: threads run 0.1-0.3 ms at a time). The tracker's work is bounded (a poll every few ms, a
#: frame's decode and publishes at 40 Hz), which a heartbeat of 50 ms period does not feel; a
#: tracker that spun would starve the driver on its core, and the drives, missing the
#: heartbeat, stop. Below the hardware's, as it answers the tracker's polls.
DEVICE_READER_RT_PRIORITY = 26
#: Nice level where SCHED_FIFO is refused.
RAISED_NICE = -10


def processes(pid: int):
    """``pid`` and its descendants (a node's worker processes among them)."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        for tid in os.listdir(f'/proc/{p}/task'):
            with open(f'/proc/{p}/task/{tid}/children') as f:
                todo.extend(int(c) for c in f.read().split())
    return out


def threads(pid: int, descendants: bool = True):
    """Thread ids of ``pid`` and (with ``descendants``) of the processes it started."""
    return [int(tid) for p in (processes(pid) if descendants else [pid])
            for tid in os.listdir(f'/proc/{p}/task')]


def renice(pid: int, niceness: int) -> str:
    """
    SCHED_OTHER at nice ``niceness`` for every thread of ``pid``; '' or why not.

    The policy is set as well: a process inherits its parent's (a benchmark that
    idles itself at SCHED_IDLE would otherwise pass that on to the graph it starts).
    """
    try:
        for tid in threads(pid):
            os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
            os.setpriority(os.PRIO_PROCESS, tid, niceness)
    except (PermissionError, FileNotFoundError, ProcessLookupError) as exc:
        return f'nice {niceness} refused ({exc.__class__.__name__})'
    return ''


def realtime(pid: int, priority: int, policy: int = os.SCHED_FIFO) -> str:
    """
    Real-time ``policy`` at ``priority`` for every thread of ``pid``; '' or why not.

    Threads started later inherit the policy of the thread that starts them.
    """
    try:
        for tid in threads(pid):
            os.sched_setscheduler(tid, policy, os.sched_param(priority))
    except (PermissionError, FileNotFoundError, ProcessLookupError, OSError) as exc:
        return (f'SCHED_{_POLICIES[policy]} {priority} refused '
                f'({exc.__class__.__name__}: {exc})')
    return ''


def own_core(pid: int) -> str:
    """
    Keep every thread of ``pid`` on one core, the last the process may use; what, or ''.

    For the processes that stand for hardware: real drives and a real tracker compute on
    processors of their own, so their simulation takes at most one core from the graph.
    Nothing where the process may use one core only.
    """
    cores = sorted(os.sched_getaffinity(pid))
    if len(cores) < 2:
        return ''
    try:
        for tid in threads(pid):
            os.sched_setaffinity(tid, {cores[-1]})
    except (PermissionError, FileNotFoundError, ProcessLookupError, OSError) as exc:
        return f'core {cores[-1]} refused ({exc.__class__.__name__})'
    return f'core {cores[-1]} only'


def apply(spec, pid: int) -> str:
    """
    Schedule the process ``pid`` of node ``spec`` (a description.NodeSpec); a log line.

    The rest of the latency path (tracker, estimator, controller) starts at the raised nice
    level, not SCHED_FIFO: their CPU-bound start-up (imports, about a second) at SCHED_FIFO
    keeps every SCHED_OTHER thread, the kernel's among them, off both cores; the simulated bus
    then stalls and the drives miss the master's heartbeat. :func:`apply_ready` raises them
    once the graph is ready.
    """
    if not (spec.latency_path or spec.stands_for_hardware):
        why = renice(pid, 0)
        return f'{spec.package}: default scheduling' + (f' ({why})' if why else '')
    if not (spec.stands_for_hardware or spec.guards_motion):
        why = renice(pid, RAISED_NICE)
        return f'{spec.package}: nice {RAISED_NICE}' if not why else \
            f'{spec.package}: {why}; default scheduling'
    priority, policy = ((HARDWARE_RT_PRIORITY, HARDWARE_RT_POLICY) if spec.stands_for_hardware
                        else (MOTION_GUARD_RT_PRIORITY, os.SCHED_FIFO))
    why = realtime(pid, priority, policy)
    if not why:
        core = own_core(pid) if spec.stands_for_hardware else ''
        return (f'{spec.package}: SCHED_{_POLICIES[policy]} priority {priority}'
                + (f', {core}' if core else ''))
    fallback = renice(pid, RAISED_NICE)
    if not fallback:
        return f'{spec.package}: {why}; nice {RAISED_NICE} instead'
    return f'{spec.package}: {why}; {fallback}; default scheduling'


def apply_ready(spec, pid: int) -> str:
    """
    Raise the rest of the latency path to SCHED_FIFO once the graph is ready; a log line or ''.

    Ready, these nodes only react to samples (a few per cent of a core each), so real
    time no longer starves the rest, and a viewer or recorder cannot delay a sample on
    its way to the drives. Where the system refuses, they keep the nice level of
    :func:`apply`, and the line says so.
    """
    if not spec.latency_path or spec.stands_for_hardware or spec.guards_motion:
        return ''
    priority = DEVICE_READER_RT_PRIORITY if spec.reads_device else LATENCY_RT_PRIORITY
    why = realtime(pid, priority)
    if why:
        return f'{spec.package}: {why}; keeps nice {RAISED_NICE}'
    return f'{spec.package}: SCHED_FIFO priority {priority} (graph ready)'


_POLICIES = {os.SCHED_OTHER: 'OTHER', os.SCHED_FIFO: 'FIFO', os.SCHED_RR: 'RR',
             os.SCHED_BATCH: 'BATCH', os.SCHED_IDLE: 'IDLE'}


def _thread_stats(pid: int) -> dict:
    """Map each live thread id to (state, CPU ticks, core, policy name, RT priority, name)."""
    out = {}
    try:
        tasks = [f'/proc/{p}/task/{t}' for p in processes(pid)
                 for t in os.listdir(f'/proc/{p}/task')]
    except (FileNotFoundError, ProcessLookupError):
        return out                  # the process ended meanwhile
    for task in tasks:
        try:
            with open(f'{task}/stat') as f:
                stat = f.read()
        except (FileNotFoundError, ProcessLookupError):
            continue
        name, fields = stat.split('(', 1)[1].rsplit(')', 1)
        fields = fields.split()
        # fields[0] is stat field 3 (state); utime 14, stime 15, processor 39, rt_priority 40,
        # policy 41 (proc(5)); the name is the thread's (DDS and BLAS threads name theirs)
        out[int(task.rsplit('/', 1)[1])] = (
            fields[0], int(fields[11]) + int(fields[12]), int(fields[36]),
            _POLICIES.get(int(fields[38]), fields[38]), int(fields[37]), name)
    return out


def census(pid: int, interval: float = 0.5) -> str:
    """
    Say what the threads of ``pid`` and its descendants do: one line for a hung node.

    Their policies and cores, how many are running (R), and those that used CPU over
    ``interval`` s, with their names: a thread that spins shows with about ``interval`` s.
    """
    tick = os.sysconf('SC_CLK_TCK')
    before = _thread_stats(pid)
    time.sleep(interval)
    after = _thread_stats(pid)
    kinds = sorted({f'{policy} {prio}' if prio else policy for _, _, _, policy, prio, _ in
                    after.values()})
    cores = sorted({core for _, _, core, *_ in after.values()})
    running = sum(1 for state, *_ in after.values() if state == 'R')
    busy = [f"{tid} '{after[tid][5]}' {(after[tid][1] - before[tid][1]) / tick:.2f} s on core "
            f'{after[tid][2]}'
            for tid in after if tid in before and after[tid][1] - before[tid][1] > 0]
    return (f'{len(after)} threads ({", ".join(kinds)}) on core(s) {cores}, {running} running;'
            f' CPU in {interval:g} s: ' + (', '.join(busy) or 'none'))


def run_when_idle(pid: int):
    """
    Put every thread of ``pid`` (and those it starts later) on SCHED_IDLE.

    It then gets only CPU time nothing else wants. The processes it started
    before keep their scheduling.
    """
    for tid in threads(pid, descendants=False):
        os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))
