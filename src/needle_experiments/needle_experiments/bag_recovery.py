"""Unfinished bags: what a recorder killed with SIGKILL (or a power cut) leaves, and its recovery.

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
import mmap
import os
import re
import sqlite3
import struct
import zlib
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from .interface_types import installed_type_hash

MCAP_MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_DATA_END = (
    0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x0F)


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


# --- MCAP, read record by record ---------------------------------------------------------

class _Cursor:
    def __init__(self, data: bytes, pos: int = 0):
        self.data, self.pos = data, pos

    def take(self, n: int) -> bytes:
        if self.pos + n > len(self.data):
            raise EOFError
        out = self.data[self.pos:self.pos + n]
        self.pos += n
        return out

    def u16(self):
        return struct.unpack('<H', self.take(2))[0]

    def u32(self):
        return struct.unpack('<I', self.take(4))[0]

    def u64(self):
        return struct.unpack('<Q', self.take(8))[0]

    def string(self):
        return self.take(self.u32()).decode()

    def string_map(self):
        end = self.u32() + self.pos
        out = {}
        while self.pos < end:
            key = self.string()
            out[key] = self.string()
        return out


def _records(data: bytes, pos: int):
    """Yield (opcode, body, end) of each complete record from POS; stop at a truncated one."""
    cur = _Cursor(data, pos)
    while cur.pos < len(data):
        try:
            op = cur.take(1)[0]
            body = cur.take(cur.u64())
        except EOFError:
            return
        yield op, body, cur.pos


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == '':
        return data
    if compression == 'zstd':
        try:
            from backports import zstd
        except ImportError:                   # Python >= 3.14
            from compression import zstd
        return zstd.decompress(data)
    if compression == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(data)
    raise BagError(f'unsupported MCAP chunk compression {compression!r}')


def _type_hash(msgtype: str, text: str, encoding: str) -> str:
    """RIHS01 of MSGTYPE as the stored definition TEXT describes it (MCAP keeps no hash)."""
    if not msgtype:
        return ''
    if encoding == 'ros2msg' and text:
        try:
            store = get_typestore(Stores.EMPTY)
            store.register(get_types_from_msg(text, msgtype))
            if not re.search(r'^\s*char\b', text, re.M):   # rosbags hashes char fields unlike rosidl
                return store.hash_rihs01(msgtype)
        except Exception:       # an odd definition must not stop the recovery
            pass
    return installed_type_hash(msgtype) or ''


def iter_mcap(path: Path, scan: ScanResult):
    """Yield ('channel', id) when a channel is first defined and ('message', id, log_time, data).

    Fills SCAN's topics as channels appear; sets scan.finished and scan.readable_bytes.
    """
    with open(path, 'rb') as fh:
        size = os.fstat(fh.fileno()).st_size
        if size < len(MCAP_MAGIC) or fh.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f'{path}: not an MCAP file')
        data = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
    scan.file_bytes = size
    schemas = {}
    scan.readable_bytes = len(MCAP_MAGIC)

    def handle(op, body):
        cur = _Cursor(body)
        if op == OP_SCHEMA:
            sid = cur.u16()
            name, encoding = cur.string(), cur.string()
            schemas[sid] = (name, encoding, cur.take(cur.u32()).decode())
        elif op == OP_CHANNEL:
            cid, sid = cur.u16(), cur.u16()
            topic, encoding = cur.string(), cur.string()
            meta = cur.string_map()
            if cid not in scan.topics:
                name, schema_encoding, text = schemas.get(sid, ('', 'ros2msg', ''))
                scan.topics[cid] = ScannedTopic(
                    topic, name, encoding, text, schema_encoding,
                    _type_hash(name, text, schema_encoding), meta.get('offered_qos_profiles', ''))
                yield ('channel', cid)
        elif op == OP_MESSAGE:
            cid, _seq, log_time, _pub = cur.u16(), cur.u32(), cur.u64(), cur.u64()
            yield ('message', cid, log_time, body[cur.pos:])

    for op, body, end in _records(data, len(MCAP_MAGIC)):
        if op == OP_CHUNK:
            cur = _Cursor(body)
            cur.u64(), cur.u64()
            size, crc = cur.u64(), cur.u32()
            compression = cur.string()
            inner = _decompress(compression, cur.take(cur.u64()), size)
            if crc and zlib.crc32(inner) != crc:
                break                        # a corrupt chunk ends what can be trusted
            for iop, ibody, _ in _records(inner, 0):
                yield from handle(iop, ibody)
        elif op in (OP_DATA_END, OP_FOOTER):
            scan.finished = True
            scan.readable_bytes = end
            return
        else:
            yield from handle(op, body)
        scan.readable_bytes = end


# --- sqlite3 ---------------------------------------------------------------------------

def iter_sqlite3(path: Path, scan: ScanResult):
    """Same events as iter_mcap, from the committed rows of a rosbag2 .db3 file."""
    scan.file_bytes = scan.readable_bytes = Path(path).stat().st_size
    conn = sqlite3.connect(f'file:{path}?mode=ro', uri=True)
    try:
        cols = {row[1] for row in conn.execute('PRAGMA table_info(topics)')}
        defs = {}
        if conn.execute("SELECT name FROM sqlite_master WHERE name='message_definitions'").fetchone():
            for typ, enc, text, digest in conn.execute(
                    'SELECT topic_type, encoding, encoded_message_definition, type_description_hash '
                    'FROM message_definitions'):
                defs[typ] = (enc, text, digest)
        query = 'SELECT id, name, type, serialization_format, offered_qos_profiles' + (
            ', type_description_hash' if 'type_description_hash' in cols else ", ''") + ' FROM topics'
        for tid, name, typ, fmt, qos, digest in conn.execute(query):
            enc, text, ddigest = defs.get(typ, ('ros2msg', '', ''))
            scan.topics[tid] = ScannedTopic(name, typ, fmt, text, enc, digest or ddigest, qos or '')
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
    plugin = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}[storage or scan.storage]
    writer = Writer(out, version=9, storage_plugin=plugin)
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
                    rihs01=topic.type_hash or 'RIHS01_' + '0' * 64,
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
