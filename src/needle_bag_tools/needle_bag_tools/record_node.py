"""
record: record topics into a rosbag2 bag (MCAP by default), like ``ros2 bag record``.

    record [-o OUT] [-s mcap|sqlite3] [-a] [-e REGEX] [-x|--exclude REGEX] [TOPIC ...]

With no TOPIC and no -e every topic is recorded (-a, the default). The graph
is polled every --polling-interval ms and each new topic that has a publisher
(other than this recorder) and passes the filters is subscribed, so topics
that appear later are recorded too. Hidden topics (a name part starting with
'_', e.g. action feedback) only with --include-hidden-topics or when named.

Messages are taken as CDR bytes (rclpy ``raw=True``) and written unchanged
as rosbag2 writes them (bag version 9; ``rosbag2_writer``: MCAP channel type
hashes, the distro name). Each topic's complete type definition and RIHS01
hash come from the installed interface files (``interface_types.TypeRegistry``),
so the bag reads back anywhere without the package; a publisher that offers
another type hash is reported. The bag timestamp is the time the message was
received (the rmw reception timestamp, system clock), or with
--use-header-stamp the message's header stamp when its first field is a
std_msgs/Header.

QoS: keep-last --qos-depth (default 1000: no loss at bursts of 100 Hz
topics), reliable unless a publisher offers only best effort,
transient-local when every publisher is. The offered QoS is stored per topic
like rosbag2 does.

Ending: SIGINT or SIGTERM drains the messages already received, closes the
bag (MCAP summary and footer, metadata.yaml) and prints the counts per
topic. SIGKILL cannot be caught: every --flush-interval seconds the open MCAP
chunk is closed and handed to the OS (sqlite3: committed; ``bag_flush``), so
a SIGKILL loses at most the last interval; the bag then lacks its footer and
metadata.yaml and is made readable with ``bag_info BAG --recover``
(docs/recording.md).
"""
import argparse
from pathlib import Path
import re
import sys
import time

from rclpy.node import Node
from rosbags.interfaces import (
    Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime)
from rosbags.rosbag2 import StoragePlugin

from .bag_flush import flush
from .cli_node import adapted_qos, is_hidden, RELIABILITY, run_tool, split_ros_args
from .interface_types import header_stamp_ns, import_message_class, TypeRegistry
from .rosbag2_writer import Rosbag2Writer

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}


def _log(text):
    print(f'record: {text}', flush=True)


def parse_args(args):
    p = argparse.ArgumentParser(
        prog='record', description='Record topics into a rosbag2 bag (like ros2 bag record).')
    p.add_argument('topics_positional', nargs='*', metavar='TOPIC', help='topics to record')
    p.add_argument('--topics', nargs='+', default=[], metavar='TOPIC', help='topics to record')
    p.add_argument('-a', '--all', action='store_true',
                   help='record every topic (the default when no TOPIC and no --regex is given)')
    p.add_argument('-e', '--regex', help='record the topics matching this regular expression')
    p.add_argument('-x', '--exclude', '--exclude-regex', dest='exclude',
                   help='do not record the topics matching this regular expression (with -a / -e)')
    p.add_argument('-o', '--output',
                   help='bag directory to create (default rosbag2_YYYY_MM_DD-HH_MM_SS)')
    p.add_argument('-s', '--storage', choices=sorted(STORAGES), default='mcap',
                   help='storage (default mcap)')
    p.add_argument('--include-hidden-topics', action='store_true',
                   help='also record hidden topics (e.g. /controller/steer/_action/feedback)')
    p.add_argument('--include-unpublished-topics', action='store_true',
                   help='also subscribe to topics that have no publisher yet')
    p.add_argument('-p', '--polling-interval', type=int, default=100, metavar='MS',
                   help='graph polling interval for new topics [ms] (default 100)')
    p.add_argument('--use-header-stamp', action='store_true',
                   help='bag timestamp = header.stamp for types starting with a std_msgs/Header '
                        '(default: receive time)')
    p.add_argument('--qos-depth', type=int, default=1000,
                   help='subscription queue depth (default 1000)')
    p.add_argument('--qos-reliability', choices=sorted(RELIABILITY),
                   help='force the subscription reliability (default: adapted to the publishers)')
    p.add_argument('--flush-interval', type=float, default=0.2, metavar='S',
                   help='close the open MCAP chunk / commit sqlite3 this often [s] (default 0.2): '
                        'what a SIGKILL can lose')
    p.add_argument('--max-chunk-size', type=int, default=256 * 1024, metavar='BYTES',
                   help='close an MCAP chunk when the messages in it reach this size '
                        '(default 262144)')
    p.add_argument('--fsync', action='store_true',
                   help='fsync at every flush (survives a power cut, not only a killed process)')
    opts = p.parse_args(args)
    opts.topics = [t if t.startswith('/') else '/' + t
                   for t in opts.topics_positional + opts.topics]
    opts.record_all = opts.all or (not opts.topics and not opts.regex)
    try:
        opts.regex = re.compile(opts.regex) if opts.regex else None
        opts.exclude = re.compile(opts.exclude) if opts.exclude else None
    except re.error as exc:
        p.error(f'invalid regular expression: {exc}')
    if opts.flush_interval <= 0 or opts.polling_interval <= 0 or opts.qos_depth <= 0:
        p.error('--flush-interval, --polling-interval and --qos-depth must be positive')
    if opts.output is None:
        opts.output = time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
    opts.output = Path(opts.output).absolute()
    return opts


