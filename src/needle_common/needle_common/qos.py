"""
QoS profiles of the graph.

Streams (samples, states, commands) are reliable, keep-last, volatile: a late
joiner must not act on old data. Status and diagnostics likewise. A state
published once when it changes (the tracker registration) is LATCHED: reliable,
transient local, the latest kept, so a late joiner gets it.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)

LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
