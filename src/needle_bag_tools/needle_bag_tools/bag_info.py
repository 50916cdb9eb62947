"""
bag_info: a person-readable summary of a rosbag2 bag, like ``ros2 bag info``.

    bag_info BAG                  summary (BAG: the bag directory, or its .mcap / .db3 file)
    bag_info BAG --json           the same as JSON
    bag_info BAG --recover [-o OUT]
                                  copy what an unfinished bag (recorder killed) holds
                                  into a new finished bag OUT (default BAG_recovered)

A finished bag is read with rosbags' rosbag2 ``Reader`` (its metadata.yaml
and storage). A bag without metadata.yaml -- the recorder was killed before
it could finish it -- is summarised from its storage file alone
(``bag_recovery.scan_bag``) and flagged UNFINISHED. Pure: no rclpy.
"""
import argparse
import json
from pathlib import Path
import sys
import time

from rosbags.rosbag2 import Reader
import yaml

from .bag_recovery import BagError, recover_bag, scan_bag, storage_file


def _bag_dir(path: Path) -> Path:
    path = Path(path)
    if path.is_file() and (path.parent / 'metadata.yaml').is_file():
        return path.parent
    return path


def bag_summary(path) -> dict:
    """Summary of the bag at PATH as plain data (see format_summary for the keys)."""
    bag = _bag_dir(Path(path))
    if not bag.exists():
        raise BagError(f'{path}: no such bag')
    meta_path = bag / 'metadata.yaml'
    if bag.is_dir() and meta_path.is_file():
        info = yaml.safe_load(meta_path.read_text())['rosbag2_bagfile_information']
        files = [bag / f for f in info.get('relative_file_paths', [])]
        with Reader(bag) as reader:
            topics = [{'name': c.topic, 'type': c.msgtype, 'count': c.msgcount,
                       'serialization_format': c.ext.serialization_format}
                      for c in reader.connections]
            total = reader.message_count
        start = int(info['starting_time']['nanoseconds_since_epoch'])
        duration = int(info['duration']['nanoseconds'])
        return {
            'path': str(bag), 'finished': True, 'note': '',
            'files': [f.name for f in files],
            'size_bytes': sum(f.stat().st_size for f in files if f.is_file()),
            'storage': info.get('storage_identifier', ''),
            'ros_distro': info.get('ros_distro', ''),
            'version': info.get('version'),
            'start_ns': start if total else 0, 'end_ns': start + duration if total else 0,
            'duration_ns': duration if total else 0,
            'message_count': total, 'topics': topics,
        }
    scan = scan_bag(bag)
    note = 'no metadata.yaml, the recording did not finish (recorder killed?)'
    if scan.note:
        note += '; ' + scan.note
    note += f'; counted from the storage file; recover with: bag_info {path} --recover'
    return {
        'path': str(bag), 'finished': False, 'note': note,
        'files': [scan.path.name], 'size_bytes': scan.file_bytes,
        'storage': scan.storage, 'ros_distro': '', 'version': None,
        'start_ns': scan.start_ns, 'end_ns': scan.end_ns,
        'duration_ns': scan.end_ns - scan.start_ns if scan.message_count else 0,
        'message_count': scan.message_count,
        'topics': [{'name': t.name, 'type': t.msgtype, 'count': t.count,
                    'serialization_format': t.serialization_format}
                   for t in scan.topics.values()],
    }


def _size(n: int) -> str:
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if n < 1024 or unit == 'GiB':
            return f'{n} {unit}' if unit == 'B' else f'{n:.1f} {unit}'
        n /= 1024
    return str(n)


def _stamp(ns: int) -> str:
    sec, frac = divmod(ns, 1_000_000_000)
    return (f"{time.strftime('%b %e %Y %H:%M:%S', time.localtime(sec))}.{frac:09d} "
            f'({sec}.{frac:09d})')


def format_summary(s: dict) -> str:
    """Format the summary as ``ros2 bag info`` lays it out."""
    pad = 19
    lines = [f"{'Path:':<{pad}}{s['path']}"]
    if not s['finished']:
        lines.append(f"{'Status:':<{pad}}UNFINISHED: {s['note']}")
    lines += [
        f"{'Files:':<{pad}}{', '.join(s['files'])}",
        f"{'Bag size:':<{pad}}{_size(s['size_bytes'])}",
        f"{'Storage id:':<{pad}}{s['storage']}",
        f"{'ROS Distro:':<{pad}}{s['ros_distro'] or '-'}",
        f"{'Duration:':<{pad}}{s['duration_ns'] / 1e9:.9f}s",
        f"{'Start:':<{pad}}{_stamp(s['start_ns'])}",
        f"{'End:':<{pad}}{_stamp(s['end_ns'])}",
        f"{'Messages:':<{pad}}{s['message_count']}",
    ]
    width = max((len(t['name']) for t in s['topics']), default=0)
    twidth = max((len(t['type']) for t in s['topics']), default=0)
    cwidth = max((len(str(t['count'])) for t in s['topics']), default=0)
    label = 'Topic information:'
    for i, t in enumerate(s['topics']):
        head = label if i == 0 else ''
        lines.append(f"{head:<{pad}}Topic: {t['name']:<{width}} | Type: {t['type']:<{twidth}} | "
                     f"Count: {t['count']:>{cwidth}} | Serialization Format: "
                     f"{t['serialization_format']}")
    if not s['topics']:
        lines.append(f'{label:<{pad}}')
    return '\n'.join(lines) + '\n'


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog='bag_info', description='Summarise a rosbag2 bag (like ros2 bag info); '
        'recover an unfinished one.')
    parser.add_argument('bag', help='bag directory (or its .mcap / .db3 file)')
    parser.add_argument('--json', action='store_true', help='print the summary as JSON')
    parser.add_argument('--recover', action='store_true',
                        help='copy the readable messages of an unfinished bag into a new finished '
                             'bag')
    parser.add_argument('-o', '--output',
                        help='with --recover: the new bag (default BAG_recovered)')
    args = parser.parse_args(argv)
    try:
        if args.recover:
            bag = _bag_dir(Path(args.bag))
            if bag.is_file():
                bag = bag.parent
            out = Path(args.output) if args.output else bag.with_name(bag.name + '_recovered')
            if out.exists():
                print(f'bag_info: {out} exists already, not overwriting', file=sys.stderr)
                return 2
            scan = recover_bag(bag, out)
            print(f'bag_info: recovered {scan.message_count} messages from {storage_file(bag)[0]} '
                  f'into {out}')
            print(format_summary(bag_summary(out)), end='')
            return 0
        summary = bag_summary(args.bag)
    except (BagError, OSError) as exc:
        print(f'bag_info: {exc}', file=sys.stderr)
        return 1
    except Exception as exc:    # rosbags ReaderError and friends: name the bag
        print(f'bag_info: {args.bag}: {type(exc).__name__}: {exc}', file=sys.stderr)
        return 1
    print(json.dumps(summary, indent=2) if args.json else format_summary(summary),
          end='\n' if args.json else '')
    return 0


if __name__ == '__main__':
    sys.exit(main())
