"""
bag_flush.flush on the installed rosbags: what it puts into the file of a bag still open.

The recorder relies on it so that a killed recorder leaves its messages on disk; it uses
rosbags internals, and these tests fail naming the attribute when rosbags changes them.
"""
import sqlite3

from mcap.exceptions import EndOfFile
from mcap.records import Message
from mcap.stream_reader import StreamReader
from needle_bag_tools.bag_flush import flush
import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag2.storage_mcap import McapWriter


def in_mcap_file(path):
    """(stamp, CDR) of the messages an independent reader finds in the MCAP file now."""
    found = []
    with open(path, 'rb') as fh:
        try:
            for record in StreamReader(fh, validate_crcs=True).records:
                if isinstance(record, Message):
                    found.append((record.log_time, record.data))
        except EndOfFile:           # an open bag's file ends after its last flushed chunk
            pass
    return found


def in_db3_file(path):
    """(stamp, CDR) of the messages another connection to the database sees now."""
    conn = sqlite3.connect(f'file:{path}?mode=ro', uri=True)
    try:
        return [(t, bytes(d))
                for t, d in conn.execute('SELECT timestamp, data FROM messages ORDER BY id')]
    finally:
        conn.close()


def stamped(items):
    return [(stamp, data) for _, stamp, data in items]


def test_mcap_flush_puts_every_message_written_into_the_file(tmp_path, string_bag):
    bag = string_bag(tmp_path / 'bag')
    first = stamped(bag.write(5))
    assert in_mcap_file(bag.file) == []        # rosbags holds the open chunk in memory
    flush(bag.writer)
    assert in_mcap_file(bag.file) == first
    later = stamped(bag.write(3))
    flush(bag.writer, fsync=True)
    assert in_mcap_file(bag.file) == first + later
    size = bag.file.stat().st_size
    flush(bag.writer)                          # nothing new: no empty chunk
    assert bag.file.stat().st_size == size
    bag.writer.close()
    flush(bag.writer)                          # a closed writer is left alone
    with AnyReader([tmp_path / 'bag']) as reader:       # the finished bag has each message once
        assert [(t, bytes(raw)) for _, t, raw in reader.messages()] == first + later


def test_sqlite3_flush_commits(tmp_path, string_bag):
    bag = string_bag(tmp_path / 'bag', 'sqlite3')
    sent = stamped(bag.write(4))
    assert in_db3_file(bag.file) == []
    flush(bag.writer)
    assert in_db3_file(bag.file) == sent


def test_a_changed_rosbags_internal_is_named(tmp_path, string_bag, monkeypatch):
    bag = string_bag(tmp_path / 'bag')
    bag.write(1)
    monkeypatch.delattr(McapWriter, 'close_chunk')     # the storage's rosbags base class
    with pytest.raises(RuntimeError, match=r"internals of rosbags 0\.11\.9.*'close_chunk'"):
        flush(bag.writer)
