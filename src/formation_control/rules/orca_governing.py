"""ORCA rows only where the safety filter reads them, compiled: :func:`reciprocal_governing`.

The filter reads the soft rows of governed robots only. :func:`reciprocal_governing`
gives it exactly the rows :func:`~formation_control.rules.orca.reciprocal` gives those
robots, in the same order, while making few rows in a calm crowd:

1. a pair whose two rows provably hold at the robots' commands (:func:`orca_quiet`: the
   relative velocity lies far enough outside the velocity obstacle, and neither command
   moves its robot's velocity that far) is not looked at: one pass over the neighbour
   pairs finds the others (:func:`loud_pairs`) without storing the pairs met;
2. of the other pairs, those kept (:func:`met_rank_below`: among the ``nearest`` of
   either end, ranked as numpy ranks them, found per pair from its end's group) get
   their rows made and tested: a robot whose command breaks one is governed;
3. once every governed robot is known, the pairs met are listed and the rows of the
   kept ones with a governed end are made (:func:`kept`,
   :func:`~formation_control.rules.orca.kept_pair_rows`).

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
    astray_robots,
    centre_velocity,
    disc_radius,
    kept_pair_rows,
    meets,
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
def orca_quiet(d: float, radius: float, horizon: float, rel_speed: float, drift: float) -> bool:
    """Whether robot me's ORCA row against other holds at me's command, whatever the
    row: centres d m apart, combined disc radius m, horizon s, ``rel_speed`` (m/s) at
    least |v_me - v_other| (their body-centre velocities; |v_me| + |v_other| will do)
    and ``drift`` = |V(command) - v_me| (m/s, :func:`command_drift`).

    Every relative velocity in the velocity obstacle is at least (d - radius) / horizon
    long (it closes d - radius within the horizon), so the relative velocity, at most
    rel_speed long, lies at least g = (d - radius) / horizon - rel_speed outside it.
    ORCA's line then runs |u| / 2 >= g / 2 from v_me on the side away from v_me (RVO2's
    u, the smallest change out of the obstacle), so a command whose velocity moves less
    than that keeps to the line: quiet when drift + QUIET_TOL <= g / 2 - QUIET_TOL. The
    test is the same for both robots of a pair given the larger drift."""
    gap = (d - radius) / horizon - rel_speed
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


QUIET_PAD = 1e-9
"""Relative margin of :func:`surely_quiet` over the round-off of its sums and of
:func:`orca_quiet`'s (about 1e-15 relative): the bound it adds lies far above both."""


@njit(cache=True, error_model="numpy")
def quiet_reach(horizon: float, speed: Array, drift: Array) -> Array:
    """(N,) m: each robot's share of the centre distance beyond which its pairs are
    surely quiet (:func:`surely_quiet`), horizon (2 drift + speed + 2 QUIET_TOL) from
    its body-centre speed (N,) m/s and its command's drift (N,) m/s
    (:func:`command_drift`); horizon s."""
    n = speed.shape[0]
    out = np.empty(n)
    for r in range(n):
        out[r] = horizon * (2.0 * drift[r] + speed[r] + 2.0 * QUIET_TOL)
    return out


@njit(cache=True, error_model="numpy", inline="always")
def surely_quiet(d2: float, radius: float, reach_a: float, reach_b: float) -> bool:
    """A test that implies :func:`orca_quiet` for a pair with centres sqrt(d2) m apart,
    combined disc radius m and the ends' :func:`quiet_reach` (m), without its division:
    d >= radius + reach_a + reach_b (padded by QUIET_PAD) gives
    (d - radius) / horizon - speed_a - speed_b >= 2 max(drift_a, drift_b) + 4 QUIET_TOL,
    which is orca_quiet's test. A NaN never passes."""
    t = radius + reach_a + reach_b
    t = t + QUIET_PAD * (1.0 + t)
    return d2 >= t * t


