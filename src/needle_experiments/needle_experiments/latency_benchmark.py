"""latency_benchmark: tracker sample -> velocity frame on the CAN bus, and the graph's CPU.

    latency_benchmark [--trial 3] [--domain N]

Runs one Table I insertion against the sim plant (no recorder) and follows
each tracker sample along the event path of docs/architecture.md: its
publication (the DDS source timestamp), the tip state the estimator
publishes after fusing it (the state whose header stamp minus
measurement_age is the sample's stamp), the command the controller publishes
on that state, and the first RPDO1 frame (0x200 + node id) on the CAN bus
after that command, as a listener on the simulated bus sees it. Prints p50,
p99 and max per hop, and the CPU time of every node process over the
insertion, as a share of one core.
"""
import argparse
import os
import threading
import time
from pathlib import Path

import can
import numpy as np
from needle_steering_msgs.msg import NeedleCommand, TipState, TrackerSample

from needle_common import topics
from needle_common.conversions import stamp_to_sec
from needle_common.qos import STREAM
from sim_plant.can_server import free_port

from .background_node import BackgroundNode
from .experiment_config import load
from .graph import Graph, write_params
from .run_experiment import experiment_path, trial_overrides
from .trial_client import TrialClient, goal_message

RPDO1 = 0x200
CLK_TCK = os.sysconf('SC_CLK_TCK')


class Probe(BackgroundNode):
    """Collects (receive-side) timestamps of samples, states, commands and CAN frames."""

    def __init__(self, domain_id, port, node_ids):
        super().__init__('latency_probe', domain_id)
        self.lock = threading.Lock()
        self.samples, self.states, self.commands, self.frames = [], [], [], []
        for msg_type, topic, store in ((TrackerSample, topics.TRACKER_SAMPLE, self._sample),
                                       (TipState, topics.TIP_STATE, self._state),
                                       (NeedleCommand, topics.NEEDLE_COMMAND, self._command)):
            self.node.create_subscription(msg_type, topic, store, STREAM)
        self.cob_ids = {RPDO1 + n for n in node_ids}
        self.bus = can.Bus(interface='remote', channel=f'ws://127.0.0.1:{port}/')
        self.stop = threading.Event()
        self.reader = threading.Thread(target=self._read_bus, daemon=True)
        self.reader.start()

    def _sample(self, msg, info):
        with self.lock:
            self.samples.append((info['source_timestamp'] * 1e-9, stamp_to_sec(msg.header.stamp)))

    def _state(self, msg, info):
        with self.lock:
            self.states.append((info['source_timestamp'] * 1e-9,
                                stamp_to_sec(msg.header.stamp) - msg.measurement_age))

    def _command(self, msg, info):
        with self.lock:
            self.commands.append((info['source_timestamp'] * 1e-9, msg.u1, msg.u2))

    def _read_bus(self):
        while not self.stop.is_set():
            frame = self.bus.recv(0.1)
            if frame is not None and frame.arbitration_id in self.cob_ids:
                with self.lock:
                    self.frames.append(frame.timestamp)

    def close(self):
        self.stop.set()
        self.reader.join(1)
        self.bus.shutdown()
        super().close()


def chains(samples, states, commands, frames):
    """Per sample: (state - sample, command - state, frame - sample) latencies [s].

    Only commands that differ from the one before are followed to the bus:
    the master writes the RPDO only when the target velocity changes.
    """
    states = sorted(states)
    commands = sorted(commands)
    changed = np.array([c[0] for prev, c in zip([(0, None, None)] + commands, commands) if c[1:] != prev[1:]])
    commands, frames = np.array([c[0] for c in commands]), np.sort(frames)
    out = []
    for published, stamp in samples:
        state = next((t for t, fused in states if t >= published and abs(fused - stamp) < 1e-6), None)
        if state is None:
            continue      # rejected, dropped or not visible: no state was caused by it
        i = np.searchsorted(commands, state)
        if i == len(commands) or commands[i] - state > 0.05:
            continue      # not steering
        if commands[i] not in changed:
            continue      # the same velocity again: no new frame
        j = np.searchsorted(frames, commands[i])
        if j < len(frames):
            out.append((state - published, commands[i] - state, frames[j] - published))
    return np.array(out)


def cpu_seconds(pid):
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK     # utime + stime


def main(argv=None):
    ap = argparse.ArgumentParser(prog='latency_benchmark', description=__doc__.split('\n\n')[0])
    ap.add_argument('--trial', type=int, default=3, help='Table I trial (target) to insert to')
    ap.add_argument('--domain', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', '0') or 0) or 43)
    ap.add_argument('--out', type=Path, default=Path('/tmp/latency_benchmark'))
    args = ap.parse_args(argv)
    exp = load(experiment_path('table1'))
    goal = exp.goals[args.trial - 1]
    port = free_port()
    params = write_params(args.out / 'params', trial_overrides(exp, goal, exp.seed, port))
    graph = Graph(params, args.domain, args.out / 'logs', can_port=port)
    client = TrialClient(args.domain)
    probe = Probe(args.domain, port, (2, 3))
    try:
        client.wait_ready(60.0, alive=lambda: not graph.dead())
        cpu0 = {n: cpu_seconds(p.proc.pid) for n, p in graph.procs.items()}
        t0 = time.monotonic()
        result = client.run(goal_message(goal))
        wall = time.monotonic() - t0
        cpu = {n: (cpu_seconds(p.proc.pid) - cpu0[n]) / wall for n, p in graph.procs.items()}
    finally:
        probe.close()
        client.close()
        graph.stop()
    with probe.lock:
        lat = chains(probe.samples, probe.states, probe.commands, probe.frames) * 1e3
    print(f'insertion to Table I target {args.trial}: {wall:.1f} s, {result.reason}, '
          f'{len(probe.samples)} samples, {len(lat)} followed to the CAN bus')
    for name, col in (('sample -> tip state', 0), ('tip state -> command', 1), ('sample -> CAN frame', 2)):
        v = lat[:, col]
        print(f'  {name:22s} p50 {np.percentile(v, 50):6.2f} ms   p99 {np.percentile(v, 99):6.2f} ms   '
              f'max {v.max():6.2f} ms')
    for name, share in cpu.items():
        print(f'  CPU {name:18s} {share * 100:5.1f} % of one core')
    graph_share = sum(v for n, v in cpu.items() if n != 'sim_plant')
    print(f'  CPU of the graph (estimator + controller + driver) {graph_share * 100:.1f} % of one core; '
          f'with the sim plant {sum(cpu.values()) * 100:.1f} %')
    return 0
