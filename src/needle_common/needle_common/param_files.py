"""
Parameter files and ``-p`` rules checked whole against a node's names, without ROS.

ROS hands a node only the parameters it declares and drops the rest without a
word, so a misspelled key, a wrong node name or an empty file would start the
node on its defaults. :func:`check_arguments` reads the node's arguments as
rcl does (``--ros-args ... [--]``: ``--params-file FILE``, ``-p/--param
[NODE:]NAME:=VALUE``, the ``__node``/``__name`` and ``__ns`` remaps) and
raises one :class:`ConfigError` listing every problem, each naming the file
and line, or the rule:

- a file that cannot be read, or is not valid YAML (line and column);
- an empty file (nothing but comments), unless ``NEEDLE_ALLOW_EMPTY_PARAMS=1``
  asks for a start on the defaults;
- a file with no section for this node: it names the sections found, the
  nearest to the node's name, and the names a section may have;
- a key that is neither a node name nor ``ros__parameters``, and
  ``ros__parameters`` that is not a mapping;
- in every section for this node, a parameter the node does not declare
  (nested keys join with dots, as ROS flattens them), with the nearest
  declared name, and a key given twice in one mapping.

A section matches as rclpy matches it: the node's fully qualified name, with
or without the leading '/', where '/*' stands for one namespace token and
'/**' for any number (``/**`` is every node). Node sections nest
(``ns: node: ros__parameters:``) and join with '/'. Sections for other nodes
are ignored once the file has one for this node, so one file may serve
several nodes; the keys of a wildcard section are checked like the others,
as this node receives them all. Values are left to ROS and to
:func:`param_spec.validate`.
"""
import copy
import difflib
import re
from typing import Iterable, List, NamedTuple, Optional

import yaml

from .param_spec import ConfigError

#: Parameters every rclpy node (plain or lifecycle) declares itself.
ROS_DECLARED = ('use_sim_time', 'start_type_description_service')

#: Environment variable that, set to 1, lets an empty parameter file through.
ALLOW_EMPTY_ENV = 'NEEDLE_ALLOW_EMPTY_PARAMS'

PARAMS_KEY = 'ros__parameters'

_VALUE_FLAGS = {'--params-file', '-p', '--param', '-r', '--remap', '-e', '--enclave',
                '--log-level', '--log-file-name', '--log-config-file'}


class RosArguments(NamedTuple):
    """What of a node's ROS arguments concerns its parameters."""

    params_files: List[str]
    param_rules: List[str]
    remaps: List[str]


def ros_arguments(argv: Iterable[str]) -> RosArguments:
    """Collect the ``--params-file``, ``-p`` and ``-r`` values inside ``--ros-args ... [--]``."""
    out = RosArguments([], [], [])
    lists = {'--params-file': out.params_files, '-p': out.param_rules, '--param': out.param_rules,
             '-r': out.remaps, '--remap': out.remaps}
    inside, flag = False, None
    for token in argv:
        if flag is not None:
            target = lists.get(flag)
            if target is not None:
                target.append(token)
            flag = None
        elif token == '--ros-args':
            inside = True
        elif inside and token == '--':
            inside = False
        elif inside and token in _VALUE_FLAGS:
            flag = token
    return out


def fully_qualified_name(node_name: str, remaps: Iterable[str]) -> str:
    """Return '/namespace/name' of the node after the ``__node``/``__name`` and ``__ns`` remaps."""
    name, namespace = node_name, '/'
    found = set()
    for rule in remaps:
        lhs, sep, rhs = rule.partition(':=')
        target, _, key = lhs.rpartition(':')
        if not sep or target not in ('', node_name):
            continue
        if key in ('__node', '__name') and 'name' not in found:
            name = rhs
            found.add('name')
        elif key == '__ns' and 'ns' not in found:
            namespace = rhs
            found.add('ns')
    return '/' + '/'.join(p for p in (namespace.strip('/'), name) if p)


