"""CPU scheduling of the graph's processes, as bring-up and the experiment graph apply it.

Nodes on the latency path get SCHED_FIFO (a rig PC also runs viewers and
recorders, which must not delay a command), processes that stand for hardware
(the sim plant's drives) a raised nice level; where the system refuses (no
CAP_SYS_NICE, an RLIMIT_RTPRIO of 0) the process keeps the policy it has and
the returned sentence says so, for the log.
"""

import os

#: SCHED_FIFO priority of the latency path: above the default threads, below the
#: kernel's own real-time threads (50 for threaded IRQs).
RT_PRIORITY = 20
#: Nice level of the processes that stand for hardware, and the fallback of the latency path.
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
    if spec.latency_path:
        why = realtime(pid)
        if not why:
            return f'{spec.package}: SCHED_FIFO priority {RT_PRIORITY}'
        fallback = renice(pid, RAISED_NICE)
        if not fallback:
            return f'{spec.package}: {why}; nice {RAISED_NICE} instead'
        return f'{spec.package}: {why}; {fallback}; default scheduling'
    if spec.stands_for_hardware:
        why = renice(pid, RAISED_NICE)
        return f'{spec.package}: ' + (
            why + '; default scheduling' if why else f'nice {RAISED_NICE}'
        )
    return f'{spec.package}: default scheduling'


def run_when_idle(pid: int):
    """Put every thread of ``pid`` (and those it starts later) on SCHED_IDLE.

    It then gets only CPU time nothing else wants.
    """
    for tid in threads(pid):
        os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))
