"""QoS profiles of the graph.

Streams (samples, states, commands) are reliable, keep-last, volatile: a late
joiner must not act on old data. Status and diagnostics likewise. The latched
profile (transient local, the latest message kept) is for what a late joiner
must get: the tracker's registration.
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)

LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
