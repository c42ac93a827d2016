"""ORCA rows between formations, compiled: the soft rows of the safety filter.

The fleet-level functions mirror, operation for operation and row for row,
``reciprocal.orca_half_planes``, ``reciprocal.velocity_rows`` and
``reciprocal.reciprocal_rows`` (``numpy_ref.reciprocal``; RVO2's conventions:
relative position x_j - x_i, relative velocity v_i - v_j, combined disc radius R, the
permitted side of a line (point, normal) is normal . (v - point) >= 0), and
:func:`reciprocal` mirrors the pair selection of ``FleetController._reciprocal``
(the numpy reference, tests/reference_controller.py). Lengths in m, speeds in m/s, times in s.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.rules.safety_qp import by_robot, tightest

Array = NDArray[np.float64]
Index = NDArray[np.intp]


# ------------------------------------------------------------------ per-element rules
@njit(cache=True, error_model="numpy", inline="always")
def orca_half_change(
    px: float, py: float, rvx: float, rvy: float, radius: float, horizon: float
) -> tuple[float, float, float, float]:
    """The share of robot i in the ORCA half-plane against robot j (RVO2's
    computeNewVelocity), one pair: (h_x, h_y, normal_x, normal_y), with the half-plane's
    point v_i + h (:func:`orca_half_plane`).

    (px, py) = x_j - x_i (m), (rvx, rvy) = v_i - v_j (m/s), combined disc radius R (m),
    horizon tau (s). The velocity obstacle is the cone of relative velocities that bring
    the discs within R before tau, cut off by the circle of centre p / tau and radius
    R / tau; u is the smallest change of relative velocity that leaves it (along
    w = v_rel - p / tau from the circle, else onto the nearer leg), and i takes half:
    h = u / 2, normal = u / |u| out of the cone. Pairs must be apart (|p| > R); |w| and
    |p|^2 are floored at 1e-12 and 1e-24 as in numpy, so nothing is NaN when they vanish.
    Robot j's share is exactly (-h, -normal): every operation below is odd in (p, v_rel)
    under round-to-nearest, so :func:`kept_pair_rows` computes it once for both."""
    inv_t = 1.0 / horizon
    dist_sq = px * px + py * py
    r_sq = radius * radius
    wx = rvx - inv_t * px
    wy = rvy - inv_t * py
    w_sq = wx * wx + wy * wy
    dot1 = wx * px + wy * py
    if dot1 < 0.0 and dot1 * dot1 > r_sq * w_sq:  # nearest to the cut-off circle
        w_len = math.sqrt(max(w_sq, 1e-24))
        ux = wx / w_len
        uy = wy / w_len
        scale = radius * inv_t - w_len
        return 0.5 * (scale * ux), 0.5 * (scale * uy), ux, uy
    leg = dist_sq - r_sq
    leg = math.sqrt(leg if leg > 0.0 else 0.0)
    if (px * wy - py * wx) > 0.0:  # left leg
        dx = px * leg - py * radius
        dy = px * radius + py * leg
    else:  # right leg
        dx = -(px * leg + py * radius)
        dy = -(-px * radius + py * leg)
    d_sq = max(dist_sq, 1e-24)
    dx = dx / d_sq
    dy = dy / d_sq
    dot2 = rvx * dx + rvy * dy
    return 0.5 * (dot2 * dx - rvx), 0.5 * (dot2 * dy - rvy), -dy, dx


@njit(cache=True, error_model="numpy", inline="always")
def orca_half_plane(
    px: float,
    py: float,
    rvx: float,
    rvy: float,
    vx: float,
    vy: float,
    radius: float,
    horizon: float,
) -> tuple[float, float, float, float]:
    """ORCA half-plane of robot i against robot j (RVO2's computeNewVelocity), one pair:
    point = v_i + h, normal from :func:`orca_half_change` (its arguments, and
    (vx, vy) = v_i m/s). Returns (point_x, point_y, normal_x, normal_y)."""
    hx, hy, nx, ny = orca_half_change(px, py, rvx, rvy, radius, horizon)
    return vx + hx, vy + hy, nx, ny


@njit(cache=True, error_model="numpy", inline="always")
def centre_velocity(
    hx: float, hy: float, v: float, omega: float, lever: float
) -> tuple[float, float]:
    """Velocity (m/s) of the body centre, ``lever`` (m) ahead of the axle along the unit
    heading (hx, hy), of a robot driving at v m/s and turning at omega rad/s:
    V = v h + lever omega J h, J h = (-hy, hx) (the paper's v_ir is this point's)."""
    w = lever * omega
    return v * hx - w * hy, v * hy + w * hx


@njit(cache=True, error_model="numpy", inline="always")
def velocity_row(
    ptx: float, pty: float, nx: float, ny: float, hx: float, hy: float, lever: float
) -> tuple[float, float, float]:
    """A half-plane normal . (V - point) >= 0 on the body-centre velocity V as a row
    a . (v, omega) <= b: the body centre, ``lever`` (m) ahead of the axle, moves at
    V = v h + lever omega J h for the unit heading h = (hx, hy), J h = (-hy, hx), so
    a = (-(n . h), -lever (n . J h)), b = -(n . point). Returns (a0, a1, b)."""
    a0 = -(nx * hx + ny * hy)
    a1 = -lever * (nx * -hy + ny * hx)
    return a0, a1, -(nx * ptx + ny * pty)


@njit(cache=True, error_model="numpy")
def rank_keep(end: Index, d: Array, n: int, nearest: int, keep: NDArray[np.bool_]) -> None:
    """Marks in ``keep`` (K,) each pair among the ``nearest`` of its ``end`` robot (K,
    values in [0, n)) by distance d (K,): its rank in np.lexsort((d, end)) within its
    end's group is below ``nearest``. The pairs grouped by robot (a stable counting sort,
    :func:`formation_control.rules.safety_qp.by_robot`) and each group's first
    ``nearest`` by d, ties in pair order (:func:`~formation_control.rules.safety_qp.tightest`,
    the rows the safety filter keeps), give exactly lexsort's ranks."""
    start, order = by_robot(end, n)
    sel = np.empty(max(nearest, 0), np.intp)
    for r in range(n):
        lo, hi = start[r], start[r + 1]
        if hi - lo <= nearest:  # all of them: no ranking needed
            for s in range(lo, hi):
                keep[order[s]] = True
            continue
        count = tightest(order, lo, hi, d, nearest, sel)
        for s in range(count):
            keep[sel[s]] = True


