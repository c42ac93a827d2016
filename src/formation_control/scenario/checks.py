"""Consistency checks across sections: things each section alone cannot know.

* the formation has as many slots as there are robots;
* a leading robot exists;
* no robot starts overlapping another robot or an obstacle (footprint clearances from
  :mod:`formation_control.geometry`, touching counts as overlapping).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from formation_control import geometry
from formation_control.control.pairs import neighbour_pairs
from formation_control.model import RobotParams

Array = NDArray[np.float64]


def slot_count(n_robots: int, n_slots: int, shape: str) -> str | None:
    """Message when a formation of ``n_slots`` cannot take ``n_robots`` robots."""
    if n_robots == n_slots:
        return None
    what = "offsets" if shape == "custom" else f"slots (a {shape} has {n_slots})"
    return f"expected one slot per robot ({n_robots} robots), got {n_slots} {what}"


def leader_index(n_robots: int, index: int) -> str | None:
    """Message when the leading robot's index is not a robot."""
    if 0 <= index < n_robots:
        return None
    return f"expected a robot index from 0 to {n_robots - 1}, got {index}"


MAX_REPORTED = 20
"""Overlaps listed at most (the first, in robot order)."""


def robot_overlaps(xy: Array, theta: Array, robot: RobotParams) -> list[tuple[int, int, float]]:
    """Robot pairs (i < j, in that order) whose footprints at poses xy (N, 2) m, theta
    (N,) rad touch or overlap, with their clearance (<= 0, m); the first MAX_REPORTED.

    Only pairs whose enclosing circles meet are measured (a cell list finds them), so a
    large fleet costs what its close pairs cost."""
    n = xy.shape[0]
    if n < 2:
        return []
    pi, pj = neighbour_pairs(
        np.ascontiguousarray(xy, dtype=np.float64), 2.0 * robot.half_diagonal * (1 + 1e-9)
    )
    if len(pi) == 0:
        return []
    pairs = np.stack([pi, pj], axis=1)  # lexicographic order
    body = geometry.rect_vertices(xy, theta, robot.length, robot.width)
    clear = geometry.pairwise_clearance(
        (body, robot.radius), (body, robot.radius), pairs[:, 0], pairs[:, 1]
    )[0]
    bad = np.flatnonzero(clear <= 0.0)[:MAX_REPORTED]
    return [(int(pairs[b, 0]), int(pairs[b, 1]), float(clear[b])) for b in bad]


def obstacle_overlaps(
    xy: Array, theta: Array, robot: RobotParams, obstacles: geometry.Shapes
) -> list[tuple[int, int, float]]:
    """(robot, obstacle, clearance <= 0 m) for robots starting on an obstacle, in robot
    then obstacle order; the first MAX_REPORTED. Only robots whose enclosing circle meets
    an obstacle's bounding box are measured."""
    if len(obstacles) == 0 or xy.shape[0] == 0:
        return []
    box = obstacles.bounds()
    r = robot.half_diagonal * (1 + 1e-9)
    near = (
        (xy[:, None, 0] >= box[None, :, 0] - r)
        & (xy[:, None, 0] <= box[None, :, 2] + r)
        & (xy[:, None, 1] >= box[None, :, 1] - r)
        & (xy[:, None, 1] <= box[None, :, 3] + r)
    )
    i, k = np.nonzero(near)
    if len(i) == 0:
        return []
    body = geometry.rect_vertices(xy, theta, robot.length, robot.width)
    clear = geometry.pairwise_clearance((body, robot.radius), obstacles, i, k)[0]
    bad = np.flatnonzero(clear <= 0.0)[:MAX_REPORTED]
    return [(int(i[b]), int(k[b]), float(clear[b])) for b in bad]
