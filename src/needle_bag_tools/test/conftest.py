"""
Bags written in the tests: std_msgs/String messages through the recorder's writer, no ROS graph.

The ``string_bag`` fixture opens one (a :class:`StringBag`) and aborts it after the test
if the test left it open.
"""
from pathlib import Path

from needle_bag_tools.rosbag2_writer import Rosbag2Writer
import pytest
from rosbags.rosbag2 import StoragePlugin
from rosbags.typesys import get_typestore, Stores

STORE = get_typestore(Stores.ROS2_JAZZY)
STRING = 'std_msgs/msg/String'
T0 = 1_700_000_000_000_000_000      # [ns] stamp of the first message


class StringBag:
    """An open bag with a std_msgs/String connection per topic; ``sent`` is what was written."""

    def __init__(self, path, storage, topics):
        path = Path(path)
        self.writer = Rosbag2Writer(path, version=9, storage_plugin=StoragePlugin[storage.upper()])
        self.writer.open()
        self.connections = {t: self.writer.add_connection(t, STRING, typestore=STORE)
                            for t in topics}
        self.file = path / f"{path.name}.{'mcap' if storage == 'mcap' else 'db3'}"
        self.sent = []          # (topic, stamp [ns], CDR bytes)

    def write(self, n):
        """Write N messages 'message K', the topics in turn, 1 ms apart; return them."""
        topics = list(self.connections)
        new = []
        for _ in range(n):
            k = len(self.sent)
            msg = STORE.types[STRING](data=f'message {k}')
            item = (topics[k % len(topics)], T0 + k * 1_000_000,
                    bytes(STORE.serialize_cdr(msg, STRING)))
            self.writer.write(self.connections[item[0]], item[1], item[2])
            self.sent.append(item)
            new.append(item)
        return new


@pytest.fixture
def string_bag():
    """Return ``make(path, storage='mcap', topics=('/chatter',))``, which opens a StringBag."""
    bags = []

    def make(path, storage='mcap', topics=('/chatter',)):
        bags.append(StringBag(path, storage, topics))
        return bags[-1]
    yield make
    for bag in bags:
        if bag.writer.storage is not None:
            bag.writer.abort()