@njit(cache=True, error_model="numpy")
def loud_pairs(
    xy: Array,
    vel: Array,
    i: Index,
    j: Index,
    group: Index,
    away: Mask,
    radius: float,
    horizon: float,
    speed: Array,
    drift: Array,
    ends: Mask,
) -> tuple[Index, int]:
    """One pass over the neighbour pairs i, j (K,): the met pairs (``orca.meets``, from
    group (N,) and away (N,) bool, ``orca.astray_robots``) that :func:`orca_quiet` does
    not settle, without storing the met pairs; :func:`surely_quiet` settles most at once.

    xy (N, 2) m; vel (N, 2) m/s the body-centre velocities and speed (N,) m/s their
    lengths; radius m, horizon s; drift (N,) m/s (:func:`command_drift`). The pairs
    :func:`surely_quiet` (from the speeds) leaves get :func:`orca_quiet` with their
    relative speed |v_i - v_j|: robots moving together are quiet however fast. Returns
    (loud (L,) the indices into i, j of those pairs, in pair order; M the number of met
    pairs) and marks ends[j[k]] (N,) bool of every loud pair k."""
    reach = quiet_reach(horizon, speed, drift)
    loud = np.empty(i.shape[0], np.intp)
    n_loud = 0
    m = 0
    for k in range(i.shape[0]):
        a, b = i[k], j[k]
        if not meets(group[a], group[b], away[a], away[b]):
            continue
        m += 1
        dx = xy[b, 0] - xy[a, 0]
        dy = xy[b, 1] - xy[a, 1]
        d2 = dx * dx + dy * dy
        if surely_quiet(d2, radius, reach[a], reach[b]):
            continue
        rvx = vel[a, 0] - vel[b, 0]
        rvy = vel[a, 1] - vel[b, 1]
        rel = math.sqrt(rvx * rvx + rvy * rvy)
        if not orca_quiet(math.sqrt(d2), radius, horizon, rel, max(drift[a], drift[b])):
            loud[n_loud] = k
            n_loud += 1
            ends[b] = True
    return loud[:n_loud], m


@njit(cache=True, error_model="numpy")
def met_rank_below(
    k: int,
    lo: int,
    hi: int,
    order: Index,
    direct: bool,
    xy: Array,
    i: Index,
    j: Index,
    group: Index,
    away: Mask,
    nearest: int,
) -> bool:
    """:func:`_rank_below` over the neighbour pairs (i, j (K,)) instead of the met pairs:
    whether met pair k ranks below ``nearest`` by centre distance (xy (N, 2) m, as
    ``orca.met_pairs`` computes it), ties by pair order, among the met pairs
    (``orca.meets``) of order[lo:hi] (or, with ``direct``, of lo .. hi - 1). The met
    pairs keep the neighbour pairs' order, so the ranks are those among the met pairs
    alone: fewer than ``nearest`` of them are closer, or as close and earlier."""
    ahead = 0
    dx = xy[j[k], 0] - xy[i[k], 0]
    dy = xy[j[k], 1] - xy[i[k], 1]
    dk = math.sqrt(dx * dx + dy * dy)
    for s in range(lo, hi):
        q = s if direct else order[s]
        a, b = i[q], j[q]
        if not meets(group[a], group[b], away[a], away[b]):
            continue
        dx = xy[b, 0] - xy[a, 0]
        dy = xy[b, 1] - xy[a, 1]
        dq = math.sqrt(dx * dx + dy * dy)
        if dq < dk or (dq == dk and q < k):
            ahead += 1
            if ahead >= nearest:
                return False
    return True


