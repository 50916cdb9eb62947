"""calibrate_curvature: the needle's path curvature from an insertion without rotation (Sec. IX-A).

    calibrate_curvature BAG [--write FILE]          # fit the tracker samples of a recorded bag
    calibrate_curvature --run [--depth 0.08] [--plant table1] [--write FILE]

``--run`` records a straight insertion against the sim plant: the graph
without the controller (sim_plant, robot_driver, needle_estimator), commands
u1 = speed, u2 = 0 published here. The fit (needle_estimator's plane then
circle fit) uses the visible tracker samples once the tip has moved. Prints
the radius, k and the RMS residual. ``--write FILE`` puts k into the
estimator's parameter file FILE (``curvature``: its line is updated, or the
file is created with it); ``--write`` alone writes the user's override file
``~/.config/needle_steering/needle_estimator.yaml`` (:func:`default_output`),
which bring-up reads after the profile. The installed and tracked configs are
never written.
"""
import argparse
import os
import re
import sys
import time
from pathlib import Path

import numpy as np
import yaml
from needle_steering_msgs.msg import NeedleCommand

from needle_bringup import description, profiles
from needle_common import topics
from needle_common.conversions import sec_to_stamp, xyz
from needle_estimator.curvature_calibration import calibrate_curvature
from sim_plant.can_server import free_port, url

from .background_node import BackgroundNode
from .experiment_config import load
from .graph import Graph, write_params
from .run_experiment import experiment_path
from .trial_analysis import read_bag

MOVED = 0.5e-3   # m from the first sample: the insertion has started
OUTLIER = 3.0    # samples farther from the first fit than this many RMS residuals are dropped
CURVATURE_LINE = re.compile(r'^(\s+curvature:\s*)([^#\n]*)#?.*$', re.M)


def circle_distances(fit, points):
    """3-D distance of each point from the fitted circle [m]."""
    d = points - fit.center
    off_plane = d @ fit.normal
    in_plane = np.linalg.norm(d - np.outer(off_plane, fit.normal), axis=1)
    return np.hypot(in_plane - fit.radius, off_plane)


def fit_bag(bag_path):
    """CurvatureFit of the visible tracker samples of a bag once the tip moved, outliers removed.

    Fits, drops the samples farther than OUTLIER times the RMS residual from the
    circle (the tracker's occasional outliers), and fits again.
    """
    samples = [s for s in read_bag(bag_path, (topics.TRACKER_SAMPLE,))[topics.TRACKER_SAMPLE] if s.visible]
    p = np.array([xyz(s.position) for s in samples])
    if len(p) < 10:
        raise ValueError(f'{bag_path}: {len(p)} visible tracker samples; need at least 10')
    p = p[np.argmax(np.linalg.norm(p - p[0], axis=1) > MOVED):]
    fit = calibrate_curvature(p)
    inliers = p[circle_distances(fit, p) <= OUTLIER * fit.rms_residual]
    return calibrate_curvature(inliers), len(inliers)


def record_straight_insertion(out: Path, plant: dict, depth, speed, domain_id) -> Path:
    """Run the graph without the controller and insert ``depth`` m at ``speed`` m/s, no rotation."""
    port = free_port()
    params = write_params(out / 'params', {'sim_plant': dict(plant, **{'can.port': port}),
                                           'robot_driver': {'bus.channel': url(port)}})
    nodes = [s.package for s in description.nodes('sim') if s.package != 'needle_controller']
    graph = Graph(params, domain_id, out / 'logs', bag=out / 'bag', nodes=nodes)
    probe = BackgroundNode('curvature_calibration', domain_id)
    pub = probe.node.create_publisher(NeedleCommand, topics.NEEDLE_COMMAND, 10)

    def command(u1):
        msg = NeedleCommand(u1=u1, u2=0.0)
        msg.header.stamp = sec_to_stamp(time.time())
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


def default_output() -> Path:
    """The user's estimator override file in the user configuration directory."""
    return profiles.user_config_dir() / 'needle_estimator.yaml'


def write_curvature(path: Path, k: float, note: str):
    """Set ``curvature`` in the estimator's parameter file ``path``, keeping its other lines and
    comments; a missing file is created holding only it. Refuses the installed profiles."""
    path = Path(path)
    if path.resolve().is_relative_to(profiles.config_dir().resolve()):
        raise ValueError(f'{path}: an installed profile file; name a file of your own')
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text('needle_estimator:\n  ros__parameters:\n    curvature: 0.0  #\n')
    text, n = CURVATURE_LINE.subn(lambda m: f'{m[1]}{k:.6g}{" " * max(1, len(m[2]) - len(f"{k:.6g}"))}'
                                            f'# [1/m] calibrate_curvature: {note}', path.read_text(), count=1)
    if n != 1:
        raise ValueError(f'{path}: no curvature line to update')
    if yaml.safe_load(text)['needle_estimator']['ros__parameters']['curvature'] != float(f'{k:.6g}'):
        raise ValueError(f'{path}: curvature not written')
    path.write_text(text)


def main(argv=None):
    ap = argparse.ArgumentParser(prog='calibrate_curvature', description=__doc__.split('\n\n')[0])
    ap.add_argument('bag', nargs='?', type=Path, help='a recorded bag (without --run)')
    ap.add_argument('--run', action='store_true', help='record a straight insertion against the sim plant')
    ap.add_argument('--plant', default='table1', help='experiment whose plant settings to use with --run')
    ap.add_argument('--depth', type=float, default=0.08, help='insertion depth [m] (--run)')
    ap.add_argument('--speed', type=float, default=0.005, help='insertion speed [m/s] (--run)')
    ap.add_argument('--out', type=Path, default=Path('/tmp/curvature_calibration'))
    ap.add_argument('--write', type=Path, nargs='?', const=default_output(),
                    help='estimator parameter file to update or create (default %(const)s)')
    ap.add_argument('--domain', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', '0') or 0) or 44)
    args = ap.parse_args(argv)
    if args.run == (args.bag is not None):
        sys.exit('calibrate_curvature: give a BAG or --run')
    bag = args.bag
    if args.run:
        plant = load(experiment_path(args.plant)).plant
        bag = record_straight_insertion(args.out, plant, args.depth, args.speed, args.domain)
    fit, n = fit_bag(bag)
    print(f'curvature calibration from {bag}: {n} samples; radius {fit.radius * 1e3:.2f} mm, '
          f'k = {fit.curvature:.4f} 1/m, RMS residual {fit.rms_residual * 1e3:.3f} mm '
          f'(plane {fit.plane_rms * 1e3:.3f} mm)')
    if args.write:
        write_curvature(args.write, fit.curvature, f'radius {fit.radius * 1e3:.2f} mm from {bag}')
        print(f'wrote curvature {fit.curvature:.4f} 1/m to {args.write}')
    return 0
