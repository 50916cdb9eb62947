"""
echo: print a topic's messages as YAML text, like ``ros2 topic echo``.

    echo TOPIC [TYPE] [--once] [--field a.b] [--rate HZ] [--qos-reliability reliable|best_effort]

TYPE ('pkg/msg/Name' or 'pkg/Name') is looked up in the graph when omitted:
echo waits for the topic to appear. Each message is printed as YAML (the
``msg_yaml.to_yaml`` walk over ``get_fields_and_field_types``) followed by a
'---' line. --field prints one field (a nested message, list or value);
--rate prints at most HZ messages per second (the others are dropped);
--once exits after the first message printed; --timeout S exits 1 when no
message was printed within S seconds. The subscription QoS adapts to the
publishers (reliable unless one is best effort, transient-local when all
are) unless --qos-reliability / --qos-durability say otherwise.
"""
import argparse
import os
import sys
import time

from rclpy.node import Node

from .cli_node import adapted_qos, DURABILITY, RELIABILITY, run_tool, split_ros_args
from .interface_types import import_message_class, normalize_type_name, UnknownType
from .msg_yaml import DEFAULT_TRUNCATE_LENGTH, get_field, to_yaml


def parse_args(args):
    p = argparse.ArgumentParser(prog='echo',
                                description="Print a topic's messages (like ros2 topic echo).")
    p.add_argument('topic', help='topic name')
    p.add_argument('type', nargs='?', help="message type 'pkg/msg/Name' (default: from the graph)")
    p.add_argument('--once', action='store_true', help='print the first message and exit')
    p.add_argument('--field', help="print only this field, e.g. 'pose.position' (like ros2 topic "
                                   'echo --field)')
    p.add_argument('--rate', type=float, metavar='HZ', help='print at most HZ messages per second')
    p.add_argument('--timeout', type=float, metavar='S',
                   help='exit 1 when no message was printed within S seconds')
    p.add_argument('--qos-reliability', choices=sorted(RELIABILITY),
                   help='default: adapted to the publishers')
    p.add_argument('--qos-durability', choices=sorted(DURABILITY),
                   help='default: adapted to the publishers')
    p.add_argument('--qos-depth', type=int, default=100,
                   help='subscription queue depth (default 100)')
    p.add_argument('--truncate-length', type=int, default=DEFAULT_TRUNCATE_LENGTH,
                   help=f'shorten longer strings and arrays (default {DEFAULT_TRUNCATE_LENGTH})')
    p.add_argument('--full-length', action='store_true', help='never shorten strings and arrays')
    p.add_argument('--no-arr', action='store_true', help='print arrays as their type and length')
    p.add_argument('--no-str', action='store_true', help='print strings as their length')
    p.add_argument('--flow-style', action='store_true', help='YAML flow style')
    opts = p.parse_args(args)
    opts.topic = opts.topic if opts.topic.startswith('/') else '/' + opts.topic
    if opts.rate is not None and opts.rate <= 0:
        p.error('--rate must be positive')
    if opts.type:
        try:
            opts.type = normalize_type_name(opts.type)
        except ValueError as exc:
            p.error(str(exc))
    return opts


class Echo(Node):
    def __init__(self, opts, out=sys.stdout):
        super().__init__(f'_echo_{os.getpid()}', enable_rosout=False,
                         start_parameter_services=False)
        self.opts = opts
        self.out = out
        self.done = False
        self.exit_code = 0
        self.printed = 0
        self.subscription = None
        self._last_print = None
        self._started = time.monotonic()
        self._warned = False
        self._try_subscribe()
        self._timer = self.create_timer(0.1, self._tick)

    def _stop(self, code, why=None):
        if why:
            print(f'echo: {why}', file=sys.stderr, flush=True)
        self.exit_code, self.done = code, True

    def _tick(self):
        if self.subscription is None:
            self._try_subscribe()
        if (self.opts.timeout is not None and self.printed == 0
                and time.monotonic() - self._started > self.opts.timeout):
            self._stop(1, f'no message on {self.opts.topic} within {self.opts.timeout} s')

    def _try_subscribe(self):
        o = self.opts
        graph = dict(self.get_topic_names_and_types())
        msgtype = o.type or (graph[o.topic][0] if o.topic in graph and graph[o.topic] else None)
        publishers = self.get_publishers_info_by_topic(o.topic)
        forced = o.qos_reliability and o.qos_durability
        if msgtype is None or (not publishers and not forced):
            if not self._warned and time.monotonic() - self._started > 1.0:
                print(f'echo: waiting for topic {o.topic} to be published...', file=sys.stderr,
                      flush=True)
                self._warned = True
            return
        try:
            cls = import_message_class(msgtype)
        except (UnknownType, ValueError) as exc:
            self._stop(1, str(exc))
            return
        qos = adapted_qos(publishers, o.qos_depth, RELIABILITY.get(o.qos_reliability),
                          DURABILITY.get(o.qos_durability))
        self.subscription = self.create_subscription(cls, o.topic, self._on_message, qos)

    def _on_message(self, msg):
        if self.done:
            return
        o = self.opts
        now = time.monotonic()
        if o.rate and self._last_print is not None and now - self._last_print < 1.0 / o.rate:
            return
        try:
            value = get_field(msg, o.field) if o.field else msg
        except ValueError as exc:
            self._stop(1, str(exc))
            return
        text = to_yaml(value, None if o.full_length else o.truncate_length,
                       o.no_arr, o.no_str, o.flow_style)
        try:
            self.out.write(text + '---\n')
            self.out.flush()
        except BrokenPipeError:      # e.g. piped into head
            self._stop(0)
            return
        self._last_print = now
        self.printed += 1
        if o.once:
            self._stop(0)


def main(argv=None):
    full, own = split_ros_args(argv)
    opts = parse_args(own)
    code = run_tool(lambda: Echo(opts), full)
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        pass
    sys.exit(code)


if __name__ == '__main__':
    main()
