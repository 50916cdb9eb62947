"""
calibrate_curvature: the needle's path curvature from an insertion without rotation (Sec. IX-A).

    calibrate_curvature BAG [--write FILE]          # fit the tracker samples of a recorded bag
    calibrate_curvature --run [--depth 0.08] [--plant table1] [--write FILE]

``--run`` records a straight insertion against the sim plant: the graph
without the controller (sim_plant, needle_tracker, robot_driver,
needle_estimator), commands u1 = speed, u2 = 0 published here. The fit
(needle_estimator's plane then circle fit) uses the visible tracker samples
once the tip has moved. Prints the radius, k and the RMS residual.

The same insertion gives the bevel offset (the registration's phi0, Sec. IX-B):
in the tracker's own frame (``/tracker/raw_sample``) the needle at rest
before the insertion gives the tangent, the fitted circle's centre the
direction the needle bends, and the rotation joint (``/joint_states``)
the angle it bent at; ``needle_tracker.registration.bevel_offset`` turns
those into phi0. Without raw samples in the bag no bevel offset is fitted.

``--write FILE`` puts k into the estimator's parameter file FILE
(``curvature``: its line is updated, or the file is created with it);
``--write`` alone writes the user's override file
``~/.config/needle_steering/needle_estimator.yaml`` (:func:`default_output`),
which bring-up reads after the profile. ``--write-bevel FILE`` likewise puts
phi0 into the tracker's file (``bevel_offset``; alone:
``~/.config/needle_steering/needle_tracker.yaml``). The installed and
tracked configs are never written.
"""
import argparse
import os
from pathlib import Path
import re
import sys
import time

from needle_bringup import description, profiles
from needle_common import topics
from needle_common.conversions import xyz
from needle_common.qos import COMMAND
from needle_estimator.curvature_calibration import calibrate_curvature
from needle_steering_msgs.msg import NeedleCommand
from needle_tracker.registration import bevel_offset
import numpy as np
from sim_plant.can_server import free_port, url
import yaml

from .background_node import BackgroundNode
from .experiment_config import load
from .graph import Graph, write_params
from .run_experiment import experiment_path
from .trial_analysis import read_bag

MOVED = 0.5e-3   # m from the first sample: the insertion has started
OUTLIER = 3.0    # samples farther from the first fit than this many RMS residuals are dropped
AT_REST = 0.1e-3   # m from the first sample: still at rest before the insertion


def circle_distances(fit, points):
    """3-D distance of each point from the fitted circle [m]."""
    d = points - fit.center
    off_plane = d @ fit.normal
    in_plane = np.linalg.norm(d - np.outer(off_plane, fit.normal), axis=1)
    return np.hypot(in_plane - fit.radius, off_plane)


def fit_samples(samples, what):
    """
    (CurvatureFit, inliers, positions at rest, tangents at rest) of tracker samples.

    Fits the visible samples once the tip moved, drops those farther than OUTLIER
    times the RMS residual from the circle (the tracker's occasional outliers),
    and fits again.
    """
    visible = [s for s in samples if s.visible]
    p = np.array([xyz(s.position) for s in visible])
    if len(p) < 10:
        raise ValueError(f'{what}: {len(p)} visible tracker samples; need at least 10')
    moved = np.linalg.norm(p - p[0], axis=1)
    start = int(np.argmax(moved > MOVED))
    rest = [i for i in range(start) if moved[i] < AT_REST] or [0]
    tangents = np.array([xyz(visible[i].tangent) for i in rest])
    fit = calibrate_curvature(p[start:])
    inliers = p[start:][circle_distances(fit, p[start:]) <= OUTLIER * fit.rms_residual]
    return calibrate_curvature(inliers), len(inliers), p[rest], tangents


def fit_bag(bag_path):
    """
    Return (CurvatureFit, inliers) of the bag's tracker samples, and the bevel offset.

    The bevel offset phi0 [rad] comes from the raw samples and the rotation joint (None without
    raw samples).
    """
    bag = read_bag(bag_path,
                   (topics.TRACKER_SAMPLE, topics.TRACKER_RAW_SAMPLE, topics.JOINT_STATES))
    fit, n, _, _ = fit_samples(bag[topics.TRACKER_SAMPLE], bag_path)
    if not bag[topics.TRACKER_RAW_SAMPLE]:
        return fit, n, None
    raw, _, rest, tangents = fit_samples(bag[topics.TRACKER_RAW_SAMPLE], bag_path)
    tangent = tangents.mean(axis=0)
    tangent /= np.linalg.norm(tangent)
    bend = raw.center - rest.mean(axis=0)
    bend -= (bend @ tangent) * tangent
    joints = [m for m in bag[topics.JOINT_STATES] if topics.ROTATION_JOINT in m.name]
    if not joints:
        raise ValueError(f'{bag_path}: no {topics.ROTATION_JOINT} joint on {topics.JOINT_STATES}')
    theta = float(np.mean([m.position[list(m.name).index(topics.ROTATION_JOINT)] for m in joints]))
    return fit, n, bevel_offset(tangent, bend / np.linalg.norm(bend), theta)


