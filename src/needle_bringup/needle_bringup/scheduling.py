"""CPU scheduling of the graph's processes, as bring-up and the experiment graph apply it.

Nodes on the latency path get SCHED_FIFO (a rig PC also runs viewers and
recorders, which must not delay a command); processes that stand for hardware
(the sim plant's drives and bus) get SCHED_FIFO above them, as real drives keep
their timing whatever the PC does (starved, they miss heartbeats and the graph
measures the simulator, not itself). Where the system refuses (no
CAP_SYS_NICE, an RLIMIT_RTPRIO of 0) the process gets nice -10 or keeps its
policy, and the returned sentence says so, for the log.
"""

import os

#: SCHED_FIFO priority of the latency path: above the default threads, below the
#: kernel's own real-time threads (50 for threaded IRQs).
RT_PRIORITY = 20
#: SCHED_FIFO priority of the node whose heartbeat keeps the drives enabled (the driver):
#: above the rest of the latency path, whose CPU-bound start-up (imports) at the same
#: FIFO priority would otherwise keep it off both cores past the drives' heartbeat timeout.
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


def realtime(pid: int, priority: int = RT_PRIORITY) -> str:
    """SCHED_FIFO at ``priority`` for every thread of ``pid``; '' or why not.

    Threads started later inherit the policy of the thread that starts them.
    """
    try:
        for tid in threads(pid):
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, FileNotFoundError, ProcessLookupError, OSError) as exc:
        return f'SCHED_FIFO {priority} refused ({exc.__class__.__name__}: {exc})'
    return ''


def apply(spec, pid: int) -> str:
    """Schedule the process ``pid`` of node ``spec`` (a description.NodeSpec); a log line."""
    if not (spec.latency_path or spec.stands_for_hardware):
        return f'{spec.package}: default scheduling'
    priority = (HARDWARE_RT_PRIORITY if spec.stands_for_hardware
                else MOTION_GUARD_RT_PRIORITY if spec.guards_motion else RT_PRIORITY)
    why = realtime(pid, priority)
    if not why:
        return f'{spec.package}: SCHED_FIFO priority {priority}'
    fallback = renice(pid, RAISED_NICE)
    if not fallback:
        return f'{spec.package}: {why}; nice {RAISED_NICE} instead'
    return f'{spec.package}: {why}; {fallback}; default scheduling'


def run_when_idle(pid: int):
    """Put every thread of ``pid`` (and those it starts later) on SCHED_IDLE.

    It then gets only CPU time nothing else wants.
    """
    for tid in threads(pid):
        os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))
