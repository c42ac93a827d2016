"""Keep-right between robots on a collision course (default controller), compiled.

Mirrors ``numpy_ref.forces.passing_force`` and the filter of
``FleetController._passing`` (only pairs of different formations). Lengths in m,
forces in N.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]
Index = NDArray[np.intp]

PASS_EPS = 1e-9
"""m: robots closer than this have no line between them and get no keep-right force."""

WAY_PAD = 1e-9
"""Relative margin of :func:`way_reach` over the round-off of :func:`on_way` (about 1e-15
relative)."""


@njit(cache=True, error_model="numpy", inline="always")
def keep_right_pair(
    dx: float,
    dy: float,
    axi: float,
    ayi: float,
    axj: float,
    ayj: float,
    gain: float,
    distance: float,
) -> tuple[bool, float, float, float, float]:
    """Keep-right forces of one pair (default's passing rule).

    (dx, dy) = xy_j - xy_i, m; (axi, ayi), (axj, ayj) the attractions of i and j, N;
    gain dimensionless; distance m. With d = |(dx, dy)| in (PASS_EPS, distance), e the
    unit vector from i to j, w = 1 - d / distance and right = (e_y, -e_x), robot i gets
    gain * max(F_att,i . e, 0) * w * right and robot j
    -gain * max(F_att,j . (-e), 0) * w * right (each to its own right).
    Returns (acts, fix, fiy, fjx, fjy); acts False (and zeros) for pairs too far apart or
    coincident.
    """
    d = math.sqrt(dx * dx + dy * dy)
    if not (d < distance and d > PASS_EPS):
        return False, 0.0, 0.0, 0.0, 0.0
    ex = dx / d
    ey = dy / d
    w = 1.0 - d / distance
    rx = ey
    ry = -ex
    ti = axi * ex + ayi * ey
    if ti < 0.0:
        ti = 0.0
    tj = axj * -ex + ayj * -ey
    if tj < 0.0:
        tj = 0.0
    mi = gain * ti * w
    mj = -(gain * tj * w)
    return True, mi * rx, mi * ry, mj * rx, mj * ry


@njit(cache=True, error_model="numpy", inline="always")
def way_direction(px: float, py: float, sx: float, sy: float) -> tuple[float, float, float]:
    """The way of a robot at (px, py) to its target (sx, sy), all m, for :func:`in_way`:
    (span m, ux, uy) its length and unit direction; span <= PASS_EPS means no way (the
    direction is then (0, 0) and unread)."""
    ax = sx - px
    ay = sy - py
    span = math.sqrt(ax * ax + ay * ay)
    if span <= PASS_EPS:
        return span, 0.0, 0.0
    return span, ax / span, ay / span


@njit(cache=True, error_model="numpy", inline="always")
def on_way(
    px: float, py: float, span: float, ux: float, uy: float, qx: float, qy: float, lane: float
) -> bool:
    """:func:`in_way` with the way given by :func:`way_direction` (span m, unit (ux, uy)):
    whether (qx, qy) lies within ``lane`` (m) of the line from (px, py), ahead of the
    robot and at most ``lane`` past the target; False when span <= PASS_EPS."""
    if span <= PASS_EPS:
        return False
    dx = qx - px
    dy = qy - py
    along = dx * ux + dy * uy
    if along <= 0.0 or along >= span + lane:
        return False
    return abs(dx * uy - dy * ux) < lane


@njit(cache=True, error_model="numpy", inline="always")
def way_reach(span: float, lane: float) -> float:
    """m: how far from a robot another robot can be and still lie on its way
    (:func:`on_way` with the way's length ``span`` and ``lane``, m): within lane of the
    line and less than span + lane along it, so closer than span + 2 lane (padded by
    WAY_PAD). -1 when span <= PASS_EPS (no way: nothing is on it); +inf for a NaN span,
    whose way :func:`on_way` may still find a robot on."""
    if span <= PASS_EPS:
        return -1.0
    reach = span + 2.0 * lane
    reach = reach + WAY_PAD * reach
    return reach if reach < np.inf else np.inf


@njit(cache=True, error_model="numpy", inline="always")
def in_way(px: float, py: float, sx: float, sy: float, qx: float, qy: float, lane: float) -> bool:
    """Whether a robot centred at (qx, qy) lies on the way of a robot at (px, py) to its
    target (sx, sy), all m: within ``lane`` (m) of the straight line between them, ahead
    of the robot and at most ``lane`` past the target (the keep-right rule's
    ``passing.on_way``; ``lane`` is the two robots' disc radii, 2 (half diagonal +
    ``passing.margin``)). False for a robot beside the way, behind the robot or beyond
    the target, and for a robot within PASS_EPS of its target (no way)."""
    span, ux, uy = way_direction(px, py, sx, sy)
    return on_way(px, py, span, ux, uy, qx, qy, lane)


@njit(cache=True, error_model="numpy")
def _passing_pairs(
    xy: Array,
    attraction: Array,
    i: Index,
    j: Index,
    group: Index,
    others_only: bool,
    gain: float,
    distance: float,
    target: Array,
    lane: float,
) -> Array:
    """Keep-right summed per robot over the pairs (see passing_force); with
    ``others_only`` over those of different formations only (group (N,), else unread).
    With lane > 0 (m) a robot's side of a pair acts only when the other robot is on its
    way to its target (N, 2) m (:func:`in_way`); lane 0 (target unread) keeps every pair
    closer than ``distance``. As numpy's np.add.at, all i-side terms are added (in pair
    order) before all j-side terms."""
    n = xy.shape[0]
    k = i.shape[0]
    out = np.zeros((n, 2))
    acts = np.zeros(k, np.bool_)
    fj = np.empty((k, 2))  # read only where acts
    way = np.empty((n if lane > 0.0 else 0, 4))  # each robot's way, once (way_direction)
    for r in range(way.shape[0]):
        way[r, 0], way[r, 1], way[r, 2] = way_direction(
            xy[r, 0], xy[r, 1], target[r, 0], target[r, 1]
        )
        way[r, 3] = way_reach(way[r, 0], lane)
    for p in range(k):
        a = i[p]
        b = j[p]
        if others_only and group[a] == group[b]:
            continue
        a_way = b_way = True
        if lane > 0.0:  # each side only against a robot on its way to its target
            dx = xy[b, 0] - xy[a, 0]
            dy = xy[b, 1] - xy[a, 1]
            reach = max(way[a, 3], way[b, 3])
            if reach < 0.0 or dx * dx + dy * dy >= reach * reach:
                continue  # neither on the other's way (way_reach): both sides 0, as below
            a_way = on_way(
                xy[a, 0], xy[a, 1], way[a, 0], way[a, 1], way[a, 2], xy[b, 0], xy[b, 1], lane
            )
            b_way = on_way(
                xy[b, 0], xy[b, 1], way[b, 0], way[b, 1], way[b, 2], xy[a, 0], xy[a, 1], lane
            )
            if not (a_way or b_way):
                continue  # both sides 0: the sums never hold -0.0, so adding +0.0 is void
        ok, fix, fiy, fjx, fjy = keep_right_pair(
            xy[b, 0] - xy[a, 0],
            xy[b, 1] - xy[a, 1],
            attraction[a, 0],
            attraction[a, 1],
            attraction[b, 0],
            attraction[b, 1],
            gain,
            distance,
        )
        if not a_way:
            fix = 0.0
            fiy = 0.0
        if not b_way:
            fjx = 0.0
            fjy = 0.0
        if ok:
            acts[p] = True
            out[a, 0] += fix
            out[a, 1] += fiy
            fj[p, 0] = fjx
            fj[p, 1] = fjy
    for p in range(k):
        if acts[p]:
            out[j[p], 0] += fj[p, 0]
            out[j[p], 1] += fj[p, 1]
    return out


@njit(cache=True, error_model="numpy")
def passing_force(
    xy: Array,
    attraction: Array,
    i: Index,
    j: Index,
    gain: float,
    distance: float,
    target: Array,
    lane: float,
) -> Array:
    """Keep-right between all listed pairs (default's passing rule), (N, 2) N.

    Mirrors ``numpy_ref.forces.passing_force`` (:func:`keep_right_pair` per pair, each
    side only against a robot on its way when ``lane`` > 0, :func:`in_way`). xy (N, 2) m;
    attraction (N, 2) N; pairs i, j (K,) int; gain dimensionless; distance m; target
    (N, 2) m each robot's target (read only when lane > 0); lane m (0: every pair closer
    than ``distance``). Zeros with no pairs or gain 0.
    """
    if i.shape[0] == 0 or gain == 0.0:
        return np.zeros((xy.shape[0], 2))
    no_group = np.zeros(0, np.intp)
    return _passing_pairs(xy, attraction, i, j, no_group, False, gain, distance, target, lane)


@njit(cache=True, error_model="numpy")
def passing(
    xy: Array,
    f_att: Array,
    i: Index,
    j: Index,
    group: Index,
    gain: float,
    distance: float,
    target: Array,
    lane: float,
) -> Array:
    """Keep-right between robots of different formations (default), (N, 2) N.

    Mirrors ``FleetController._passing``: :func:`passing_force` over the pairs (i, j)
    (K,) with group[i] != group[j]. group (N,) int formation index of each robot; target
    (N, 2) m the robots' targets (slots after relaxation and detours); lane m
    (``passing.on_way``: 2 (half diagonal + ``passing.margin``), else 0); other arguments
    as :func:`passing_force`. Zeros with no pairs or gain 0.
    """
    k = i.shape[0]
    if k == 0 or gain == 0.0:
        return np.zeros((xy.shape[0], 2))
    return _passing_pairs(xy, f_att, i, j, group, True, gain, distance, target, lane)
