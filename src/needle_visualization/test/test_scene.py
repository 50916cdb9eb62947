"""The markers draw what the controller computes: the torus (6), the bound (14), the path."""
import math

from builtin_interfaces.msg import Time
from needle_controller.error_bound import error_bound
from needle_controller.reachability import torus_condition, torus_excess
from needle_visualization.scene import (
    BOUND, PATH, PathTrace, scene, TARGET, TARGET_DIAMETER, TORUS, torus_lines)
import numpy as np
import pytest
from std_msgs.msg import Header
from visualization_msgs.msg import Marker

K = 1 / 0.128       # 1/m, the phantom's curvature
HEADER = Header(stamp=Time(sec=3, nanosec=5), frame_id='needle_base')


def by_ns(markers):
    out = {m.ns: m for m in markers.markers}
    assert len(out) == len(markers.markers), 'one marker per namespace'
    return out


def xyz(points):
    return np.array([[p.x, p.y, p.z] for p in points])


def test_every_torus_vertex_lies_on_the_surface_of_condition_6():
    ends = torus_lines(K)
    # F(e) = 0 on the surface, F being reachability's own condition (6); F ~ 1/k^2 in size
    assert np.abs(torus_excess(ends, K)).max() < 1e-12 / K ** 2
    assert np.abs(ends[:, 2]).max() == pytest.approx(1 / K, rel=1e-3)
    assert np.hypot(ends[:, 0], ends[:, 1]).max() == pytest.approx(2 / K, rel=1e-3)


def test_the_torus_wireframe_is_made_of_short_segments_around_the_axis():
    segments = 32
    ends = torus_lines(K, meridians=16, parallels=8, segments=segments)
    assert len(ends) == 2 * (16 + 8) * segments         # LINE_LIST: pairs of ends
    lengths = np.linalg.norm(ends[0::2] - ends[1::2], axis=1)
    # no segment longer than a chord of the largest circle (radius 2/k)
    assert lengths.max() <= 2 * (2 / K) * math.sin(math.pi / segments) + 1e-12
    assert lengths.min() > 0
    # every azimuth quadrant is drawn (the torus goes all around the insertion axis)
    quadrants = np.floor(np.arctan2(ends[:, 1], ends[:, 0]) / (math.pi / 2)) % 4
    assert set(quadrants) == {0, 1, 2, 3}


def test_a_target_the_controller_refuses_is_inside_the_wireframe():
    # on the axis x = 1/k of the tube, between the surface points drawn at z = +-r sin(a)
    target = np.array([0.5 / K, 0.0, 0.2 / K])
    assert not torus_condition(target, K)
    meridian = torus_lines(K, meridians=4)[:2 * 32]       # the tube circle at azimuth 0
    assert np.allclose(meridian[:, 1], 0)
    assert np.linalg.norm(meridian - [1 / K, 0, 0], axis=1) == pytest.approx(1 / K)
    assert np.linalg.norm(target - [1 / K, 0, 0]) < 1 / K


def test_the_path_keeps_a_point_only_after_the_spacing_and_only_the_latest():
    path = PathTrace(spacing=0.001, max_points=3)
    kept = [path.add([0, 0, z]) for z in (0.0, 0.0004, 0.0011, 0.0015, 0.0022, 0.0040)]
    assert kept == [True, False, True, False, True, True]
    assert [p[2] for p in path.points] == [0.0011, 0.0022, 0.0040]
    assert not path.add([np.nan, 0, 0.01])
    path.clear()
    assert len(path.points) == 0


def test_the_scene_draws_path_target_and_the_bound_around_the_target():
    beta = float(error_bound(0.005, 2 * math.pi, K))
    path = [np.array([0, 0, z]) for z in (0.0, 0.001, 0.002)]
    target = np.array([0.02, -0.02, 0.085])
    markers = by_ns(scene(HEADER, path, target, beta, K))
    assert set(markers) == {PATH, TARGET, BOUND, TORUS}
    assert all(m.header.frame_id == 'needle_base' and m.header.stamp.sec == 3
               for m in markers.values())
    assert all(m.action == Marker.ADD for m in markers.values())
    assert markers[PATH].type == Marker.LINE_STRIP
    np.testing.assert_allclose(xyz(markers[PATH].points), path)
    for ns, diameter in ((TARGET, TARGET_DIAMETER), (BOUND, 2 * beta)):
        m = markers[ns]
        assert m.type == Marker.SPHERE
        np.testing.assert_allclose([m.pose.position.x, m.pose.position.y, m.pose.position.z],
                                   target)
        assert m.scale.x == m.scale.y == m.scale.z == pytest.approx(diameter)
    assert markers[BOUND].color.a < 1.0 and markers[TARGET].color.a == 1.0
    assert markers[TORUS].type == Marker.LINE_LIST
    assert np.abs(torus_excess(xyz(markers[TORUS].points), K)).max() < 1e-12 / K ** 2


def test_without_a_bound_target_or_path_their_markers_are_removed():
    markers = by_ns(scene(HEADER, [np.zeros(3)], np.array([0, 0, 0.05]), math.nan))
    assert markers[PATH].action == Marker.DELETE and markers[BOUND].action == Marker.DELETE
    assert markers[TARGET].action == Marker.ADD
    assert TORUS not in markers                     # k None: the torus is not sent
    markers = by_ns(scene(HEADER, [], None, 0.001, K))
    assert markers[TARGET].action == markers[BOUND].action == Marker.DELETE