# ------------------------------------------------------------------ fleet level
@njit(cache=True, error_model="numpy")
def orca_half_planes(
    rel_pos: Array, rel_vel: Array, vel: Array, radius: float, horizon: float
) -> tuple[Array, Array]:
    """``reciprocal.orca_half_planes`` over K pairs (:func:`orca_half_plane`): rel_pos
    (K, 2) = x_j - x_i m, rel_vel (K, 2) = v_i - v_j m/s, vel (K, 2) = v_i m/s, radius R
    m, horizon tau s. Returns (point (K, 2) m/s, normal (K, 2) unit)."""
    k_pairs = rel_pos.shape[0]
    point = np.empty((k_pairs, 2))
    normal = np.empty((k_pairs, 2))
    for k in range(k_pairs):
        point[k, 0], point[k, 1], normal[k, 0], normal[k, 1] = orca_half_plane(
            rel_pos[k, 0],
            rel_pos[k, 1],
            rel_vel[k, 0],
            rel_vel[k, 1],
            vel[k, 0],
            vel[k, 1],
            radius,
            horizon,
        )
    return point, normal


@njit(cache=True, error_model="numpy")
def velocity_rows(point: Array, normal: Array, heading: Array, lever: float) -> tuple[Array, Array]:
    """``reciprocal.velocity_rows`` over K half-planes (:func:`velocity_row`): point (K, 2)
    m/s, unit normal (K, 2), unit heading (K, 2), lever m. Returns a (K, 2), b (K,)."""
    k_pairs = point.shape[0]
    a = np.empty((k_pairs, 2))
    b = np.empty(k_pairs)
    for k in range(k_pairs):
        a[k, 0], a[k, 1], b[k] = velocity_row(
            point[k, 0],
            point[k, 1],
            normal[k, 0],
            normal[k, 1],
            heading[k, 0],
            heading[k, 1],
            lever,
        )
    return a, b


