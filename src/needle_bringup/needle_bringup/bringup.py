"""
bringup: start the whole graph of a profile, node by node, and keep it up.

    bringup sim|rig [OVERRIDES.yaml ...] [--nodes PKG,...] [--domain N] [--namespace NS]
                    [--ready-timeout S]

Starts the nodes of the graph description (``needle_bringup.description``)
for the profile, each a separate process (``ros2 run`` where it exists, else
the installed executable), in the description's order. Node PKG reads the
profile's files (installed ``config/PKG.yaml`` then ``config/PROFILE/PKG.yaml``)
then every override file that has a section for it, in the order given: later
values win. With ``--namespace NS`` every node starts in NS (``-r __ns:=NS``:
its topics, services and action under NS, so that two rigs share a domain),
reading those values merged into one file with a section for it there.
Waits until every node is ready (observed: CAN server listening,
drives enabled, estimator valid, controller matched) and says so; Ctrl-C or
SIGTERM stops every node (controller first); the nodes on the latency path run
with SCHED_FIFO where the system allows it (``scheduling``; the log says when
not); a node that exits takes the graph down, as a half graph must not keep
running. A rig start whose driver
values leave the rig's safety bounds (``rig_bounds``) is refused (exit 2).
"""

import argparse
import os
from pathlib import Path
import shutil
import signal
import sys
import tempfile
import time

from needle_common import topics
from needle_common.param_files import section_matches
import yaml

from . import description, profiles, rig_bounds, scheduling


def has_section(path: Path, package: str) -> bool:
    """Tell whether the file ``path`` has a section for node ``package`` (or every node)."""
    raw = yaml.safe_load(Path(path).read_text()) or {}
    return any(isinstance(key, str) and section_matches(key, '/' + package) for key in raw)


def node_files(profile: str, package: str, overrides, namespace: str = '/', folder=None) -> list:
    """
    List the files node ``package`` reads in ``profile`` with the user's ``overrides``.

    In a ``namespace`` other than the root: one file in ``folder``, their values merged in a
    section for the node there (the files' sections name it in the root).
    """
    mine = [o for o in overrides if has_section(o, package)]
    if namespace.strip('/'):
        return [profiles.node_file(folder, package, profiles.load(profile, package, mine),
                                   namespace)]
    return [*profiles.params_files(profile, package), *mine]


def say(line: str):
    """Print a line of bring-up's log."""
    print(f'bringup: {line}', flush=True)


def main(argv=None):
    """Entry point of ``bringup``."""
    from .launch import GraphProcesses

    ap = argparse.ArgumentParser(prog='bringup', description=__doc__.split('\n\n')[0])
    ap.add_argument('profile', choices=profiles.PROFILES)
    ap.add_argument(
        'overrides', nargs='*', type=Path, help='parameter files read after the profile'
    )
    ap.add_argument(
        '--nodes', help='only these packages, comma-separated (default: all of the profile)'
    )
    ap.add_argument('--domain', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', '0') or 0))
    ap.add_argument('--namespace', default='/',
                    help='start every node in this namespace (default the root)')
    ap.add_argument(
        '--ready-timeout',
        type=float,
        default=60.0,
        help='seconds each node may take to become ready (default %(default)s)',
    )
    args = ap.parse_args(argv)
    args.namespace = topics.namespace(args.namespace)
    for path in args.overrides:
        if not path.is_file():
            sys.exit(f'bringup: no override file {path}')
    only = args.nodes.split(',') if args.nodes else None
    specs = [s for s in description.nodes(args.profile) if only is None or s.package in only]
    if only and len(specs) != len(only):
        sys.exit(
            f'bringup: --nodes {args.nodes}: the {args.profile} profile has '
            f'{", ".join(s.package for s in description.nodes(args.profile))}'
        )
    if args.profile == 'rig' and any(s.package == 'robot_driver' for s in specs):
        driver = profiles.load(
            'rig', 'robot_driver', [o for o in args.overrides if has_section(o, 'robot_driver')]
        )
        problems = rig_bounds.violations(driver)
        if problems:
            print(
                'bringup: the rig profile leaves its safety bounds:\n  ' + '\n  '.join(problems),
                file=sys.stderr,
            )
            return 2
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    graph = None
    code = 0
    folder = tempfile.mkdtemp(prefix='bringup_') if args.namespace.strip('/') else None
    try:
        graph = GraphProcesses(
            args.profile,
            args.domain,
            only=only,
            ready_timeout=args.ready_timeout,
            params=lambda spec: node_files(args.profile, spec.package, args.overrides,
                                           args.namespace, folder),
            schedule=scheduling.apply,
            schedule_ready=scheduling.apply_ready,
            say=say,
            namespace=args.namespace,
        )
        say(f'graph ready ({args.profile} profile, ROS_DOMAIN_ID={args.domain}, namespace '
            f'{args.namespace}); Ctrl-C stops it')
        while not graph.dead():
            time.sleep(0.2)
        say(f'{", ".join(graph.dead())} exited; stopping the graph')
        code = 1
    except KeyboardInterrupt:
        say('stopping the graph')
    except (TimeoutError, RuntimeError) as exc:
        say(f'{exc}; stopping the graph')
        code = 1
    finally:
        if graph is not None:
            codes = graph.stop()
            say('exit codes ' + ', '.join(f'{k} {v}' for k, v in codes.items()))
        if folder is not None:
            shutil.rmtree(folder, ignore_errors=True)
    return code
