"""
Message types by name: installed interface definitions -> a rosbags typestore, and message classes.

A bag is only self-describing when it carries the complete definition of every
type it holds (the message and everything nested in it). ``TypeRegistry``
builds those definitions from what is installed on this machine -- the
``share/PKG/msg/*.msg`` files (and ``.action`` / ``.srv`` files for the types
rosidl derives from them: ``Steer_Goal``, ``Steer_FeedbackMessage``, ...)
under every prefix of ``AMENT_PREFIX_PATH`` -- and falls back to rosbags'
built-in ROS 2 Jazzy store for a type that is not installed. The installed
definition wins because it is the one the publisher was built from.

``import_message_class('pkg/msg/Name')`` imports the rosidl Python class with
importlib (``rosidl_runtime_py.utilities.get_message`` is not available here).

No rclpy import.
"""
import importlib
import json
import os
from pathlib import Path
import struct
import sys

from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from rosbags.typesys.base import Nodetype

# Fields rosidl adds to the types it derives from an .action / .srv file.
_UUID = (Nodetype.NAME, 'unique_identifier_msgs/msg/UUID')
_TIME = (Nodetype.NAME, 'builtin_interfaces/msg/Time')
_EVENT_INFO = (Nodetype.NAME, 'service_msgs/msg/ServiceEventInfo')


class UnknownType(LookupError):
    """No definition of a message type is installed or built in."""


def split_type_name(name: str):
    """'pkg/msg/Name' or 'pkg/Name' -> ('pkg', 'msg', 'Name')."""
    parts = name.strip().strip('/').split('/')
    if len(parts) == 2:
        parts.insert(1, 'msg')
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"invalid type name {name!r}: expected 'pkg/msg/Name'")
    return tuple(parts)


def normalize_type_name(name: str) -> str:
    """'pkg/Name' -> 'pkg/msg/Name'."""
    return '/'.join(split_type_name(name))


def ament_prefixes():
    """Install prefixes from AMENT_PREFIX_PATH, in order."""
    return [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]


def interface_file(pkg: str, kind: str, stem: str, ext: str):
    """Path of share/PKG/KIND/STEM.EXT in the first prefix that has it, else None."""
    for prefix in ament_prefixes():
        path = prefix / 'share' / pkg / kind / f'{stem}.{ext}'
        if path.is_file():
            return path
    return None


def _sections(text: str):
    """Split an .action / .srv text at its '---' lines."""
    out, cur = [], []
    for line in text.splitlines():
        if line.strip() == '---':
            out.append('\n'.join(cur))
            cur = []
        else:
            cur.append(line)
    out.append('\n'.join(cur))
    return out


def _parse_section(text: str, pkg: str, name: str):
    """(consts, fields) of one section; relative type names resolve within PKG's msg."""
    parsed = get_types_from_msg(text, f'{pkg}/msg/{name}')
    return parsed[f'{pkg}/msg/{name}']


def _event_fields(prefix):
    """Fields of a service's introspection event type (prefix 'pkg/srv/Name_')."""
    return [
        ('info', _EVENT_INFO),
        ('request', (Nodetype.SEQUENCE, ((Nodetype.NAME, prefix + 'Request'), 1))),
        ('response', (Nodetype.SEQUENCE, ((Nodetype.NAME, prefix + 'Response'), 1))),
    ]