@njit(cache=True, error_model="numpy", inline="always")
def pair_rows_of(
    xy: Array,
    vel: Array,
    heading: Array,
    me: int,
    other: int,
    radius: float,
    horizon: float,
    lever: float,
) -> tuple[float, float, float, float, float, float]:
    """The two rows of one pair (me, other) (:func:`orca_half_change` once for both,
    :func:`velocity_row` each): (a0, a1, b) for ``me`` (relative position x_other -
    x_me), then (a0, a1, b) for ``other`` (its share (-h, -normal), bit for bit what
    its own call gives). xy, vel, heading (N, 2) as :func:`reciprocal_rows`."""
    hx, hy, nx, ny = orca_half_change(
        xy[other, 0] - xy[me, 0],
        xy[other, 1] - xy[me, 1],
        vel[me, 0] - vel[other, 0],
        vel[me, 1] - vel[other, 1],
        radius,
        horizon,
    )
    a0, a1, b = velocity_row(
        vel[me, 0] + hx, vel[me, 1] + hy, nx, ny, heading[me, 0], heading[me, 1], lever
    )
    c0, c1, d = velocity_row(
        vel[other, 0] + -hx,
        vel[other, 1] + -hy,
        -nx,
        -ny,
        heading[other, 0],
        heading[other, 1],
        lever,
    )
    return a0, a1, b, c0, c1, d


@njit(cache=True, error_model="numpy", inline="always")
def apart(xy: Array, me: int, other: int, radius: float) -> bool:
    """Whether the discs of robots me and other (centres xy (N, 2) m, combined radius
    m) are apart, |x_other - x_me|^2 > radius^2: only apart pairs get ORCA rows."""
    rx = xy[other, 0] - xy[me, 0]
    ry = xy[other, 1] - xy[me, 1]
    return rx * rx + ry * ry > radius * radius


@njit(cache=True, error_model="numpy")
def kept_pair_rows(
    xy: Array,
    vel: Array,
    heading: Array,
    i: Index,
    j: Index,
    keep: NDArray[np.bool_],
    radius: float,
    horizon: float,
    lever: float,
) -> tuple[Index, Array, Array]:
    """:func:`reciprocal_rows` of the pairs with keep[k] (K,), in one pass that writes
    pair k's row for i at its place among the rows for i and its row for j at the same
    place among the rows for j (:func:`pair_rows_of`)."""
    k_pairs = i.shape[0]
    is_apart = np.empty(k_pairs, np.bool_)
    n_apart = 0
    for k in range(k_pairs):
        is_apart[k] = keep[k] and apart(xy, i[k], j[k], radius)
        n_apart += 1 if is_apart[k] else 0
    who = np.empty(2 * n_apart, np.intp)
    a = np.empty((2 * n_apart, 2))
    b = np.empty(2 * n_apart)
    row = 0
    for k in range(k_pairs):
        if not is_apart[k]:
            continue
        me, other = i[k], j[k]
        at = n_apart + row
        who[row], who[at] = me, other
        a[row, 0], a[row, 1], b[row], a[at, 0], a[at, 1], b[at] = pair_rows_of(
            xy, vel, heading, me, other, radius, horizon, lever
        )
        row += 1
    return who, a, b


@njit(cache=True, error_model="numpy")
def reciprocal_rows(
    xy: Array,
    vel: Array,
    heading: Array,
    i: Index,
    j: Index,
    radius: float,
    horizon: float,
    lever: float,
) -> tuple[Index, Array, Array]:
    """Soft rows of every pair (i, j) (K,) for both of its robots:
    ``reciprocal.reciprocal_rows``. xy, vel, heading (N, 2): body centres (m), their
    velocities (m/s), unit headings; ``radius`` the combined disc radius (m), horizon
    s, lever m. Pairs whose discs overlap (|x_j - x_i|^2 <= R^2) give no row.

    Rows in numpy's order: the apart pairs for i (relative position x_j - x_i), then for
    j (its negation). Returns (who (R,) intp, a (R, 2), b (R,) m/s), R = 2 x apart pairs."""
    keep = np.ones(i.shape[0], np.bool_)
    return kept_pair_rows(xy, vel, heading, i, j, keep, radius, horizon, lever)


@njit(cache=True, error_model="numpy")
def astray_robots(xy: Array, slot_xy: Array, astray: float) -> NDArray[np.bool_]:
    """(N,) bool: the robots more than ``astray`` (m) from their slots (xy, slot_xy
    (N, 2) m), whose ORCA rows every neighbour meets (:func:`meets`)."""
    n = xy.shape[0]
    away = np.empty(n, np.bool_)
    for r in range(n):
        dx = xy[r, 0] - slot_xy[r, 0]
        dy = xy[r, 1] - slot_xy[r, 1]
        away[r] = math.sqrt(dx * dx + dy * dy) > astray
    return away