def section_matches(section: str, fqn: str) -> bool:
    """Whether a params-file section name applies to the node ``fqn``, as rclpy decides."""
    if not section.startswith('/'):
        section = '/' + section
    parts = re.split(r'(/\*\*|/\*)', section)
    regex = ''.join({'/**': r'(/\w+)*', '/*': r'(/\w+)'}.get(p, re.escape(p)) for p in parts)
    return re.fullmatch(regex, fqn) is not None


def _nearest(word: str, names: Iterable[str], cutoff: float = 0.6) -> Optional[str]:
    close = difflib.get_close_matches(word, sorted(names), n=1, cutoff=cutoff)
    return close[0] if close else None


def _unknown(key: str, names: set, node: str) -> str:
    group = sorted(n for n in names if n.startswith(key + '.'))
    if group:
        shown = ', '.join(group[:4]) + (', ...' if len(group) > 4 else '')
        return f"'{key}' is a group of parameters of {node} ({shown}), not one parameter"
    near = _nearest(key, names)
    hint = f"; did you mean '{near}'?" if near else ''
    return f"unknown parameter '{key}' of {node}{hint}"


def _line(node: yaml.Node) -> int:
    return node.start_mark.line + 1


class _FileCheck:
    """The problems of one parameter file for the node ``fqn`` with parameter ``names``."""

    def __init__(self, path: str, fqn: str, names: set):
        self.path, self.fqn, self.names = path, fqn, names
        self.problems = []              # (line or 0, text)
        self.sections = []              # (section name, ros__parameters node, line of the name)

    def add(self, line: Optional[int], text: str) -> None:
        where = self.path if line is None else f'{self.path}:{line}'
        self.problems.append((line or 0, f'{where}: {text}'))

    def keys(self, mapping: yaml.MappingNode):
        """(key, key node, value node) of a mapping; a key given twice is a problem."""
        seen = {}
        for key_node, value in mapping.value:
            if not isinstance(key_node, yaml.ScalarNode):
                self.add(_line(key_node), 'a key must be a plain name')
                continue
            key = key_node.value
            if key in seen:
                self.add(_line(key_node), f"'{key}' given twice (first at line {seen[key]})")
                continue
            seen[key] = _line(key_node)
            yield key, key_node, value

    def find_sections(self, mapping: yaml.MappingNode, path: tuple = (), line: int = 0) -> None:
        for key, key_node, value in self.keys(mapping):
            if key == PARAMS_KEY and path:
                self.sections.append((re.sub('/+', '/', '/'.join(path)), value, line))
            elif key == PARAMS_KEY:
                self.add(_line(key_node), f"'{PARAMS_KEY}' needs a node name above it")
            elif isinstance(value, yaml.MappingNode) and value.value:
                self.find_sections(value, path + (key,), _line(key_node))
            elif path and not isinstance(value, yaml.MappingNode):
                self.add(_line(key_node), f"'{key}' under '{'/'.join(path)}' is not under "
                         f"'{PARAMS_KEY}' (expected NODE_NAME: {PARAMS_KEY}: NAME: VALUE)")
            else:
                self.add(_line(key_node), f"node '{key}' has no '{PARAMS_KEY}' mapping below it "
                         f'(expected NODE_NAME: {PARAMS_KEY}: NAME: VALUE)')

    def check_parameters(self, section: str, mapping: yaml.Node) -> None:
        if not isinstance(mapping, yaml.MappingNode):
            self.add(_line(mapping), f"'{PARAMS_KEY}' of '{section}' must map parameter names "
                     'to values')
            return
        self.check_names(mapping, '')

    def check_names(self, mapping: yaml.MappingNode, prefix: str) -> None:
        for key, key_node, value in self.keys(mapping):
            name = prefix + key
            if isinstance(value, yaml.MappingNode) and value.value:
                self.check_names(value, name + '.')
            elif name not in self.names:
                self.add(_line(key_node), _unknown(name, self.names, self.fqn))

    def run(self, allow_empty: bool) -> List[str]:
        self.check(allow_empty)
        return [text for _, text in sorted(self.problems, key=lambda p: p[0])]

    def check(self, allow_empty: bool) -> None:
        try:
            with open(self.path, encoding='utf-8') as f:
                text = f.read()
        except (OSError, UnicodeDecodeError) as exc:
            reason = getattr(exc, 'strerror', None) or exc
            self.add(None, f'cannot read the parameter file: {reason}')
            return
        try:
            root = yaml.compose(text, Loader=yaml.SafeLoader)
        except yaml.MarkedYAMLError as exc:
            mark, started = exc.problem_mark or exc.context_mark, exc.context_mark
            context = f' ({exc.context})' if exc.context else ''
            if exc.context and started and started.line != mark.line:
                context = f' ({exc.context} at line {started.line + 1})'
            where = f':{mark.line + 1}:{mark.column + 1}' if mark else ''
            text = f'{self.path}{where}: not valid YAML: {exc.problem}{context}'
            self.problems.append((0, text))
            return
        except yaml.YAMLError as exc:
            self.add(None, f'not valid YAML: {exc}')
            return
        if root is None or (isinstance(root, yaml.ScalarNode) and root.tag.endswith(':null')):
            if not allow_empty:
                self.add(None, f'empty parameter file: no parameters for {self.fqn} '
                         f'(set {ALLOW_EMPTY_ENV}=1 to start on the defaults)')
            return
        if not isinstance(root, yaml.MappingNode):
            self.add(_line(root), f'expected node sections (NODE_NAME: {PARAMS_KEY}: ...) '
                     'at the top')
            return
        self.find_sections(root)
        mine = [(name, node) for name, node, _ in self.sections if section_matches(name, self.fqn)]
        if not mine and not self.problems:
            self.add(None, self.no_section())
        for name, node in mine:
            self.check_parameters(name, node)

    def no_section(self) -> str:
        node = self.fqn.rsplit('/', 1)[1]
        found = ', '.join(f"'{name}' (line {line})" for name, _, line in self.sections) or 'none'
        near = _nearest(node, [name.lstrip('/') for name, _, _ in self.sections])
        hint = f"; did you mean '{node}' for '{near}'?" if near else ''
        return (f'no section for node {self.fqn}: sections found: {found}{hint} '
                f"(a section for it is named '{node}', '{self.fqn}' or '/**')")


