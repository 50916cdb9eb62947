"""
Unfinished bags: what a recorder killed with SIGKILL (or a power cut) leaves, and its recovery.

A rosbag2 bag is finished when its writer closes it: the MCAP file then ends
with its summary section and footer, and ``metadata.yaml`` is written. A
process killed with SIGKILL does neither, so rosbags' reader (which wants the
footer and ``metadata.yaml``) refuses the bag. What is on disk is still good
up to the last complete record: ``record`` closes an MCAP chunk and flushes it
to the OS every ``--flush-interval`` seconds (sqlite3: commits), so all but
the last interval's messages are in the file.

``scan_bag`` reads those messages from the storage file alone, tolerating a
truncated tail (MCAP: records are read in order until one is incomplete;
sqlite3: the committed rows). ``recover_bag`` writes them into a new,
finished bag (``metadata.yaml``, index, footer) that every reader opens --
the equivalent of ``ros2 bag reindex`` for a bag whose MCAP file lacks its
footer. Pure: no rclpy.
"""
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
import re
import sqlite3
import struct

from mcap.exceptions import EndOfFile, InvalidMagic, RecordLengthLimitExceeded
from mcap.records import Channel, DataEnd, Footer, Message, Schema
from mcap.stream_reader import CRCValidationError, MAGIC_SIZE, StreamReader
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import get_types_from_msg, get_typestore, Stores

from .interface_types import installed_type_hash
from .rosbag2_writer import Rosbag2Writer


class BagError(Exception):
    """Not a bag, or nothing in it can be read."""


@dataclass
class ScannedTopic:
    name: str
    msgtype: str
    serialization_format: str
    msgdef: str = ''
    msgdef_encoding: str = 'ros2msg'
    type_hash: str = ''
    qos: str = ''
    count: int = 0


@dataclass
class ScanResult:
    """What the storage file of a bag holds, read without its index or metadata.yaml."""

    path: Path
    storage: str                       # 'mcap' | 'sqlite3'
    finished: bool                     # MCAP: the data section ended properly (DataEnd record)
    topics: dict = field(default_factory=dict)    # channel/topic id -> ScannedTopic
    message_count: int = 0
    start_ns: int = 0
    end_ns: int = 0
    readable_bytes: int = 0            # MCAP: bytes up to the last complete record
    file_bytes: int = 0
    note: str = ''


def storage_file(bag: Path):
    """(path, storage id) of the .mcap or .db3 file of a bag directory (or the file itself)."""
    bag = Path(bag)
    if bag.is_file():
        files = [bag]
    elif bag.is_dir():
        files = sorted(bag.glob('*.mcap')) + sorted(bag.glob('*.db3'))
    else:
        raise BagError(f'{bag}: no such bag')
    for path in files:
        if path.suffix == '.mcap':
            return path, 'mcap'
        if path.suffix == '.db3':
            return path, 'sqlite3'
    raise BagError(f'{bag}: no .mcap or .db3 storage file')


# --- MCAP, read record by record (mcap's StreamReader) ----------------------------------

def _complete_records(fh, limit: int):
    """
    Return the records of the MCAP file FH in order (chunks opened).

    Up to its first incomplete one.
    """
    try:
        yield from StreamReader(fh, validate_crcs=True, record_size_limit=limit).records
    except InvalidMagic:
        raise BagError(f'{fh.name}: not an MCAP file') from None
    except (EndOfFile, struct.error, UnicodeDecodeError, RecordLengthLimitExceeded):
        return      # the file ends inside a record: in a field, a string, or before its length
    except CRCValidationError:
        return      # a corrupt chunk ends what can be trusted


def _type_hash(msgtype: str, text: str, encoding: str) -> str:
    """
    RIHS01 of MSGTYPE as the stored definition TEXT describes it, else '' (unknown).

    For a channel without rosbag2's ``topic_type_hash``.
    """
    if not msgtype:
        return ''
    if encoding == 'ros2msg' and text:
        try:
            store = get_typestore(Stores.EMPTY)
            store.register(get_types_from_msg(text, msgtype))
            # rosbags hashes char fields unlike rosidl
            if not re.search(r'^\s*char\b', text, re.M):
                return store.hash_rihs01(msgtype)
        except Exception:       # an odd definition must not stop the recovery
            pass
    return installed_type_hash(msgtype) or ''


