"""
QoS profiles of the graph (docs/architecture.md, "QoS").

Streams (states, joint states, status, diagnostics) are reliable, keep-last
10, volatile: a late joiner must not act on old data. Tracker samples are
SENSOR data (rclpy's ``qos_profile_sensor_data``: best effort, keep last 5):
the estimator predicts over a lost sample, and a sample delayed by a
retransmission is worth less than the next one. A best-effort publisher
matches only best-effort subscriptions, so every reader of the samples takes
SENSOR (a deeper queue where it must keep every one, as a recorder does).
Commands are reliable, keep last 1 (COMMAND): a driver that stalled acts on
the newest command only, never on a queue of old ones. A state published once
when it changes (the tracker registration) is LATCHED: reliable, transient
local, the latest kept, so a late joiner gets it. The frames take tf2_ros's
profiles, so that every tf2 listener matches: TF (reliable, volatile, keep
last 100) for ``tf``, TF_STATIC (reliable, transient local, keep last 1: each
message holds every static frame of its publisher) for ``tf_static``.
"""
from rclpy.qos import (
    DurabilityPolicy, HistoryPolicy, qos_profile_sensor_data, QoSProfile, ReliabilityPolicy)

STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)

SENSOR = qos_profile_sensor_data

COMMAND = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)

LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)

TF = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.VOLATILE)

TF_STATIC = LATCHED


def sensor_log(depth: int) -> QoSProfile:
    """Return SENSOR with a queue of ``depth``: for a reader that must keep every sample."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)
