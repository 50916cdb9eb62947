"""
latency_benchmark: tracker sample -> velocity frame on the CAN bus, and the graph's CPU.

    latency_benchmark [--trials 1 2 ... 9] [--settle 2.0] [--load N] [--domain N]

Runs Table I insertions against the sim plant (no recorder), a fresh graph
for each, and follows each tracker sample along the event path of
docs/architecture.md: its publication (the DDS source timestamp), the tip
state the estimator publishes after fusing it (the state whose header stamp minus
measurement_age is the sample's stamp), the command the controller publishes
on that state, and the first RPDO1 frame (CiA 301: 0x200 + node id) on the CAN bus
after that command, with the time the sim plant's bus took it, from the plant's
CAN trace (``can.trace``, read back after the insertion: no listener on the bus
adds work while the path runs). ``--load N`` runs N CPU hogs (busy loops at
normal priority, as viewers and recorders on a rig PC) beside the graph for the
whole run. Prints, per insertion and worst over all, the delay from the goal's
first moving command to its RPDO1 frame on the bus; p50, p99 and max per hop over all
insertions (and writes every sample's figures to latency.csv), the CPU time of
every node process and of the benchmark's own process over the insertions, as
a share of one core (a node's with its child processes: the tracker's link),
the CAN frame rate, and the tracker node's delay from reading a reply to
publishing its sample (p50 and p99 of its last diagnostics, and the p99 of its
part up to the report's arrival from the link process); last, the figures
against the targets (p99 <= 5 ms, graph under 50 % of one core,
tracker delay p99 <= 1 ms).
"""
import argparse
import math
import os
from pathlib import Path
import subprocess
import sys
import threading
import time

import can
from diagnostic_msgs.msg import DiagnosticArray
from needle_bringup.scheduling import run_when_idle
from needle_common import topics
from needle_common.conversions import stamp_to_sec
from needle_common.qos import sensor_log
from needle_steering_msgs.msg import NeedleCommand, TipState, TrackerSample
import numpy as np
import rclpy
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from robot_driver import cob_id
from sim_plant.can_server import free_port
import yaml

from .experiment_config import load
from .graph import Graph, write_params
from .run_experiment import experiment_path, trial_overrides
from .trial_client import goal_message, TrialClient

#: The benchmark's own threads (probe, trial client) run only on CPU time nothing else wants
#: (SCHED_IDLE): they timestamp nothing themselves (DDS source times, the CAN trace), so their
#: delays cost no accuracy, and they must not take the CPU from the path they measure. Deep
#: queues keep every message: reliable where the publishers are, best effort for the
#: tracker's samples (a reliable reader would not match them).
PROBE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                       reliability=ReliabilityPolicy.RELIABLE)
SAMPLE_QOS = sensor_log(1000)
CLK_TCK = os.sysconf('SC_CLK_TCK')
#: A rig's graph runs long before an insertion; this one starts for each. Its start-up work
#: (DDS discovery, the driver's configuration, the nodes' first full garbage collections)
#: goes on after the graph is ready and stalls single chains of an insertion that begins at
#: once, so the insertion waits this long [s].
SETTLE = 2.0
TARGET_P99_MS, TARGET_CPU, TARGET_FIRST_MS, TARGET_TRACKER_MS = 5.0, 0.5, 20.0, 1.0  # targets


