"""
CPU scheduling of the graph's processes, as bring-up and the experiment graph apply it.

The driver gets SCHED_FIFO (a rig PC also runs viewers and recorders, which
must not delay its heartbeat or a command), the rest of the latency path a
raised nice level (see :func:`apply`); processes that stand for hardware
(the sim plant's drives and bus) get SCHED_FIFO above them, as real drives keep
their timing whatever the PC does (starved, they miss heartbeats and the graph
measures the simulator, not itself). Where the system refuses (no
CAP_SYS_NICE, an RLIMIT_RTPRIO of 0) the process gets nice -10 or keeps its
policy, and the returned sentence says so, for the log.
"""

import os

#: SCHED_FIFO priority of the node whose heartbeat keeps the drives enabled (the driver):
#: above the default threads, below the kernel's own real-time threads (50 for threaded IRQs).
MOTION_GUARD_RT_PRIORITY = 25
#: SCHED_FIFO priority of the processes that stand for hardware: above the latency path.
HARDWARE_RT_PRIORITY = 30
#: Nice level where SCHED_FIFO is refused.
RAISED_NICE = -10


def threads(pid: int):
    """Thread ids of ``pid``."""
    return [int(tid) for tid in os.listdir(f'/proc/{pid}/task')]


def renice(pid: int, niceness: int) -> str:
    """Set the nice level of every thread of ``pid``; '' or why not."""
    try:
        for tid in threads(pid):
            os.setpriority(os.PRIO_PROCESS, tid, niceness)
    except (PermissionError, FileNotFoundError, ProcessLookupError) as exc:
        return f'nice {niceness} refused ({exc.__class__.__name__})'
    return ''


def realtime(pid: int, priority: int) -> str:
    """
    SCHED_FIFO at ``priority`` for every thread of ``pid``; '' or why not.

    Threads started later inherit the policy of the thread that starts them.
    """
    try:
        for tid in threads(pid):
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, FileNotFoundError, ProcessLookupError, OSError) as exc:
        return f'SCHED_FIFO {priority} refused ({exc.__class__.__name__}: {exc})'
    return ''


def apply(spec, pid: int) -> str:
    """
    Schedule the process ``pid`` of node ``spec`` (a description.NodeSpec); a log line.

    The rest of the latency path (estimator, controller) gets the raised nice level, not
    SCHED_FIFO: their CPU-bound start-up (imports, about a second) at SCHED_FIFO keeps every
    SCHED_OTHER thread, the kernel's among them, off both cores; the simulated bus then
    stalled and the drives missed the master's heartbeat.
    """
    if not (spec.latency_path or spec.stands_for_hardware):
        return f'{spec.package}: default scheduling'
    if not (spec.stands_for_hardware or spec.guards_motion):
        why = renice(pid, RAISED_NICE)
        return f'{spec.package}: nice {RAISED_NICE}' if not why else \
            f'{spec.package}: {why}; default scheduling'
    priority = HARDWARE_RT_PRIORITY if spec.stands_for_hardware else MOTION_GUARD_RT_PRIORITY
    why = realtime(pid, priority)
    if not why:
        return f'{spec.package}: SCHED_FIFO priority {priority}'
    fallback = renice(pid, RAISED_NICE)
    if not fallback:
        return f'{spec.package}: {why}; nice {RAISED_NICE} instead'
    return f'{spec.package}: {why}; {fallback}; default scheduling'


def run_when_idle(pid: int):
    """
    Put every thread of ``pid`` (and those it starts later) on SCHED_IDLE.

    It then gets only CPU time nothing else wants.
    """
    for tid in threads(pid):
        os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))