def file_problems(path: str, fqn: str, names: Iterable[str],
                  allow_empty: bool = False) -> List[str]:
    """Every problem of the parameter file ``path`` for node ``fqn`` declaring ``names``."""
    return _FileCheck(str(path), fqn, set(names) | set(ROS_DECLARED)).run(allow_empty)


def rule_problems(rules: Iterable[str], node_name: str, fqn: str,
                  names: Iterable[str]) -> List[str]:
    """Every ``-p`` rule for this node that sets a parameter it does not declare."""
    known = set(names) | set(ROS_DECLARED)
    out = []
    for rule in rules:
        lhs, sep, _ = rule.partition(':=')
        target, _, name = lhs.rpartition(':')
        if sep and target in ('', node_name, fqn.rsplit('/', 1)[1]) and name not in known:
            out.append(f'--ros-args -p {rule}: {_unknown(name, known, fqn)}')
    return out


def check_arguments(argv: Iterable[str], node_name: str, names: Iterable[str],
                    allow_empty: bool = False) -> None:
    """
    Raise :class:`ConfigError` listing, one per line, every problem of the node's parameters.

    ``argv`` is the whole command line (as ``rclpy.init`` gets it), ``node_name``
    the name the node is created with, ``names`` the parameters it declares.
    """
    args = ros_arguments(argv)
    names = list(names)
    fqn = fully_qualified_name(node_name, args.remaps)
    problems = []
    for path in args.params_files:
        problems += file_problems(path, fqn, names, allow_empty)
    problems += rule_problems(args.param_rules, node_name, fqn, names)
    if problems:
        raise ConfigError('\n'.join(problems))


def merge(base: dict, extra: dict) -> dict:
    """``extra`` over ``base``, mapping by mapping, as ROS merges parameter files."""
    out = copy.deepcopy(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out
