"""
bag_recovery on MCAP files cut at every byte: what a SIGKILL at any moment leaves.

The bag is written as the recorder writes it (bag_flush.flush every few messages). Each cut
must keep exactly the messages of the chunks complete before it, byte for byte, and the
recovered bag must read back with rosbags' AnyReader.
"""
import os

from needle_bag_tools.bag_flush import flush
from needle_bag_tools.bag_recovery import (
    BagError, counts_by_topic, iter_mcap, recover_bag, scan_bag, ScanResult, storage_file)
import pytest
from rosbags.highlevel import AnyReader
import yaml

PER_FLUSH = 4
FLUSHES = 3


@pytest.fixture
def flushed(tmp_path, string_bag):
    """(MCAP file of an open bag after FLUSHES flushes, its size after each, messages sent)."""
    bag = string_bag(tmp_path / 'live')
    ends = []
    for _ in range(FLUSHES):
        bag.write(PER_FLUSH)
        flush(bag.writer)
        ends.append(bag.file.stat().st_size)
    return bag.file.read_bytes(), ends, bag.sent


def killed(folder, data):
    """Make FOLDER a bag directory holding only DATA as its MCAP file, as a SIGKILL leaves it."""
    folder.mkdir()
    (folder / f'{folder.name}.mcap').write_bytes(data)
    return folder


def messages_in(path):
    """(topic, stamp, CDR) of the messages iter_mcap reads from the MCAP file at PATH."""
    scan = ScanResult(path=path, storage='mcap', finished=False)
    got = [event[1:] for event in iter_mcap(path, scan) if event[0] == 'message']
    assert not scan.finished and scan.readable_bytes <= path.stat().st_size
    return [(scan.topics[cid].name, stamp, bytes(data)) for cid, stamp, data in got]


def test_every_cut_keeps_the_complete_chunks_byte_for_byte(tmp_path, flushed):
    data, ends, sent = flushed
    assert len(data) == ends[-1]
    path = tmp_path / 'cut.mcap'
    path.write_bytes(data)
    counts = {}
    for cut in range(len(data), 7, -1):        # killed earlier and earlier
        os.truncate(path, cut)
        got = messages_in(path)
        assert got == sent[:len(got)], cut
        flushed_before = sum(end <= cut for end in ends)
        # the chunk after those counts once its record is whole, before its message indexes
        assert len(got) in (PER_FLUSH * flushed_before, PER_FLUSH * (flushed_before + 1)), cut
        if cut in ends:
            assert len(got) == PER_FLUSH * flushed_before, cut
        counts[cut] = len(got)
    by_cut = [counts[cut] for cut in sorted(counts)]
    assert by_cut == sorted(by_cut) and by_cut[-1] == PER_FLUSH * FLUSHES
    os.truncate(path, 7)                        # not even the magic bytes
    with pytest.raises(BagError, match='not an MCAP file'):
        messages_in(path)


@pytest.mark.parametrize('storage', [None, 'sqlite3'])
def test_recovered_bag_reads_back_with_anyreader(tmp_path, flushed, storage):
    data, ends, sent = flushed
    dead = killed(tmp_path / 'dead', data[:ends[1] + 20])     # cut inside the third chunk
    out = tmp_path / 'fixed'
    scan = recover_bag(dead, out, storage)
    kept = sent[:2 * PER_FLUSH]
    assert scan.message_count == 8 and counts_by_topic(scan) == {'/chatter': 8}
    with AnyReader([out]) as reader:
        assert [(c.topic, c.msgtype) for c in reader.connections] == [
            ('/chatter', 'std_msgs/msg/String')]
        got = list(reader.messages())
        assert [(c.topic, t, bytes(raw)) for c, t, raw in got] == kept
        assert [reader.deserialize(raw, c.msgtype).data for c, _, raw in got] == [
            f'message {k}' for k in range(8)]
    info = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['storage_identifier'] == (storage or 'mcap') and info['message_count'] == 8
    assert info['custom_data'] == {'recovered_from': str(dead.resolve())}


def test_a_finished_bag_scans_as_finished(tmp_path, string_bag):
    bag = string_bag(tmp_path / 'done', topics=('/a', '/b'))
    bag.write(5)
    bag.writer.close()
    scan = scan_bag(tmp_path / 'done')
    assert scan.finished and scan.note == '' and scan.message_count == 5
    assert (scan.start_ns, scan.end_ns) == (bag.sent[0][1], bag.sent[-1][1])
    assert counts_by_topic(scan) == {'/a': 3, '/b': 2}


def test_what_is_not_a_bag_is_named(tmp_path):
    with pytest.raises(BagError, match='no such bag'):
        storage_file(tmp_path / 'nothing')
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagError, match=r'no \.mcap or \.db3 storage file'):
        scan_bag(tmp_path / 'empty')
    with pytest.raises(BagError, match='not an MCAP file'):
        scan_bag(killed(tmp_path / 'text', b'this is not an MCAP file'))