@njit(cache=True, error_model="numpy")
def _governed_rows(
    xy: Array,
    vel: Array,
    heading: Array,
    i: Index,
    j: Index,
    slot_xy: Array,
    group: Index,
    astray: float,
    radius: float,
    horizon: float,
    lever: float,
    nearest: int,
    governed: Mask,
) -> tuple[Index, Array, Array]:
    """The rows of the kept met pairs with a governed end (governed (N,) bool), each
    governed robot's rows in ``orca.reciprocal``'s order (:func:`reciprocal_governing`'s
    last step)."""
    n = xy.shape[0]
    mi, mj, d = met_pairs(xy, i, j, slot_xy, group, astray)
    m = mi.shape[0]
    keep = np.zeros(m, np.bool_)
    ends = np.zeros(n, np.bool_)
    for k in range(m):
        keep[k] = governed[mi[k]] or governed[mj[k]]
        if keep[k]:
            ends[mj[k]] = True
    if keep.any():
        start_i = run_starts(mi, n)
        start_j, order_j = by_robot_of(mj, n, ends)
        for k in range(m):
            if keep[k]:
                keep[k] = kept(k, mi, mj, d, start_i, start_j, order_j, nearest)
    return kept_pair_rows(xy, vel, heading, mi, mj, keep, radius, horizon, lever)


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
    filter reads (its arguments, i ascending, and the wheel-limited command v, omega
    (N,) m/s, rad/s; see the module docstring).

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
    radius = disc_radius(half_diagonal, margin)
    crowd = 2 * governed.sum() > n
    loud, m = np.zeros(0, np.intp), 0
    away = ends = np.zeros(n, np.bool_)  # the j ends whose groups are ranked
    if not crowd:
        speed = np.empty(n)
        for r in range(n):
            speed[r] = math.hypot(vel[r, 0], vel[r, 1])
        drift = command_drift(heading, vel, v, omega, lever)
        away = astray_robots(xy, slot_xy, astray)
        loud, m = loud_pairs(xy, vel, i, j, group, away, radius, horizon, speed, drift, ends)
        crowd = 2 * loud.shape[0] > m or 4 * ends.sum() > 3 * n
    if crowd:  # most rows are read anyway: all of reciprocal's rows, each made once
        mi, mj, dm = met_pairs(xy, i, j, slot_xy, group, astray)
        keep = np.zeros(mi.shape[0], np.bool_)
        rank_keep(mi, dm, n, nearest, keep)
        rank_keep(mj, dm, n, nearest, keep)
        rows = kept_pair_rows(xy, vel, heading, mi, mj, keep, radius, horizon, lever)
        mark_governed(rows[0], rows[1], rows[2], v, omega, governed)
        return rows
    if loud.shape[0] > 0:
        start_j, order_j = by_robot_of(j, n, ends)
    else:
        start_j, order_j = np.zeros(n + 1, np.intp), np.zeros(0, np.intp)
    for t in range(loud.shape[0]):
        k = loud[t]
        me, other = i[k], j[k]
        if not apart(xy, me, other, radius):
            continue
        lo, hi = k, k + 1  # the run of pairs sharing i (i ascending)
        while lo > 0 and i[lo - 1] == me:
            lo -= 1
        while hi < i.shape[0] and i[hi] == me:
            hi += 1
        if not (
            met_rank_below(k, lo, hi, order_j, True, xy, i, j, group, away, nearest)
            or met_rank_below(
                k, start_j[other], start_j[other + 1], order_j, False, xy, i, j, group, away,
                nearest,
            )
        ):  # fmt: skip
            continue
        a0, a1, b, c0, c1, e = pair_rows_of(xy, vel, heading, me, other, radius, horizon, lever)
        if row_excess(a0, a1, b, v[me], omega[me]) > GOVERN_TOL:
            governed[me] = True
        if row_excess(c0, c1, e, v[other], omega[other]) > GOVERN_TOL:
            governed[other] = True
    if not governed.any():  # the filter reads no ORCA row (kept_pair_rows would make none)
        return np.zeros(0, np.intp), np.zeros((0, 2)), np.zeros(0)
    return _governed_rows(
        xy, vel, heading, i, j, slot_xy, group, astray, radius, horizon, lever, nearest,
        governed,
    )  # fmt: skip
