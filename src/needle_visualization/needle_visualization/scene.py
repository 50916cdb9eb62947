"""
The markers of an insertion, in needle_base: what a person looks at instead of numbers.

- the needle's path: a LINE_STRIP of estimated tip positions, a point kept
  only once the tip has moved ``spacing`` from the last one kept, the latest
  ``max_points`` of them (:class:`PathTrace`);
- the target p_d: a small SPHERE;
- the error bound beta_1 / k of eq. (14) (the controller's status carries it):
  a translucent SPHERE of that radius around the target, where law (5) ends
  for a target outside the torus;
- the unreachable torus of condition (6): the horn torus ``(|e_xy| - 1/k)^2 +
  e_z^2 = 1/k^2`` around the needle_base z axis (the insertion axis of the
  initial tip frame, Sec. IV), as a LINE_LIST wireframe of circles on its
  surface (:func:`torus_lines`), so the path and the target inside stay visible.

Builders only (visualization_msgs classes, numpy): no rclpy.
"""
from collections import deque
import math

from geometry_msgs.msg import Point
from needle_common.conversions import point
import numpy as np
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

#: marker namespaces (each holds marker id 0)
PATH, TARGET, BOUND, TORUS = 'path', 'target', 'bound', 'torus'

PATH_WIDTH = 0.0005         # m
TARGET_DIAMETER = 0.002     # m
TORUS_WIDTH = 0.0003        # m
COLOURS = {PATH: (0.1, 0.8, 0.2, 1.0), TARGET: (0.9, 0.1, 0.1, 1.0),
           BOUND: (1.0, 0.8, 0.0, 0.3), TORUS: (0.5, 0.5, 0.6, 0.5)}


class PathTrace:
    """Tip positions [m], decimated by distance and bounded in number."""

    def __init__(self, spacing: float, max_points: int):
        self.spacing = spacing
        self.points = deque(maxlen=max_points)

    def add(self, p) -> bool:
        """Keep ``p`` if it is finite and at least ``spacing`` from the last kept; say if kept."""
        p = np.asarray(p, dtype=float)
        if not np.isfinite(p).all():
            return False
        if self.points and np.linalg.norm(p - self.points[-1]) < self.spacing:
            return False
        self.points.append(p)
        return True

    def clear(self):
        self.points.clear()


def torus_lines(k: float, meridians: int = 16, parallels: int = 8,
                segments: int = 32) -> np.ndarray:
    """
    Return the wireframe of the torus (6) for curvature ``k`` [1/m]: (2 N, 3) segment ends [m].

    The surface is ``|e_xy| = r (1 + cos a)``, ``e_z = r sin a`` with ``r = 1/k``,
    the tube angle a in [0, 2 pi) and the azimuth phi about z: ``meridians``
    tube circles (phi fixed) and ``parallels`` circles about the axis (a fixed),
    each drawn as ``segments`` straight segments (LINE_LIST: consecutive pairs).
    """
    r = 1.0 / k
    t = np.linspace(0.0, 2 * np.pi, segments + 1)

    def surface(a, phi):
        rho = r * (1.0 + np.cos(a))
        return np.stack(np.broadcast_arrays(rho * np.cos(phi), rho * np.sin(phi),
                                            r * np.sin(a)), axis=-1)

    phi = np.arange(meridians)[:, None] * (2 * np.pi / meridians)
    a = (np.arange(parallels)[:, None] + 0.5) * (2 * np.pi / parallels)
    circles = np.concatenate([surface(t[None, :], phi), surface(a, t[None, :])])
    ends = np.stack([circles[:, :-1], circles[:, 1:]], axis=2)     # (circle, segment, 2, 3)
    return ends.reshape(-1, 3)


def _marker(header, ns: str, kind: int) -> Marker:
    m = Marker(ns=ns, id=0, type=kind, action=Marker.ADD)
    m.header.stamp, m.header.frame_id = header.stamp, header.frame_id
    m.pose.orientation.w = 1.0
    m.color = ColorRGBA(**dict(zip('rgba', COLOURS[ns])))
    return m


def _points(ps):
    return [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in ps]


def path_marker(header, points) -> Marker:
    """Return the path as a LINE_STRIP (in ``header.frame_id``)."""
    m = _marker(header, PATH, Marker.LINE_STRIP)
    m.scale.x = PATH_WIDTH
    m.points = _points(points)
    return m


def sphere_marker(header, ns: str, centre, diameter: float) -> Marker:
    """Return a SPHERE of ``diameter`` [m] at ``centre`` [m], coloured for ``ns``."""
    m = _marker(header, ns, Marker.SPHERE)
    m.pose.position = point(centre)
    m.scale.x = m.scale.y = m.scale.z = float(diameter)
    return m


def torus_marker(header, k: float) -> Marker:
    """Return the torus (6) of curvature ``k`` as a LINE_LIST."""
    m = _marker(header, TORUS, Marker.LINE_LIST)
    m.scale.x = TORUS_WIDTH
    m.points = _points(torus_lines(k))
    return m


def delete_marker(header, ns: str) -> Marker:
    """Return the removal of marker ``ns`` (nothing to show there now)."""
    m = Marker(ns=ns, id=0, action=Marker.DELETE)
    m.header.stamp, m.header.frame_id = header.stamp, header.frame_id
    return m


def scene(header, path, target=None, beta=math.nan, k=None) -> MarkerArray:
    """
    Return the markers of an insertion in ``header.frame_id`` (needle_base).

    ``path``: tip positions [m] (drawn from two on); ``target`` [m] or None; ``beta``:
    the bound (14) [m] (NaN where it does not hold: no sphere); ``k`` [1/m]: the torus,
    left out when None (it changes only with the curvature, and is large: the caller
    sends it now and then).
    """
    out = [path_marker(header, path) if len(path) >= 2 else delete_marker(header, PATH)]
    if target is not None and np.isfinite(target).all():
        out.append(sphere_marker(header, TARGET, target, TARGET_DIAMETER))
        out.append(sphere_marker(header, BOUND, target, 2.0 * beta)
                   if math.isfinite(beta) and beta > 0 else delete_marker(header, BOUND))
    else:
        out += [delete_marker(header, TARGET), delete_marker(header, BOUND)]
    if k is not None and math.isfinite(k) and k > 0:
        out.append(torus_marker(header, k))
    return MarkerArray(markers=out)
