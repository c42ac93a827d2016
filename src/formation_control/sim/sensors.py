"""Sensors of the simulated robots: what the lower computers measure.

``ground_truth``: the controller sees the obstacle shapes exactly (as a map) and the
robot's pose with the noise model's measurement noise.

``sonar``: a ring of ``count`` ultrasonic range finders, evenly spaced around the
heading, each reporting the distance (from the body centre) to the nearest obstacle
surface inside its cone, up to ``max_range``, with Gaussian noise, refreshed at
``rate_hz``. As on the paper's robots, eq. 3 then acts on what the sonars see: each
reading inside the range becomes a point obstacle for that robot.

``odometry``: the pose comes from integrating the wheel encoders, with a relative
encoder error (``drift``), instead of an absolute position measurement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from formation_control.geometry import Shapes, clearance
from formation_control.model import check_bounds, param

RAYS_PER_CONE = 5
"""Rays that sample each sonar cone (:func:`sonar_ranges`)."""


@dataclass(frozen=True)
class SonarRing:
    """A ring of ultrasonic range finders around each robot."""

    count: int = param(
        8, "1", "number of range finders, evenly spaced from the heading", ge=1, le=360
    )
    cone_deg: float = param(30.0, "deg", "full opening angle of each cone", gt=0, le=180)
    max_range: float = param(2.0, "m", "readings beyond this report max_range", gt=0, le=100.0)
    noise: float = param(0.01, "m", "std of each reading", ge=0)
    rate_hz: float = param(10.0, "Hz", "update rate of the readings", gt=0, le=10_000.0)

    def __post_init__(self) -> None:
        check_bounds(self)

    @property
    def half_cone(self) -> float:
        return math.radians(self.cone_deg) / 2.0


@dataclass(frozen=True)
class Odometry:
    """Dead reckoning from wheel encoders."""

    drift: float = param(0.01, "1", "relative error of each encoder reading (per wheel)", ge=0)

    def __post_init__(self) -> None:
        check_bounds(self)


@dataclass(frozen=True)
class SensorSuite:
    """What the controller gets: ``kind`` is ``ground_truth`` or ``sonar``; ``odometry``
    replaces the absolute pose measurement when set."""

    kind: str = "ground_truth"
    sonar: SonarRing | None = None
    odometry: Odometry | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("ground_truth", "sonar"):
            raise ValueError(f"sensors: unknown kind {self.kind!r}; expected ground_truth or sonar")
        if self.kind == "sonar" and self.sonar is None:
            raise ValueError("sensors: kind 'sonar' needs a SonarRing")


GROUND_TRUTH = SensorSuite()


def beam_angles(ring: SonarRing) -> NDArray[np.float64]:
    """(S,) beam directions relative to the heading, rad, the first straight ahead."""
    return np.asarray(2.0 * np.pi * np.arange(ring.count) / ring.count, dtype=np.float64)


def _point_clearance(pts: NDArray[np.float64], obstacles: Shapes) -> NDArray[np.float64]:
    """(R,) distance from points (R, 2) to the nearest obstacle surface, m."""
    r, k = pts.shape[0], len(obstacles)
    ii = np.repeat(np.arange(r), k)
    kk = np.tile(np.arange(k), r)
    c, _, _, _ = clearance(
        pts[ii][:, None, :], np.zeros(r * k), obstacles.vertices[kk], obstacles.radius[kk]
    )
    return np.asarray(c.reshape(r, k).min(axis=1))


def sonar_ranges(
    xy: NDArray[np.float64],
    theta: NDArray[np.float64],
    obstacles: Shapes,
    ring: SonarRing,
    rng: np.random.Generator | None = None,
    rays: int = RAYS_PER_CONE,
    iterations: int = 40,
) -> NDArray[np.float64]:
    """Readings (N, S) of every robot's sonar ring, m.

    Each cone is sampled by ``rays`` rays spread over its opening; a ray's range is found
    by sphere tracing (step by the distance to the nearest obstacle surface, exact for
    any rounded convex shape, ``iterations`` steps at most); a reading is the shortest
    ray, plus Gaussian noise of ``ring.noise``, clipped to [0, max_range]. Readings with
    nothing in range report ``max_range``. Rays start at the body centre ``xy`` (N, 2)
    and see obstacles only (other robots are known by communication).
    """
    n, s = xy.shape[0], ring.count
    out = np.full((n, s), ring.max_range)
    if len(obstacles) == 0 or n == 0:
        return out
    spread = np.linspace(-ring.half_cone, ring.half_cone, rays) if rays > 1 else np.zeros(1)
    ang = theta[:, None, None] + beam_angles(ring)[None, :, None] + spread[None, None, :]
    d = np.stack([np.cos(ang), np.sin(ang)], axis=-1).reshape(-1, 2)  # (N*S*R, 2)
    origin = np.repeat(xy, s * len(spread), axis=0)
    dist = np.zeros(len(d))
    active = np.ones(len(d), dtype=bool)
    for _ in range(iterations):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        c = _point_clearance(origin[idx] + dist[idx, None] * d[idx], obstacles)
        c = np.maximum(c, 0.0)
        dist[idx] += c
        done = (c < 1e-4) | (dist[idx] > ring.max_range)
        active[idx[done]] = False
    hit = (dist <= ring.max_range) & ~active
    dist = np.where(hit, dist, ring.max_range)
    reading = dist.reshape(n, s, len(spread)).min(axis=2)
    if rng is not None and ring.noise > 0:
        noisy = reading + ring.noise * rng.standard_normal(reading.shape)
        reading = np.where(reading < ring.max_range, noisy, reading)
    return np.asarray(np.clip(reading, 0.0, ring.max_range))


def sonar_points(
    xy: NDArray[np.float64],
    theta: NDArray[np.float64],
    ranges: NDArray[np.float64],
    ring: SonarRing,
) -> Shapes:
    """The obstacle points the sonars report, as point shapes for eq. 3 (fleet-wide).

    Each reading below ``max_range`` puts a point at its range along the beam's axis,
    from the robot's measured pose (xy (N, 2), theta (N,)); ranges (N, S). The upper
    computer pools every robot's points, so each robot is repelled by what any sonar sees.
    """
    ang = theta[:, None] + beam_angles(ring)[None, :]
    pts = xy[:, None, :] + ranges[..., None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    keep = ranges < ring.max_range - 1e-9
    pts = pts[keep]
    m = pts.shape[0]
    return Shapes(vertices=pts.reshape(m, 1, 2), radius=np.zeros(m), kind=("circle",) * m)


def points_to_shapes(points: NDArray[np.float64], link: float = 0.25) -> Shapes:
    """Group sonar points (M, 2) into obstacle estimates, as the upper computer would.

    Points closer than ``link`` (m) belong to one obstacle (connected components of the
    k-d tree's pairs); each group becomes its convex hull: a polygon for three or more
    non-collinear points, a thin wall for collinear ones, a small circle for a single
    point. Returns the estimates as one :class:`Shapes` set.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import ConvexHull, QhullError, cKDTree

    from formation_control.geometry import circle, concat, empty_shapes, polygon, wall

    m = points.shape[0]
    if m == 0:
        return empty_shapes()
    pairs = cKDTree(points).query_pairs(link, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(m, m))
    count, label = connected_components(graph, directed=False)
    shapes = []
    for g in range(count):  # a loop over obstacle estimates (few), not over robots
        pts = points[label == g]
        if len(pts) >= 3:
            try:
                hull = ConvexHull(pts)
                shapes.append(polygon(pts[hull.vertices]))
                continue
            except (QhullError, ValueError):
                pass
        if len(pts) >= 2:
            c = pts - pts.mean(axis=0)
            axis = np.linalg.svd(c)[2][0]
            proj = c @ axis
            a = pts.mean(axis=0) + proj.min() * axis
            b = pts.mean(axis=0) + proj.max() * axis
            if np.linalg.norm(b - a) > 1e-6:
                shapes.append(wall(a, b, 0.02))
                continue
        shapes.append(circle(pts.mean(axis=0), 0.01))
    return concat(*shapes)