class Probe:
    """
    Takes every sample, state and command with its DDS source timestamp, without an executor.

    The messages wait, serialized, in the subscriptions' queues (depth 1000) and a thread takes
    them all every ``TAKE_PERIOD``: the probe wakes ten times a second, not once per message (a
    probe spun by an executor raises the p99 it measures), and decodes them after the
    insertion.
    """

    TOPICS = {'samples': (TrackerSample, topics.TRACKER_SAMPLE, SAMPLE_QOS),
              'states': (TipState, topics.TIP_STATE, PROBE_QOS),
              'commands': (NeedleCommand, topics.NEEDLE_COMMAND, PROBE_QOS),
              'diagnostics': (DiagnosticArray, topics.DIAGNOSTICS, PROBE_QOS)}
    TAKE_PERIOD = 0.1   # [s]

    def __init__(self, domain_id):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('latency_probe', context=self.context,
                                      start_parameter_services=False)
        self._subs = {name: self.node.create_subscription(msg_type, topic, lambda _msg: None,
                                                          qos, raw=True)
                      for name, (msg_type, topic, qos) in self.TOPICS.items()}
        self._taken = {name: [] for name in self.TOPICS}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._take_loop, daemon=True)
        self._thread.start()

    def _take_all(self):
        for name, sub in self._subs.items():
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
                    self._taken[name].append((taken[1]['source_timestamp'] * 1e-9, taken[0]))

    def _take_loop(self):
        while not self._stop.wait(self.TAKE_PERIOD):
            self._take_all()

    def close(self):
        """Stop taking (after the queues' last messages) and leave the domain."""
        self._stop.set()
        self._thread.join()
        self._take_all()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def publishers(self, name) -> int:
        """Return how many publishers the subscription of :attr:`TOPICS` ``name`` matched."""
        return self._subs[name].get_publisher_count()

    def decoded(self, name):
        """(source time, message) of topic ``name`` of :attr:`TOPICS`."""
        return [(t, deserialize_message(raw, self.TOPICS[name][0]))
                for t, raw in self._taken[name]]

    def records(self):
        """Return (samples, states, commands) as :func:`chains` takes them, decoded."""
        return ([(t, stamp_to_sec(m.header.stamp)) for t, m in self.decoded('samples')],
                [(t, stamp_to_sec(m.header.stamp) - m.measurement_age)
                 for t, m in self.decoded('states')],
                [(t, m.u1, m.u2) for t, m in self.decoded('commands')])

    def tracker_delays(self):
        """
        Return the tracker node's last (p50, p99, link p99) [s].

        From reading a reply to publishing its sample; link: to the report's arrival in the
        node (the link process's decode and report, the pipe).
        """
        for _, msg in reversed(self.decoded('diagnostics')):
            for status in msg.status:
                values = {kv.key: kv.value for kv in status.values}
                if status.name.startswith('needle_tracker') and 'publish_delay_p99' in values:
                    return tuple(float(values.get(k, 'nan')) for k in (
                        'publish_delay_p50', 'publish_delay_p99', 'link_delay_p99'))
        return math.nan, math.nan, math.nan


def traced_frames(path, node_ids, start, end):
    """
    Return (times of the drives' RPDO1 frames, number of all frames) in the CAN trace.

    From ``start`` to ``end``.
    """
    frames = [(m.timestamp, m.arbitration_id) for m in can.LogReader(path)
              if start <= m.timestamp <= end]
    rpdo1 = {cob_id.rpdo(1, n) for n in node_ids}
    return [t for t, frame_id in frames if frame_id in rpdo1], len(frames)


def chains(samples, states, commands, frames):
    """
    Return the publication times of the samples followed, and their latencies [s].

    Per sample: state - sample, command - state, frame - command, frame - sample.

    Only commands that differ from the one before are followed to the bus:
    the master writes the RPDO only when the target velocity changes.
    """
    states = sorted(states)
    commands = sorted(commands)
    changed = np.array([c[0] for prev, c in zip([(0, None, None)] + commands, commands)
                        if c[1:] != prev[1:]])
    commands, frames = np.array([c[0] for c in commands]), np.sort(frames)
    out, followed = [], []
    for published, stamp in samples:
        state = next((t for t, fused in states if t >= published
                      and abs(fused - stamp) < 1e-6), None)
        if state is None:
            continue      # rejected, dropped or not visible: no state was caused by it
        i = np.searchsorted(commands, state)
        if i == len(commands) or commands[i] - state > 0.05:
            continue      # not steering
        if commands[i] not in changed:
            continue      # the same velocity again: no new frame
        j = np.searchsorted(frames, commands[i])
        if j < len(frames):
            out.append((state - published, commands[i] - state, frames[j] - commands[i],
                        frames[j] - published))
            followed.append(published)
    return np.array(followed), np.array(out).reshape(-1, 4)


def first_command_delay(commands, frames, start, end):
    """
    Return the seconds from the first moving command to the next RPDO1 frame.

    The command is the first moving one published in [start, end] (NaN when there is none).
    """
    moving = sorted(t for t, u1, u2 in commands if start <= t <= end and (u1 != 0.0 or u2 != 0.0))
    later = np.sort(frames)[np.searchsorted(np.sort(frames), moving[0]):] if moving else []
    return float(later[0] - moving[0]) if len(later) else float('nan')


#: A CPU hog: a busy loop that ends by itself after the given seconds, should the benchmark die.
HOG = ('import sys, time\nend = time.monotonic() + float(sys.argv[1])\n'
       'while time.monotonic() < end:\n    pass\n')


