"""bag_info's summary and its command line on bags written here: empty, unfinished, refused."""
import json

from needle_bag_tools.bag_flush import flush
from needle_bag_tools.bag_info import _size, bag_summary, format_summary, main
from needle_bag_tools.rosbag2_writer import ros_distro


def test_a_bag_without_messages(tmp_path, string_bag):
    bag = string_bag(tmp_path / 'quiet')
    bag.writer.close()
    s = bag_summary(bag.file)                  # the storage file names its bag
    assert s['path'] == str(tmp_path / 'quiet') and s['files'] == ['quiet.mcap']
    assert s['finished'] and s['storage'] == 'mcap'
    assert s['ros_distro'] == ros_distro() != 'rosbags'
    assert s['size_bytes'] == bag.file.stat().st_size
    assert (s['message_count'], s['start_ns'], s['end_ns'], s['duration_ns']) == (0, 0, 0, 0)
    assert s['topics'] == [{'name': '/chatter', 'type': 'std_msgs/msg/String', 'count': 0,
                            'serialization_format': 'cdr'}]
    text = format_summary(s)
    assert 'Duration:          0.000000000s\nStart:' in text
    assert text.endswith('Messages:          0\nTopic information: Topic: /chatter | '
                         'Type: std_msgs/msg/String | Count: 0 | Serialization Format: cdr\n')


def test_an_unfinished_bag_is_counted_and_its_cut_named(tmp_path, string_bag):
    bag = string_bag(tmp_path / 'live')
    bag.write(3)
    flush(bag.writer)
    whole = bag.file.stat().st_size
    bag.write(3)
    flush(bag.writer)
    dead = tmp_path / 'dead'
    dead.mkdir()
    (dead / 'dead.mcap').write_bytes(bag.file.read_bytes()[:whole + 30])   # into chunk 2
    s = bag_summary(dead)
    assert not s['finished'] and s['message_count'] == 3 and s['size_bytes'] == whole + 30
    assert (s['start_ns'], s['end_ns']) == (bag.sent[0][1], bag.sent[2][1])
    assert s['note'] == (
        'no metadata.yaml, the recording did not finish (recorder killed?); the MCAP file has '
        'no summary or footer and ends in an incomplete record (30 bytes); counted from the '
        f'storage file; recover with: bag_info {dead} --recover')
    assert format_summary(s).splitlines()[1] == 'Status:            UNFINISHED: ' + s['note']


def test_command_line_recovers_refuses_and_names_what_failed(tmp_path, string_bag, capsys):
    bag = string_bag(tmp_path / 'live')
    bag.write(4)
    flush(bag.writer)
    dead = tmp_path / 'dead'
    dead.mkdir()
    (dead / 'dead.mcap').write_bytes(bag.file.read_bytes())
    assert main([str(dead), '--recover']) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"bag_info: recovered 4 messages from {dead / 'dead.mcap'} into "
                          f"{tmp_path / 'dead_recovered'}\nPath:")
    assert 'Messages:          4\n' in out and 'UNFINISHED' not in out
    assert main([str(dead), '--recover']) == 2          # the default output exists
    assert capsys.readouterr().err == (f"bag_info: {tmp_path / 'dead_recovered'} exists "
                                       'already, not overwriting\n')
    other = tmp_path / 'other'
    assert main([str(dead / 'dead.mcap'), '--recover', '-o', str(other)]) == 0
    capsys.readouterr()
    assert main([str(other), '--json']) == 0
    assert json.loads(capsys.readouterr().out)['message_count'] == 4
    broken = tmp_path / 'broken'
    broken.mkdir()
    (broken / 'metadata.yaml').write_text('other: 1\n')
    assert main([str(broken)]) == 1
    assert capsys.readouterr().err == (
        f"bag_info: {broken}: KeyError: 'rosbag2_bagfile_information'\n")


def test_sizes_in_binary_units():
    assert [_size(n) for n in (0, 1023, 1024, 1536, 5 * 2**20, 3 * 2**30, 2**50)] == [
        '0 B', '1023 B', '1.0 KiB', '1.5 KiB', '5.0 MiB', '3.0 GiB', '1048576.0 GiB']