def installed_definitions(msgtype: str):
    """
    {type: (consts, fields)} for MSGTYPE from the installed interface files, or None.

    Handles pkg/msg/Name (.msg), pkg/action/Name_{Goal,Result,Feedback,FeedbackMessage,
    SendGoal_Request,SendGoal_Response,GetResult_Request,GetResult_Response,
    SendGoal_Event,GetResult_Event} (.action)
    and pkg/srv/Name_{Request,Response,Event} (.srv).
    """
    pkg, kind, name = split_type_name(msgtype)
    if kind == 'msg':
        path = interface_file(pkg, 'msg', name, 'msg')
        if path is None:
            return None
        return get_types_from_msg(path.read_text(), msgtype)
    base, _, part = name.partition('_')
    if not part:
        return None
    if kind == 'action':
        path = interface_file(pkg, 'action', base, 'action')
        if path is None:
            return None
        goal, result, feedback = (_sections(path.read_text()) + ['', '', ''])[:3]
        own = {'Goal': goal, 'Result': result, 'Feedback': feedback}
        full = f'{pkg}/action/{base}_'
        derived = {
            'FeedbackMessage': [('goal_id', _UUID),
                                ('feedback', (Nodetype.NAME, full + 'Feedback'))],
            'SendGoal_Request': [('goal_id', _UUID), ('goal', (Nodetype.NAME, full + 'Goal'))],
            'SendGoal_Response': [('accepted', (Nodetype.BASE, ('bool', 0))), ('stamp', _TIME)],
            'GetResult_Request': [('goal_id', _UUID)],
            'GetResult_Response': [('status', (Nodetype.BASE, ('int8', 0))),
                                   ('result', (Nodetype.NAME, full + 'Result'))],
            'SendGoal_Event': _event_fields(full + 'SendGoal_'),
            'GetResult_Event': _event_fields(full + 'GetResult_'),
        }
        if part in own:
            return {msgtype: _parse_section(own[part], pkg, name)}
        if part in derived:
            return {msgtype: ([], derived[part])}
        return None
    if kind == 'srv':
        path = interface_file(pkg, 'srv', base, 'srv')
        if path is None:
            return None
        request, response = (_sections(path.read_text()) + ['', ''])[:2]
        full = f'{pkg}/srv/{base}_'
        if part == 'Request':
            return {msgtype: _parse_section(request, pkg, name)}
        if part == 'Response':
            return {msgtype: _parse_section(response, pkg, name)}
        if part == 'Event':
            return {msgtype: ([], _event_fields(full))}
    return None


def _referenced_types(fields):
    for _, desc in fields:
        node, arg = desc
        if node in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            node, arg = arg[0]
        if node == Nodetype.NAME:
            yield arg


def _short(msgtype: str) -> str:
    """
    'pkg/msg/Name' -> 'pkg/Name', as nested types are named in a ros2msg definition.

    Types rosidl derives from an action or service keep their full name
    ('pkg/action/Steer_Feedback'): rosbags then resolves them to the same types (and
    its reader's hash check passes), where 'pkg/Steer_Feedback' would mean a pkg/msg type.
    """
    pkg, kind, name = split_type_name(msgtype)
    return f'{pkg}/{name}' if kind == 'msg' else msgtype


def installed_type_hash(msgtype: str):
    """RIHS01 hash rosidl computed for MSGTYPE (share/PKG/KIND/NAME.json), or None."""
    pkg, kind, name = split_type_name(msgtype)
    stem = name if kind == 'msg' else name.partition('_')[0]
    path = interface_file(pkg, kind, stem, 'json')
    if path is None:
        return None
    try:
        hashes = json.loads(path.read_text()).get('type_hashes', [])
    except (OSError, ValueError):
        return None
    for entry in hashes:
        if entry.get('type_name') == msgtype:
            return entry.get('hash_string')
    return None


