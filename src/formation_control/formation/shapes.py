"""Formation shapes: slot offsets in the leader's frame (x forward, y left), metres.

Every function returns an ``(K, 2)`` array of offsets; slots rotate with the
leader's heading (see :func:`formation_control.formation.leader.slot_targets`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def triangle(side: float = 0.40) -> Array:
    """Three robots: 1 and 2 in front at lateral +-side/2, 3 behind on the axis.

    The centroid sits at the leader; ``side`` is the edge length, m.
    """
    h = side * np.sqrt(3.0) / 2.0
    pts = np.array([[h / 3.0, side / 2.0], [h / 3.0, -side / 2.0], [-2.0 * h / 3.0, 0.0]])
    return pts


def quadrilateral(spacing: float = 0.80) -> Array:
    """The paper's five robots: four at the corners of a square of side ``spacing``, one
    at its centre (the leader's position)."""
    s = spacing / 2.0
    return np.array([[s, s], [s, -s], [-s, -s], [-s, s], [0.0, 0.0]])


def line(n: int, spacing: float = 0.40) -> Array:
    """``n`` robots abreast (across the heading), centred on the leader."""
    y = (np.arange(n) - (n - 1) / 2.0) * spacing
    return np.stack([np.zeros(n), -y], axis=1)


def column(n: int, spacing: float = 0.40) -> Array:
    """``n`` robots in file behind the leader, the first at the leader."""
    return np.stack([-np.arange(n) * spacing, np.zeros(n)], axis=1)


def trail(n: int, spacing: float = 0.60) -> Array:
    """``n`` robots in file behind the leader along the path it drove: robot k (from 1)
    at arc length k * spacing back (the offsets are measured along the path)."""
    return np.stack([-np.arange(1, n + 1) * spacing, np.zeros(n)], axis=1)


def wedge(n: int, spacing: float = 0.40, angle_deg: float = 45.0) -> Array:
    """A V opening backwards: robot 0 at the tip, then alternating left/right arms."""
    k = (np.arange(n) + 1) // 2
    side = np.where(np.arange(n) % 2 == 1, 1.0, -1.0)
    a = np.deg2rad(angle_deg)
    return np.stack([-k * spacing * np.cos(a), side * k * spacing * np.sin(a)], axis=1)


def circle(n: int, radius: float = 0.60) -> Array:
    """``n`` robots evenly on a circle around the leader."""
    ang = 2.0 * np.pi * np.arange(n) / n
    return radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)


def custom(offsets: object) -> Array:
    """User-given offsets, validated to an ``(K, 2)`` finite array."""
    arr = np.asarray(offsets, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] == 0:
        raise ValueError(
            f"formation offsets: expected a list of [x, y] pairs, got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError("formation offsets: all values must be finite")
    return arr


SHAPES: dict[str, Callable[..., Array]] = {
    "triangle": triangle,
    "quadrilateral": quadrilateral,
    "line": line,
    "column": column,
    "wedge": wedge,
    "circle": circle,
    "trail": trail,
}

ALONG_PATH = frozenset({"trail"})
"""Shapes whose offsets are measured along the leader's driven path unless told otherwise."""


def outline_order(offsets: Array) -> NDArray[np.intp]:
    """Indices of the slots on their convex hull, counter-clockwise (for drawing the outline)."""
    if offsets.shape[0] < 3:
        return np.arange(offsets.shape[0])
    from scipy.spatial import ConvexHull

    try:
        return np.asarray(ConvexHull(offsets).vertices, dtype=np.intp)
    except Exception:  # collinear slots: draw them in order along the line
        c = offsets - offsets.mean(axis=0)
        _, _, vt = np.linalg.svd(c)
        return np.argsort(c @ vt[0])


def pair_rest_lengths(offsets: Array, i: NDArray[np.intp], j: NDArray[np.intp]) -> Array:
    """Slot-to-slot distance of each robot pair (i, j): the formation's own spacing, m."""
    return np.asarray(np.linalg.norm(offsets[i] - offsets[j], axis=1), dtype=np.float64)