def iter_mcap(path: Path, scan: ScanResult):
    """
    Yield ('channel', id) when a channel is first defined and ('message', id, log_time, data).

    Fills SCAN's topics as channels appear; sets scan.finished and scan.readable_bytes.
    """
    scan.file_bytes = Path(path).stat().st_size
    if scan.file_bytes < MAGIC_SIZE:
        raise BagError(f'{path}: not an MCAP file')
    schemas, scan.readable_bytes = {}, MAGIC_SIZE
    with open(path, 'rb') as fh:
        for record in _complete_records(fh, scan.file_bytes):
            if isinstance(record, Schema):
                schemas[record.id] = (record.name, record.encoding, record.data.decode())
            elif isinstance(record, Channel) and record.id not in scan.topics:
                name, encoding, text = schemas.get(record.schema_id, ('', 'ros2msg', ''))
                scan.topics[record.id] = ScannedTopic(
                    record.topic, name, record.message_encoding, text, encoding,
                    record.metadata['topic_type_hash'] if 'topic_type_hash' in record.metadata
                    else _type_hash(name, text, encoding),
                    record.metadata.get('offered_qos_profiles', ''))
                yield ('channel', record.id)
            elif isinstance(record, Message):
                yield ('message', record.channel_id, record.log_time, record.data)
            scan.readable_bytes = fh.tell()       # the end of this record (or of its chunk)
            if isinstance(record, (DataEnd, Footer)):
                scan.finished = True
                return


# --- sqlite3 ---------------------------------------------------------------------------

def iter_sqlite3(path: Path, scan: ScanResult):
    """Yield the same events as iter_mcap, from the committed rows of a rosbag2 .db3 file."""
    scan.file_bytes = scan.readable_bytes = Path(path).stat().st_size
    conn = sqlite3.connect(f'file:{path}?mode=ro', uri=True)
    try:
        cols = {row[1] for row in conn.execute('PRAGMA table_info(topics)')}
        defs = {}
        if conn.execute(
                "SELECT name FROM sqlite_master WHERE name='message_definitions'").fetchone():
            for typ, enc, text, digest in conn.execute(
                    'SELECT topic_type, encoding, encoded_message_definition, '
                    'type_description_hash FROM message_definitions'):
                defs[typ] = (enc, text, digest)
        query = 'SELECT id, name, type, serialization_format, offered_qos_profiles' + (
            ', type_description_hash' if 'type_description_hash' in cols
            else ", ''") + ' FROM topics'
        for tid, name, typ, fmt, qos, digest in conn.execute(query):
            enc, text, ddigest = defs.get(typ, ('ros2msg', '', ''))
            scan.topics[tid] = ScannedTopic(name, typ, fmt, text, enc, digest or ddigest,
                                            qos or '')
            yield ('channel', tid)
        for tid, stamp, blob in conn.execute(
                'SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id'):
            yield ('message', tid, stamp, bytes(blob))
        scan.finished = bool(conn.execute(
            "SELECT name FROM sqlite_master WHERE name='metadata'").fetchone()) and bool(
            conn.execute('SELECT COUNT(*) FROM metadata').fetchone()[0])
    finally:
        conn.close()


def _events(bag):
    path, storage = storage_file(bag)
    scan = ScanResult(path=path, storage=storage, finished=False)
    events = iter_mcap(path, scan) if storage == 'mcap' else iter_sqlite3(path, scan)
    return scan, events


def _count(scan, cid, stamp):
    scan.topics[cid].count += 1
    scan.message_count += 1
    scan.start_ns = stamp if scan.message_count == 1 else min(scan.start_ns, stamp)
    scan.end_ns = max(scan.end_ns, stamp)


def scan_bag(bag) -> ScanResult:
    """Topics, counts and time range of a bag's storage file (no index or metadata.yaml needed)."""
    scan, events = _events(bag)
    for event in events:
        if event[0] == 'message' and event[1] in scan.topics:
            _count(scan, event[1], event[2])
    if scan.storage == 'mcap' and not scan.finished:
        tail = scan.file_bytes - scan.readable_bytes
        scan.note = 'the MCAP file has no summary or footer' + (
            f' and ends in an incomplete record ({tail} bytes)' if tail else '')
    return scan


def recover_bag(bag, out, storage=None) -> ScanResult:
    """Copy every readable message of BAG into a new finished bag OUT; return what was copied."""
    out = Path(out)
    scan, events = _events(bag)
    plugin = {'mcap': StoragePlugin.MCAP,
              'sqlite3': StoragePlugin.SQLITE3}[storage or scan.storage]
    writer = Rosbag2Writer(out, version=9, storage_plugin=plugin)
    writer.open()
    conns = {}
    try:
        for event in events:
            if event[0] == 'channel':
                topic = scan.topics[event[1]]
                if not topic.msgdef:
                    raise BagError(f'{topic.name}: the bag holds no definition of {topic.msgtype}')
                try:
                    qos = parse_qos(topic.qos) if topic.qos else []
                except Exception:   # unreadable QoS metadata must not lose the messages
                    qos = []
                conns[event[1]] = writer.add_connection(
                    topic.name, topic.msgtype, msgdef=topic.msgdef,
                    rihs01=topic.type_hash,
                    serialization_format=topic.serialization_format, offered_qos_profiles=qos)
            elif event[1] in conns:
                writer.write(conns[event[1]], event[2], event[3])
                _count(scan, event[1], event[2])
        writer.set_custom_data('recovered_from', str(Path(bag).resolve()))
        writer.close()
    except BaseException:
        writer.abort()
        raise
    return scan


def counts_by_topic(scan: ScanResult) -> dict:
    out = defaultdict(int)
    for topic in scan.topics.values():
        out[topic.name] += topic.count
    return dict(out)
