"""ORCA rows only where the safety filter reads them, compiled: :func:`reciprocal_governing`.

The filter reads the soft rows of governed robots only. :func:`reciprocal_governing`
gives it exactly the rows :func:`~formation_control.rules.orca.reciprocal` gives those
robots, in the same order, while making few rows in a calm crowd:

1. a pair whose two rows provably hold at the robots' commands (:func:`orca_quiet`: the
   relative velocity lies far enough outside the velocity obstacle, and neither command
   moves its robot's velocity that far) is not looked at;
2. of the other pairs, those kept (:func:`kept`: among the ``nearest`` of either end,
   ranked as numpy ranks them, found per pair from its end's group) get their rows made
   and tested: a robot whose command breaks one is governed;
3. once every governed robot is known, the rows of the kept pairs with a governed end
   are made (:func:`~formation_control.rules.orca.kept_pair_rows`).

In a crowd, where most pairs are looked at, or most robots are governed by their safety
rows already or have a pair looked at, the rows are all made at once instead (as
:func:`~formation_control.rules.orca.reciprocal` makes them) and tested: the same rows
for every governed robot, each made once.

Lengths in m, speeds in m/s, times in s.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.rules.orca import (
    apart,
    centre_velocity,
    disc_radius,
    kept_pair_rows,
    met_pairs,
    pair_rows_of,
    rank_keep,
)
from formation_control.rules.row_sets import GOVERN_TOL, QUIET_TOL, mark_governed, row_excess
from formation_control.rules.safety_qp import by_robot_of

Array = NDArray[np.float64]
Index = NDArray[np.intp]
Mask = NDArray[np.bool_]


@njit(cache=True, error_model="numpy", inline="always")
def orca_quiet(
    d: float, radius: float, horizon: float, speed_me: float, speed_other: float, drift: float
) -> bool:
    """Whether robot me's ORCA row against other holds at me's command, whatever the
    row: centres d m apart, combined disc radius m, horizon s, the robots' body-centre
    speeds m/s and ``drift`` = |V(command) - v_me| (m/s, :func:`command_drift`).

    Every relative velocity in the velocity obstacle is at least (d - radius) / horizon
    long (it closes d - radius within the horizon), so the relative velocity, at most
    speed_me + speed_other long, lies at least g = (d - radius) / horizon - speed_me -
    speed_other outside it. ORCA's line then runs |u| / 2 >= g / 2 from v_me on the side
    away from v_me (RVO2's u, the smallest change out of the obstacle), so a command
    whose velocity moves less than that keeps to the line: quiet when
    drift + QUIET_TOL <= g / 2 - QUIET_TOL. The test is the same for both robots of a
    pair given the larger drift."""
    gap = (d - radius) / horizon - speed_me - speed_other
    return drift + QUIET_TOL <= 0.5 * gap - QUIET_TOL


@njit(cache=True, error_model="numpy")
def command_drift(heading: Array, vel: Array, v: Array, omega: Array, lever: float) -> Array:
    """(N,) m/s: how far each robot's command (v (N,) m/s, omega (N,) rad/s) moves its
    body-centre velocity from vel (N, 2) m/s, |V(v, omega) - vel|, with V the
    :func:`~formation_control.rules.orca.centre_velocity` along the unit heading (N, 2)
    and ``lever`` m."""
    n = v.shape[0]
    out = np.empty(n)
    for r in range(n):
        vx, vy = centre_velocity(heading[r, 0], heading[r, 1], v[r], omega[r], lever)
        out[r] = math.hypot(vx - vel[r, 0], vy - vel[r, 1])
    return out


@njit(cache=True, error_model="numpy", inline="always")
def _rank_below(
    k: int, lo: int, hi: int, order: Index, direct: bool, d: Array, nearest: int
) -> bool:
    """Whether pair k ranks below ``nearest`` in its group by distance d, ties by pair
    order: fewer than ``nearest`` of the group's pairs are closer, or as close and
    earlier. The group is order[lo:hi] (pair indices in pair order), or with ``direct``
    the pairs lo .. hi - 1 themselves."""
    if hi - lo <= nearest:
        return True
    ahead = 0
    dk = d[k]
    for s in range(lo, hi):
        q = s if direct else order[s]
        if d[q] < dk or (d[q] == dk and q < k):
            ahead += 1
            if ahead >= nearest:
                return False
    return True


@njit(cache=True, error_model="numpy", inline="always")
def kept(
    k: int,
    mi: Index,
    mj: Index,
    d: Array,
    start_i: Index,
    start_j: Index,
    order_j: Index,
    nearest: int,
) -> bool:
    """Whether met pair k is among the ``nearest`` of either end
    (:func:`~formation_control.rules.orca.reciprocal_pairs`' keep, pair by pair): ranked
    by d (M,) m among the pairs sharing its i (mi ascending: the run start_i[mi[k]] ..
    start_i[mi[k] + 1] - 1 of :func:`run_starts`) or among those sharing its j
    (``safety_qp.by_robot_of(mj, n, ends)`` with its j among ``ends``: start_j,
    order_j)."""
    a, b = mi[k], mj[k]
    if _rank_below(k, start_i[a], start_i[a + 1], order_j, True, d, nearest):
        return True
    return _rank_below(k, start_j[b], start_j[b + 1], order_j, False, d, nearest)


@njit(cache=True, error_model="numpy")
def run_starts(who: Index, n: int) -> Index:
    """(n + 1,) the start of each robot's run in ``who`` (M,), ascending values in
    0..n-1: robot r's entries are start[r] .. start[r + 1] - 1."""
    start = np.zeros(n + 1, np.intp)
    for k in range(who.shape[0]):
        start[who[k] + 1] += 1
    for r in range(n):
        start[r + 1] += start[r]
    return start


@njit(cache=True, error_model="numpy")
def reciprocal_governing(
    xy: Array,
    vel: Array,
    heading: Array,
    i: Index,
    j: Index,
    slot_xy: Array,
    group: Index,
    horizon: float,
    lever: float,
    half_diagonal: float,
    astray: float,
    nearest: int,
    margin: float,
    v: Array,
    omega: Array,
    governed: Mask,
) -> tuple[Index, Array, Array]:
    """:func:`~formation_control.rules.orca.reciprocal`'s rows, only those the safety
    filter reads (its arguments, and the wheel-limited command v, omega (N,) m/s,
    rad/s; see the module docstring).

    A robot whose command breaks one of its rows is marked in governed (N,) bool (in
    place, the test of ``row_sets.mark_governed``; robots already marked, by their
    safety rows, stay marked). Returns the rows of the kept pairs with a governed end,
    each governed robot's rows as :func:`~formation_control.rules.orca.reciprocal`
    orders them: the filter finds no governed robot that this pass missed, so its
    command is the one all of reciprocal's rows give. In a crowd every row is made
    at once, as reciprocal makes them."""
    n = xy.shape[0]
    if horizon == 0.0 or i.shape[0] == 0:
        return np.zeros(0, np.intp), np.zeros((0, 2)), np.zeros(0)
    mi, mj, d = met_pairs(xy, i, j, slot_xy, group, astray)
    m = mi.shape[0]
    radius = disc_radius(half_diagonal, margin)
    speed = np.empty(n)
    for r in range(n):
        speed[r] = math.hypot(vel[r, 0], vel[r, 1])
    drift = command_drift(heading, vel, v, omega, lever)
    loud = np.empty(m, np.bool_)  # the pairs not quiet: their rows are looked at
    ends = np.zeros(n, np.bool_)  # the j ends whose groups are ranked
    for k in range(m):
        me, other = mi[k], mj[k]
        worst = max(drift[me], drift[other])
        loud[k] = not orca_quiet(d[k], radius, horizon, speed[me], speed[other], worst)
        if loud[k]:
            ends[other] = True
    crowd = 2 * loud.sum() > m or 2 * governed.sum() > n or 4 * ends.sum() > 3 * n
    if crowd:  # most rows are read anyway
        keep = np.zeros(m, np.bool_)  # all of reciprocal's rows, each made once
        rank_keep(mi, d, n, nearest, keep)
        rank_keep(mj, d, n, nearest, keep)
        rows = kept_pair_rows(xy, vel, heading, mi, mj, keep, radius, horizon, lever)
        mark_governed(rows[0], rows[1], rows[2], v, omega, governed)
        return rows
    start_i = run_starts(mi, n)
    start_j, order_j = by_robot_of(mj, n, ends)
    for k in range(m):
        me, other = mi[k], mj[k]
        if not (loud[k] and apart(xy, me, other, radius)):
            continue
        if not kept(k, mi, mj, d, start_i, start_j, order_j, nearest):
            continue
        a0, a1, b, c0, c1, e = pair_rows_of(xy, vel, heading, me, other, radius, horizon, lever)
        if row_excess(a0, a1, b, v[me], omega[me]) > GOVERN_TOL:
            governed[me] = True
        if row_excess(c0, c1, e, v[other], omega[other]) > GOVERN_TOL:
            governed[other] = True
    if not governed.any():  # the filter reads no ORCA row (kept_pair_rows would make none)
        return np.zeros(0, np.intp), np.zeros((0, 2)), np.zeros(0)
    keep = np.zeros(m, np.bool_)
    any_kept = False
    for k in range(m):
        keep[k] = governed[mi[k]] or governed[mj[k]]
        any_kept = any_kept or keep[k]
    if any_kept:
        ends[:] = False
        for k in range(m):
            if keep[k]:
                ends[mj[k]] = True
        start_j, order_j = by_robot_of(mj, n, ends)
        for k in range(m):
            if keep[k]:
                keep[k] = kept(k, mi, mj, d, start_i, start_j, order_j, nearest)
    return kept_pair_rows(xy, vel, heading, mi, mj, keep, radius, horizon, lever)