@njit(cache=True, error_model="numpy", inline="always")
def meets(group_a: int, group_b: int, away_a: bool, away_b: bool) -> bool:
    """Whether robots a and b meet each other's ORCA rows (``FleetController._reciprocal``'s
    selection): they belong to different formations (group_a != group_b), or either is
    astray from its slot (:func:`astray_robots`)."""
    return group_a != group_b or away_a or away_b


@njit(cache=True, error_model="numpy")
def met_pairs(
    xy: Array, i: Index, j: Index, slot_xy: Array, group: Index, astray: float
) -> tuple[Index, Index, Array]:
    """The pairs whose ORCA rows a robot meets (:func:`meets`): of the neighbour pairs
    i, j (K,) those whose robots belong to different formations (group (N,)) or of which
    either robot is more than ``astray`` (m) from its slot (slot_xy (N, 2) m), in pair
    order: (mi, mj) (M,) and their centre distances d (M,) m (xy (N, 2) m)."""
    away = astray_robots(xy, slot_xy, astray)
    mi = np.empty(i.shape[0], np.intp)  # the pairs met, in pair order
    mj = np.empty(i.shape[0], np.intp)
    d = np.empty(i.shape[0])
    n_met = 0
    for k in range(i.shape[0]):
        a, b = i[k], j[k]
        if meets(group[a], group[b], away[a], away[b]):
            mi[n_met], mj[n_met] = a, b
            dx = xy[b, 0] - xy[a, 0]
            dy = xy[b, 1] - xy[a, 1]
            d[n_met] = math.sqrt(dx * dx + dy * dy)
            n_met += 1
    return mi[:n_met], mj[:n_met], d[:n_met]


@njit(cache=True, error_model="numpy")
def reciprocal_pairs(
    xy: Array,
    i: Index,
    j: Index,
    slot_xy: Array,
    group: Index,
    astray: float,
    nearest: int,
) -> tuple[Index, Index, NDArray[np.bool_]]:
    """The pairs met (:func:`met_pairs`: (mi, mj) (M,)) and keep (M,): those among the
    ``nearest`` by centre distance of either end, ranked as numpy does: once among the
    pairs sharing their i, once among those sharing their j (np.lexsort, ties by pair
    order)."""
    mi, mj, d = met_pairs(xy, i, j, slot_xy, group, astray)
    keep = np.zeros(mi.shape[0], np.bool_)
    if mi.shape[0] > 0:
        rank_keep(mi, d, xy.shape[0], nearest, keep)
        rank_keep(mj, d, xy.shape[0], nearest, keep)
    return mi, mj, keep


@njit(cache=True, error_model="numpy", inline="always")
def disc_radius(half_diagonal: float, margin: float) -> float:
    """Combined ORCA disc radius of two robots, m: 2 (half_diagonal + margin)."""
    return 2.0 * (half_diagonal + margin)


@njit(cache=True, error_model="numpy")
def reciprocal(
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
) -> tuple[Index, Array, Array]:
    """ORCA rows between robots of different formations: ``FleetController._reciprocal``
    with its parameters as arguments (astray m = ``reciprocal.astray``, nearest =
    ``reciprocal.neighbours``, margin m = ``reciprocal.margin``).

    xy, vel, heading (N, 2) body centres (m), velocities (m/s), unit headings; i, j (K,)
    the neighbour pairs; slot_xy (N, 2) the (relaxed) slots, m; group (N,) formation
    index; horizon s (0 = off), lever m, half_diagonal m. The pairs met and kept are
    :func:`reciprocal_pairs`'; discs of radius :func:`disc_radius`
    (:func:`reciprocal_rows`).

    Returns (who (R,) intp, a (R, 2), b (R,)); where numpy returns None (horizon 0, no
    pairs, no pair met) the rows are empty, which ``safety.filter_command`` treats as
    None."""
    if horizon == 0.0 or i.shape[0] == 0:
        return np.zeros(0, np.intp), np.zeros((0, 2)), np.zeros(0)
    mi, mj, keep = reciprocal_pairs(xy, i, j, slot_xy, group, astray, nearest)
    radius = disc_radius(half_diagonal, margin)
    return kept_pair_rows(xy, vel, heading, mi, mj, keep, radius, horizon, lever)