def record_straight_insertion(out: Path, plant: dict, depth, speed, domain_id) -> Path:
    """
    Run the graph without the controller and insert ``depth`` m at ``speed`` m/s.

    No rotation.
    """
    port = free_port()
    params = write_params(out / 'params', {'sim_plant': dict(plant, **{'can.port': port}),
                                           'robot_driver': {'bus.channel': url(port)}})
    nodes = [s.package for s in description.nodes('sim') if s.package != 'needle_controller']
    graph = Graph(params, domain_id, out / 'logs', bag=out / 'bag', nodes=nodes)
    probe = BackgroundNode('curvature_calibration', domain_id)
    pub = probe.node.create_publisher(NeedleCommand, topics.NEEDLE_COMMAND, COMMAND)

    def command(u1):
        msg = NeedleCommand(u1=u1, u2=0.0)
        msg.header.stamp = probe.node.get_clock().now().to_msg()
        msg.header.frame_id = topics.TIP_FRAME
        pub.publish(msg)
    try:
        end = time.monotonic() + 30
        while pub.get_subscription_count() < 2 and time.monotonic() < end:   # driver and estimator
            time.sleep(0.05)
        time.sleep(1.0)
        stop = time.monotonic() + depth / speed
        while time.monotonic() < stop:
            command(speed)
            time.sleep(0.02)
        for _ in range(10):
            command(0.0)
            time.sleep(0.02)
    finally:
        probe.close()
        graph.stop()
    return out / 'bag'


def default_output(package: str = 'needle_estimator') -> Path:
    """Return the user's override file of ``package`` in the user configuration directory."""
    return profiles.user_config_dir() / f'{package}.yaml'


def write_parameter(path: Path, package: str, key: str, value: float, unit: str, note: str):
    """
    Set the top-level parameter ``key`` of ``package`` in the file ``path``.

    Its other lines and comments are kept; a missing file is created holding only it. Refuses
    the installed profiles.
    """
    path = Path(path)
    if path.resolve().is_relative_to(profiles.config_dir().resolve()):
        raise ValueError(f'{path}: an installed profile file; name a file of your own')
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(f'{package}:\n  ros__parameters:\n    {key}: 0.0  #\n')
    line = re.compile(rf'^(    {re.escape(key)}:\s*)([^#\n]*)#?.*$', re.M)
    text = f'{value:.6g}'
    text, n = line.subn(lambda m: f'{m[1]}{text}{" " * max(1, len(m[2]) - len(text))}'
                                  f'# [{unit}] calibrate_curvature: {note}', path.read_text(),
                        count=1)
    if n != 1:
        raise ValueError(f'{path}: no {key} line to update')
    if yaml.safe_load(text)[package]['ros__parameters'][key] != float(f'{value:.6g}'):
        raise ValueError(f'{path}: {key} not written')
    path.write_text(text)


def main(argv=None):
    ap = argparse.ArgumentParser(prog='calibrate_curvature', description=__doc__.split('\n\n')[0])
    ap.add_argument('bag', nargs='?', type=Path, help='a recorded bag (without --run)')
    ap.add_argument('--run', action='store_true',
                    help='record a straight insertion against the sim plant')
    ap.add_argument('--plant', default='table1',
                    help='experiment whose plant settings to use with --run')
    ap.add_argument('--depth', type=float, default=0.08, help='insertion depth [m] (--run)')
    ap.add_argument('--speed', type=float, default=0.005, help='insertion speed [m/s] (--run)')
    ap.add_argument('--out', type=Path, default=Path('/tmp/curvature_calibration'))
    ap.add_argument('--write', type=Path, nargs='?', const=default_output(),
                    help='estimator parameter file to update or create (default %(const)s)')
    ap.add_argument('--write-bevel', type=Path, nargs='?', const=default_output('needle_tracker'),
                    help='tracker parameter file to put the bevel offset in (default %(const)s)')
    ap.add_argument('--domain', type=int,
                    default=int(os.environ.get('ROS_DOMAIN_ID', '0') or 0) or 44)
    args = ap.parse_args(argv)
    if args.run == (args.bag is not None):
        sys.exit('calibrate_curvature: give a BAG or --run')
    bag = args.bag
    if args.run:
        plant = load(experiment_path(args.plant)).plant
        bag = record_straight_insertion(args.out, plant, args.depth, args.speed, args.domain)
    fit, n, phi0 = fit_bag(bag)
    print(f'curvature calibration from {bag}: {n} samples; radius {fit.radius * 1e3:.2f} mm, '
          f'k = {fit.curvature:.4f} 1/m, RMS residual {fit.rms_residual * 1e3:.3f} mm '
          f'(plane {fit.plane_rms * 1e3:.3f} mm)')
    if phi0 is not None:
        print(f'bevel offset phi0 = {phi0:.4f} rad ({np.degrees(phi0):.2f} deg)')
    if args.write:
        write_parameter(args.write, 'needle_estimator', 'curvature', fit.curvature, '1/m',
                        f'radius {fit.radius * 1e3:.2f} mm from {bag}')
        print(f'wrote curvature {fit.curvature:.4f} 1/m to {args.write}')
    if args.write_bevel:
        if phi0 is None:
            sys.exit(f'calibrate_curvature: {bag} has no {topics.TRACKER_RAW_SAMPLE}: no bevel '
                     'offset')
        write_parameter(args.write_bevel, 'needle_tracker', 'bevel_offset', phi0, 'rad',
                        f'from {bag}')
        print(f'wrote bevel offset {phi0:.4f} rad to {args.write_bevel}')
    return 0