class TypeRegistry:
    """A rosbags typestore filled on demand with complete, installed type definitions."""

    def __init__(self):
        self.store = get_typestore(Stores.EMPTY)
        self._builtin = None
        self.sources = {}   # type -> 'installed' | 'rosbags'
        self.warnings = []

    def _builtin_store(self):
        if self._builtin is None:
            self._builtin = get_typestore(Stores.ROS2_JAZZY)
        return self._builtin

    def ensure(self, msgtype: str) -> str:
        """
        Register MSGTYPE and every type it nests; return its normalised name.

        Raises UnknownType (and registers nothing) when a definition is missing.
        """
        msgtype = normalize_type_name(msgtype)
        found, sources = {}, {}
        pending = [msgtype]
        while pending:
            name = pending.pop()
            if name in self.store.fielddefs or name in found:
                continue
            defs = installed_definitions(name)
            source = 'installed'
            if defs is None:
                builtin = self._builtin_store()
                if name not in builtin.fielddefs:
                    raise UnknownType(f'no definition of {name} is installed (AMENT_PREFIX_PATH) '
                                      f'or known to rosbags')
                defs = {name: builtin.fielddefs[name]}
                source = 'rosbags'
            found.update(defs)
            for typ, (_, fields) in defs.items():
                sources[typ] = source
                pending.extend(_referenced_types(fields))
        if found:
            self.store.register(found)
            self.sources.update(sources)
        return msgtype

    def message_definition(self, msgtype: str):
        """
        (ros2msg text with all nested definitions, RIHS01 type hash).

        The text is the concatenated form rosbag2 stores (the type, then each nested
        type after a '=' * 80 line and 'MSG: pkg/Name'; see _short for the nested types
        of actions and services).

        The hash is computed from exactly the definitions in the text, so that the two
        always agree (rosbags' AnyReader checks that). It equals rosidl's hash
        (share/PKG/KIND/NAME.json) whenever the installed files are consistent; a
        difference is reported in ``self.warnings``. rosbags hashes 'char' fields
        differently from rosidl, so for a type holding one the installed hash is used.
        """
        msgtype = self.ensure(msgtype)
        nested = {}
        text = self._definition_text(msgtype, nested)
        parts = [text] + [f"{'=' * 80}\nMSG: {_short(name)}\n{body}"
                          for name, body in nested.items()]
        installed = installed_type_hash(msgtype)
        if installed and any(self._has_char(t) for t in [msgtype, *nested]):
            return ''.join(parts), installed
        digest = self.store.hash_rihs01(msgtype)
        if installed and installed != digest:
            self.warnings.append(
                f'{msgtype}: the installed definition (.msg) and type hash (.json) disagree '
                f'({digest} != {installed}); is the workspace being rebuilt? The bag keeps the '
                f'definition it read and its hash')
        return ''.join(parts), digest

    def _has_char(self, typename) -> bool:
        for _, (node, arg) in self.store.fielddefs[typename][1]:
            if node in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                node, arg = arg[0]
            if node == Nodetype.BASE and arg[0] == 'char':
                return True
        return False

    def _definition_text(self, typename, nested):
        consts, fields = self.store.fielddefs[typename]
        lines = [f'{typ} {name}={value}' for name, typ, value in consts]
        for name, (node, arg) in fields:
            if name == 'structure_needs_at_least_one_member':
                continue
            suffix = ''
            if node in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                outer = node
                (node, arg), num = arg
                count = '' if num == 0 else (str(num) if outer == Nodetype.ARRAY else f'<={num}')
                suffix = f'[{count}]'
            if node == Nodetype.BASE:
                base, limit = arg
                typ = f'string<={limit}' if base == 'string' and limit else base
            else:
                if arg not in nested:
                    nested[arg] = ''
                    nested[arg] = self._definition_text(arg, nested)
                typ = _short(arg)
            lines.append(f'{typ}{suffix} {name}')
        lines.append('')
        return '\n'.join(lines)

    def header_first(self, msgtype: str) -> bool:
        """
        Return True when the type's first field is a std_msgs/Header.

        Its stamp then leads the CDR.
        """
        fields = self.store.fielddefs[self.ensure(msgtype)][1]
        return bool(fields) and fields[0][1] == (Nodetype.NAME, 'std_msgs/msg/Header')


def header_stamp_ns(cdr: bytes):
    """Header stamp [ns] of a CDR message whose first field is std_msgs/Header, else None."""
    if len(cdr) < 12:
        return None
    fmt = '<iI' if cdr[1] & 1 else '>iI'   # encapsulation 0x0001 = CDR little endian
    sec, nanosec = struct.unpack_from(fmt, cdr, 4)
    return sec * 1_000_000_000 + nanosec


def import_message_class(msgtype: str):
    """
    Return the rosidl Python class of 'pkg/msg/Name'.

    Also of pkg/action/Name_Part and pkg/srv/Name_Part.
    """
    pkg, kind, name = split_type_name(msgtype)
    try:
        module = importlib.import_module(f'{pkg}.{kind}')
    except ImportError as exc:
        raise UnknownType(f'cannot import {pkg}.{kind} for {msgtype}: {exc}') from exc
    cls = getattr(module, name, None)
    if cls is None and '_' in name:
        base = getattr(module, name.partition('_')[0], None)
        if base is not None:
            cls = getattr(sys.modules[base.__module__], name, None)
    if cls is None:
        raise UnknownType(f'{pkg}.{kind} has no message {name}')
    return cls
