"""
latency_benchmark's measurement.

The probe that takes messages without an executor, the CAN trace reader.
"""
import functools
import time

import can
from needle_common import topics
from needle_common.conversions import sec_to_stamp
from needle_common.qos import STREAM
from needle_experiments.latency_benchmark import Probe, traced_frames
from needle_experiments.node_processes import wait_for
from needle_steering_msgs.msg import NeedleCommand, TipState, TrackerSample
from robot_driver import cob_id


def test_the_probe_takes_every_message_with_its_publication_time(test_node, domain_id):
    probe = Probe(domain_id)
    try:
        pubs = {t: test_node.node.create_publisher(t, topic, STREAM) for t, topic in
                ((TrackerSample, topics.TRACKER_SAMPLE), (TipState, topics.TIP_STATE),
                 (NeedleCommand, topics.NEEDLE_COMMAND))}
        # both ends matched: a best-effort reader drops what comes before it knows the writer
        wait_for(lambda: all(p.get_subscription_count() for p in pubs.values())
                 and all(probe.publishers(n) for n in ('samples', 'states', 'commands')), 10,
                 what='the probe')
        published = []
        for i in range(25):                       # 2.5 s over several take periods
            sample = TrackerSample()
            sample.header.stamp = sec_to_stamp(100.0 + i)
            state = TipState(measurement_age=0.25)
            state.header.stamp = sec_to_stamp(100.25 + i)
            before = time.time()
            pubs[TrackerSample].publish(sample)
            pubs[TipState].publish(state)
            pubs[NeedleCommand].publish(NeedleCommand(u1=0.001 * i, u2=-1.0))
            published.append((before, time.time()))
            time.sleep(0.1)
        time.sleep(0.3)
    finally:
        probe.close()
    samples, states, commands = probe.records()
    assert [s[1] for s in samples] == [100.0 + i for i in range(25)]
    # stamp - measurement_age
    assert [round(s[1], 6) for s in states] == [100.0 + i for i in range(25)]
    assert [(c[1], c[2]) for c in commands] == [(0.001 * i, -1.0) for i in range(25)]
    for (t0, t1), s, c in zip(published, samples, commands):
        assert t0 <= s[0] <= c[0] <= t1      # the DDS source times of the publications


def test_traced_frames_are_the_drives_rpdo1_frames_inside_the_window(tmp_path):
    path = tmp_path / 'can.log'
    writer = can.Logger(str(path))
    rpdo1 = functools.partial(cob_id.rpdo, 1)
    for t, frame_id in ((9.0, rpdo1(2)), (10.0, rpdo1(2)), (10.5, cob_id.SYNC), (11.0, rpdo1(3)),
                        (11.5, rpdo1(4)), (12.5, rpdo1(3))):
        writer.on_message_received(can.Message(timestamp=t, arbitration_id=frame_id,
                                               data=b'\x0f\x00',
                                               is_extended_id=False, channel='sim_can'))
    writer.stop()
    frames, n_frames = traced_frames(path, (2, 3), 10.0, 12.0)
    assert frames == [10.0, 11.0] and n_frames == 4