def _bag_qos(q) -> Qos:
    """
    Convert an rclpy QoSProfile to a rosbags Qos.

    The offered_qos_profiles of the bag's metadata.
    """
    def span(d):
        sec, nsec = divmod(d.nanoseconds, 1_000_000_000)
        return QosTime(sec, nsec)
    return Qos(QosHistory(int(q.history)), q.depth, QosReliability(int(q.reliability)),
               QosDurability(int(q.durability)), span(q.deadline), span(q.lifespan),
               QosLiveliness(int(q.liveliness)), span(q.liveliness_lease_duration),
               bool(q.avoid_ros_namespace_conventions))


NODE_NAME = 'needle_recorder'
#: messages taken from one topic's queue per callback, beyond the one the executor hands over
TAKE_BATCH = 100


class _Topic:
    __slots__ = ('name', 'msgtype', 'connection', 'subscription', 'header_stamp', 'count')

    def __init__(self, name, msgtype, connection, header_stamp):
        self.name, self.msgtype, self.connection = name, msgtype, connection
        self.header_stamp = header_stamp
        self.subscription = None
        self.count = 0


class Recorder(Node):
    """Subscribes to the chosen topics as they appear and writes their CDR bytes to a bag."""

    def __init__(self, opts):
        super().__init__(NODE_NAME, enable_rosout=False, start_parameter_services=False)
        self.opts = opts
        self.registry = TypeRegistry()
        self.writer = Rosbag2Writer(opts.output, version=9, storage_plugin=STORAGES[opts.storage])
        self.writer.open()
        self._mcap = opts.storage == 'mcap'
        self._unflushed = 0         # [bytes] of messages written since the last flush
        self.topics = {}
        self._skipped = set()
        self.total = 0
        self.started = time.monotonic()
        self.closing = False
        self.reliability = RELIABILITY.get(opts.qos_reliability)
        _log(f'recording to {opts.output} ({opts.storage})')
        self._poll()
        self.create_timer(opts.polling_interval / 1000.0, self._poll)
        self.create_timer(opts.flush_interval, self._flush)

    # --- which topics -------------------------------------------------------------------
    def _wanted(self, name) -> bool:
        o = self.opts
        if name in o.topics:
            return True
        if is_hidden(name) and not o.include_hidden_topics:
            return False
        if o.exclude is not None and o.exclude.search(name):
            return False
        return o.record_all or bool(o.regex is not None and o.regex.search(name))

    def _poll(self):
        if self.closing:
            return
        for name, types in self.get_topic_names_and_types():
            if name in self.topics or name in self._skipped:
                continue
            if not self._wanted(name):
                self._skipped.add(name)
                continue
            me = (self.get_name(), self.get_namespace())
            publishers = [p for p in self.get_publishers_info_by_topic(name)
                          if (p.node_name, p.node_namespace) != me]
            if not publishers and not self.opts.include_unpublished_topics:
                continue        # maybe later
            self._subscribe(name, types, publishers)

    def _subscribe(self, name, types, publishers):
        if len(types) > 1:
            _log(f'warning: {name} has several types {types}; recording {types[0]}')
        try:
            msgtype = self.registry.ensure(types[0])
            msgdef, digest = self.registry.message_definition(msgtype)
            cls = import_message_class(msgtype)
        # UnknownType, a bad name, an odd definition: skip this topic only
        except Exception as exc:
            _log(f'warning: not recording {name}: {exc}')
            self._skipped.add(name)
            return
        while self.registry.warnings:
            _log('warning: ' + self.registry.warnings.pop(0))
        offered = {str(p.topic_type_hash) for p in publishers if p.topic_type_hash.version > 0}
        if offered - {digest}:
            _log(f'warning: {name}: publishers offer type hash {", ".join(sorted(offered))}; '
                 f'the installed {msgtype} hashes to {digest}, which the bag keeps with its '
                 'definition')
        connection = self.writer.add_connection(
            name, msgtype, msgdef=msgdef, rihs01=digest,
            offered_qos_profiles=[_bag_qos(p.qos_profile) for p in publishers])
        topic = _Topic(name, msgtype, connection,
                       self.opts.use_header_stamp and self.registry.header_first(msgtype))
        qos = adapted_qos(publishers, self.opts.qos_depth, self.reliability)
        topic.subscription = self.create_subscription(
            cls, name, lambda data, info: self._on_message(topic, data, info), qos, raw=True)
        self.topics[name] = topic
        _log(f'subscribed to {name} [{msgtype}] ({qos.reliability.name.lower()}, '
             f'{qos.durability.name.lower()}, depth {qos.depth})')

    # --- writing ------------------------------------------------------------------------
    def _on_message(self, topic, data, info):
        """
        Write the message, then those queued behind it on its topic (up to TAKE_BATCH).

        The executor takes one message per topic per wait: a topic faster than the loop
        goes round (tf, from two publishers, under a loaded host) would fill its queue and
        lose its oldest messages.
        """
        self._write(topic, data, info)
        sub = topic.subscription
        for _ in range(TAKE_BATCH):
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                break
            self._write(topic, *taken)

    def _write(self, topic, data, info):
        stamp = header_stamp_ns(data) if topic.header_stamp else None
        if not stamp:
            stamp = info.get('received_timestamp') or time.time_ns()
        self.writer.write(topic.connection, stamp, data)
        topic.count += 1
        self.total += 1
        self._unflushed += len(data)
        if self._mcap and self._unflushed >= self.opts.max_chunk_size:
            self._flush()

    def _flush(self):
        flush(self.writer, self.opts.fsync)
        self._unflushed = 0

    # --- ending -------------------------------------------------------------------------
    def finish(self, executor, drain=0.5, quiet=0.05):
        """
        Take what has already arrived, then close.

        Up to DRAIN s, until QUIET s without a message.
        """
        self.closing = True
        now = time.monotonic()
        end, last = now + drain, now
        while now < end:
            before = self.total
            executor.spin_once(timeout_sec=0.01)
            now = time.monotonic()
            if self.total != before:
                last = now
            elif now - last > quiet:
                break
        for topic in self.topics.values():
            self.destroy_subscription(topic.subscription)
        self.writer.close()
        seconds = time.monotonic() - self.started
        _log(f'closed {self.opts.output}: {self.total} messages on {len(self.topics)} topics '
             f'in {seconds:.1f} s')
        width = max((len(t.name) for t in self.topics.values()), default=0)
        for topic in sorted(self.topics.values(), key=lambda t: t.name):
            print(f'  {topic.name:<{width}}  {topic.count:>8}  {topic.msgtype}', flush=True)


def main(argv=None):
    full, own = split_ros_args(argv)
    opts = parse_args(own)
    if opts.output.exists():
        print(f'record: output {opts.output} exists already, not overwriting', file=sys.stderr)
        sys.exit(2)
    sys.exit(run_tool(lambda: Recorder(opts), full))


if __name__ == '__main__':
    main()