class Load:
    """``n`` CPU-hog processes, each ending after ``limit`` s at the latest, or at :meth:`stop`."""

    def __init__(self, n: int, limit: float):
        self.procs = [subprocess.Popen([sys.executable, '-c', HOG, str(limit)]) for _ in range(n)]

    def stop(self):
        """End every hog."""
        for proc in self.procs:
            proc.kill()
            proc.wait()


def cpu_seconds(pid):
    """CPU time [s] of process ``pid`` and of its living children (the tracker's link process)."""
    total = 0.0
    for stat in Path('/proc').glob('[0-9]*/stat'):
        try:
            pid_field, rest = stat.read_text().split(' (', 1)
        except OSError:
            continue                    # ended meanwhile
        fields = rest.rsplit(')', 1)[1].split()
        if int(pid_field) == pid or int(fields[1]) == pid:
            total += (int(fields[11]) + int(fields[12])) / CLK_TCK     # utime + stime
    return total


def host_speed_ms() -> float:
    """
    Time of a fixed pure-Python loop [ms].

    This shared host's speed varies (about 80 ms on a quiet one, twice that when it is busy), and
    every figure here scales with it.
    """
    start = time.perf_counter()
    total = 0
    for i in range(3_000_000):
        total += i
    return (time.perf_counter() - start) * 1e3


def insertion(exp, trial, domain_id, out, settle):
    """
    Run one Table I insertion to target ``trial`` with the probe; return its figures.

    The insertion starts ``settle`` s after the graph is ready.
    """
    goal = exp.goals[trial - 1]
    port = free_port()
    overrides = trial_overrides(exp, goal, exp.seed, port)
    trace = out / 'can.log'
    overrides['sim_plant']['can.trace'] = str(trace)
    params = write_params(out / 'params', overrides)
    graph = Graph(params, domain_id, out / 'logs')
    client = TrialClient(domain_id)
    probe = Probe(domain_id)
    run_when_idle(os.getpid())
    try:
        client.wait_ready(60.0, alive=lambda: not graph.dead())
        time.sleep(settle)
        cpu0 = {n: cpu_seconds(p.proc.pid) for n, p in graph.procs.items()}
        own0, t0, start = sum(os.times()[:2]), time.monotonic(), time.time()
        result = client.run(goal_message(goal))
        wall, end = time.monotonic() - t0, time.time()
        cpu = {n: (cpu_seconds(p.proc.pid) - cpu0[n]) / wall for n, p in graph.procs.items()}
        cpu['benchmark (probe, client)'] = (sum(os.times()[:2]) - own0) / wall
    finally:
        probe.close()
        client.close()
        graph.stop()       # the sim plant closes its trace
    plant = yaml.safe_load((params / 'sim_plant.yaml').read_text())['sim_plant']['ros__parameters']
    frames, n_frames = traced_frames(trace,
                                     (plant['insertion']['node_id'], plant['rotation']['node_id']),
                                     start, end)
    frame_rate = n_frames / wall
    samples, states, commands = probe.records()
    tracker = probe.tracker_delays()
    published, lat = chains(samples, states, commands, frames)
    first = first_command_delay(commands, frames, start, end)
    print(f'insertion to Table I target {trial}: {wall:.1f} s, {result.reason}; '
          f'first command -> CAN '
          f'{first * 1e3:.2f} ms; {len(samples)} samples, '
          f'{len(lat)} followed to the CAN bus (p99 {np.percentile(lat[:, 3], 99) * 1e3:.2f} ms); '
          f'CAN {frame_rate:.0f} frames/s; benchmark CPU '
          f'{cpu["benchmark (probe, client)"] * 100:.0f} %; tracker reply -> sample p50 '
          f'{tracker[0] * 1e3:.3f} ms, p99 {tracker[1] * 1e3:.3f} ms (link process -> node p99 '
          f'{tracker[2] * 1e3:.3f} ms)', flush=True)
    return published, lat * 1e3, cpu, wall, first * 1e3, np.array(tracker) * 1e3


def main(argv=None):
    ap = argparse.ArgumentParser(prog='latency_benchmark', description=__doc__.split('\n\n')[0])
    ap.add_argument('--trials', type=int, nargs='+', default=list(range(1, 10)),
                    help='Table I trials (targets) to insert to, a fresh graph each (default: all '
                         'nine, about 3 minutes; a p99 over fewer samples moves more between '
                         'runs)')
    ap.add_argument('--domain', type=int,
                    default=int(os.environ.get('ROS_DOMAIN_ID', '0') or 0) or 43)
    ap.add_argument('--out', type=Path, default=Path('/tmp/latency_benchmark'))
    ap.add_argument('--settle', type=float, default=SETTLE,
                    help='seconds from the graph being ready to the insertion (default '
                         '%(default)s)')
    ap.add_argument('--load', type=int, default=0, metavar='N',
                    help='CPU hogs beside the graph, busy loops at normal priority (default 0)')
    ap.add_argument('--load-limit', type=float, default=900.0,
                    help='seconds after which a hog ends by itself (default %(default)s)')
    args = ap.parse_args(argv)
    exp = load(experiment_path('table1'))
    speed = [host_speed_ms()]
    hogs = Load(args.load, args.load_limit)
    try:
        runs = [insertion(exp, trial, args.domain, args.out / f'trial_{trial}', args.settle)
                for trial in args.trials]
    finally:
        hogs.stop()
    speed.append(host_speed_ms())
    lat = np.vstack([r[1] for r in runs])
    walls = np.array([r[3] for r in runs])
    header = ('trial,sample_published_s,sample_to_state_ms,state_to_command_ms,'
              'command_to_frame_ms,sample_to_frame_ms')
    rows = [np.column_stack([np.full(len(r[0]), t), r[0], r[1]])
            for t, r in zip(args.trials, runs)]
    np.savetxt(args.out / 'latency.csv', np.vstack(rows), delimiter=',', header=header,
               comments='', fmt='%.6f')
    print(f'{len(runs)} insertions, {walls.sum():.1f} s, {len(lat)} samples followed (all in '
          f'{args.out}/latency.csv); host speed: reference loop {speed[0]:.0f} ms before, '
          f'{speed[1]:.0f} ms after (quiet host: about 80); load: {args.load} CPU hog(s)')
    firsts = [r[4] for r in runs]
    worst = max(firsts, key=lambda v: math.inf if math.isnan(v) else v)
    print(f"  goal's first command -> CAN frame: worst {worst:.2f} ms over {len(runs)} "
          f'insertions '
          f'({", ".join(f"{v:.1f}" for v in firsts)} ms)')
    for name, col in (('sample -> tip state', 0), ('tip state -> command', 1),
                      ('command -> CAN frame', 2),
                      ('sample -> CAN frame', 3)):
        v = lat[:, col]
        print(f'  {name:22s} p50 {np.percentile(v, 50):6.2f} ms   p99 {np.percentile(v, 99):6.2f} '
              f'ms   max {v.max():6.2f} ms')
    cpu = {n: sum(r[2][n] * r[3] for r in runs) / walls.sum() for n in runs[0][2]}
    for name, share in cpu.items():
        print(f'  CPU {name:26s} {share * 100:5.1f} % of one core')
    rig = ('robot_driver', 'needle_estimator', 'needle_controller')
    graph_cpu = sum(cpu[n] for n in rig)
    print(f'  CPU of the graph (estimator + controller + driver) {graph_cpu * 100:.1f} % of one '
          f'core; with the sim plant {sum(cpu[n] for n in rig + ("sim_plant",)) * 100:.1f} %')
    tracker_p99 = max(r[5][1] for r in runs)
    print(f'  tracker node, reply read -> sample published: p99 {tracker_p99:.3f} ms at worst '
          f'over the insertions ({", ".join(f"{r[5][1]:.2f}" for r in runs)} ms; of it, link '
          f'process -> node p99 {", ".join(f"{r[5][2]:.2f}" for r in runs)} ms)')
    p99 = np.percentile(lat[:, 3], 99)
    print(f'targets: first command -> CAN frame <= {TARGET_FIRST_MS:g} ms '
          f'{"met" if worst <= TARGET_FIRST_MS else "NOT met"} ({worst:.2f}); '
          f'sample -> CAN frame p99 <= {TARGET_P99_MS:g} ms '
          f'{"met" if p99 <= TARGET_P99_MS else "NOT met"} '
          f'({p99:.2f}); graph < {TARGET_CPU * 100:g} % of one core '
          f'{"met" if graph_cpu < TARGET_CPU else "NOT met"} ({graph_cpu * 100:.1f} %); tracker '
          f'reply -> sample p99 <= {TARGET_TRACKER_MS:g} ms '
          f'{"met" if tracker_p99 <= TARGET_TRACKER_MS else "NOT met"} ({tracker_p99:.3f})')
    return 0
