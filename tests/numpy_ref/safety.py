"""Velocity safety filter: the last stage before the wheels in the default controller.

Every nearby contact gives one linear constraint (a row) on a robot's command
u = (v, omega): the nearest points of a body pair, and every corner near a body
(:mod:`corners`). For a contact at clearance c whose point on the robot is r and whose
unit normal n points from the body towards the robot, that point (r measured from the
axle centre, the centre of rotation) approaches the body at

    approach(u) = -(v (h . n) + omega (r x n))          (h: the robot's heading)

and must stay below the speed from which the robot can still stop in the room
left (braking at ``accel``, two ticks reserved for the one-tick latency and the
tick the command lasts):

    approach(u) <= sqrt(2 accel (c - margin - 2 dt closing)).

Between two robots each one brakes at half the deceleration for its half of the gap
(so the pair's closing speed keeps to the braking curve of the whole gap). The rotation
term matters: a 0.30 m square's corner sweeps at |omega| times 0.21 m, and the paper's
triangle leaves robot 3 only 0.046 m from robots 1 and 2.

A robot whose wheel-limited command breaks a row gets the command closest to its
request (omega weighted by the half diagonal, so both are m/s at the corners) among
those its wheels can reach this tick (:func:`wheel_box`) that meet every row: an exact
2-D QP per robot (:func:`closest_feasible`, compiled; :func:`closest_feasible_numpy`
is the vectorised reference). Sparse: only neighbours and obstacles nearby give rows.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Index = NDArray[np.intp]


def approach_cap(clearance: Array, margin: float, accel: float, reach: Array) -> Array:
    """Largest closing speed (m/s) that can still stop within clearance - margin - reach,
    braking at ``accel`` (m/s^2). Broadcasting shapes; never negative."""
    room = np.maximum(clearance - margin - reach, 0.0)
    return np.asarray(np.sqrt(2.0 * accel * room), dtype=np.float64)


def _cross(a: Array, b: Array) -> Array:
    return np.asarray(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0])


def contact_rows(heading: Array, r: Array, n: Array) -> Array:
    """Row coefficients a (K, 2) of K contacts: unit headings (K, 2), contact points r
    (K, 2) m from the axle centre, unit normals n (K, 2) from the body towards the robot;
    the point approaches at a . (v, omega) with a = (-(h . n), -(r x n))."""
    return np.stack([-np.einsum("ij,ij->i", heading, n), -_cross(r, n)], 1)


def constraints(
    xy: Array,
    heading: Array,
    vel: Array,
    omega: Array,
    pair_i: Index,
    pair_j: Index,
    pair_clear: Array,
    pair_normal: Array,
    pair_pa: Array,
    pair_pb: Array,
    obs_clear: Array,
    obs_normal: Array,
    obs_pa: Array,
    accel: float,
    margin_robot: float,
    margin_obstacle: float,
    dt: float,
    lever: float = 0.0,
    reach_robot: float = 0.5,
    reach_obstacle: float = 0.5,
    obs_extra: tuple[Index, Array, Array, Array] | None = None,
) -> tuple[Index, Array, Array]:
    """Half-planes a . (v, omega) <= b, one row per (robot, nearby body).

    Parameters
    ----------
    xy, heading, vel : (N, 2) centres, unit headings, velocities; omega (N,) turn rates.
    pair_* : (K,) neighbour pairs, clearances, normals (K, 2) from j's body towards i's,
        and the nearest points on i's (pa) and j's (pb) bodies.
    obs_clear, obs_normal, obs_pa : (N, M), (N, M, 2), (N, M, 2) clearances to obstacles,
        normals from the obstacle towards the robot and nearest points on the robot.
    lever : distance from the axle centre (the centre of rotation) forward to the body
        centre xy, m.
    reach_* : only bodies closer than this (m) give a row.
    obs_extra : more robot-obstacle contacts as flat arrays (who (E,), clearance (E,),
        normal (E, 2), point on the robot (E, 2)), e.g. the robots' corners.

    Returns ``(who (R,), a (R, 2), b (R,))``.
    """
    whos, rows_a, rows_b = [], [], []
    near = pair_clear < reach_robot
    i, j = pair_i[near], pair_j[near]
    c, nrm, pa, pb = pair_clear[near], pair_normal[near], pair_pa[near], pair_pb[near]
    for who, other, n, p, q in ((i, j, nrm, pa, pb), (j, i, -nrm, pb, pa)):
        r = p - xy[who] + lever * heading[who]  # from the axle centre
        ro = (
            q - xy[other] + lever * heading[other]
        )  # the other's nearest point moves with its rotation too
        v_other = vel[other] + omega[other][:, None] * np.stack([-ro[:, 1], ro[:, 0]], 1)
        other_in = np.einsum("ij,ij->i", v_other, n)  # > 0: the other approaches
        closing = np.maximum(other_in - np.einsum("ij,ij->i", vel[who], n), 0.0)
        cap = approach_cap(c, margin_robot, 0.5 * accel, 2.0 * dt * closing)
        whos.append(who)
        rows_a.append(contact_rows(heading[who], r, n))
        rows_b.append(cap)
    n_rob, m = obs_clear.shape
    who = np.repeat(np.arange(n_rob), m)
    c, n, pa = obs_clear.reshape(-1), obs_normal.reshape(-1, 2), obs_pa.reshape(-1, 2)
    if obs_extra is not None:  # sparse contacts (e.g. corners): who, clear, normal, point
        who = np.concatenate([who, obs_extra[0]])
        c = np.concatenate([c, obs_extra[1]])
        n = np.concatenate([n, obs_extra[2]])
        pa = np.concatenate([pa, obs_extra[3]])
    if c.size:
        r = pa - xy[who] + lever * heading[who]
        keep = c < reach_obstacle
        who, c, n, r = who[keep], c[keep], n[keep], r[keep]
        closing = np.maximum(-np.einsum("ij,ij->i", vel[who], n), 0.0)
        cap = approach_cap(c, margin_obstacle, accel, 2.0 * dt * closing)
        whos.append(who)
        rows_a.append(contact_rows(heading[who], r, n))
        rows_b.append(cap)
    if not whos:
        return np.zeros(0, np.intp), np.zeros((0, 2)), np.zeros(0)
    return (
        np.concatenate(whos).astype(np.intp),
        np.concatenate(rows_a),
        np.concatenate(rows_b),
    )


def wheel_box(
    prev_left: Array,
    prev_right: Array,
    speed_max: float,
    wheel_speed_max: float,
    accel_max: float,
    wheel_base: float,
    dt: float,
) -> tuple[Array, Array]:
    """The commands (v, omega) the wheels can reach in one tick, as 6 half-planes per robot.

    Each wheel (v_L = v - omega D/2, v_R = v + omega D/2, eqs. 7-8) stays within
    accel_max dt of its previous command (N,) and within +-wheel_speed_max, and the body
    speed within +-speed_max (m/s, m/s^2, m, s). Returns ``a (N, 6, 2)``, ``b (N, 6)``
    with a . (v, omega) <= b. The previous command is always inside (it met the limits).
    """
    n = prev_left.shape[0]
    half = 0.5 * wheel_base
    room = accel_max * dt
    a = np.empty((n, 6, 2))
    a[:, 0] = (1.0, -half)  # v_L <= ...
    a[:, 1] = (-1.0, half)  # -v_L <= ...
    a[:, 2] = (1.0, half)  # v_R <= ...
    a[:, 3] = (-1.0, -half)
    a[:, 4] = (1.0, 0.0)  # v <= speed_max
    a[:, 5] = (-1.0, 0.0)
    b = np.stack(
        [
            np.minimum(prev_left + room, wheel_speed_max),
            -np.maximum(prev_left - room, -wheel_speed_max),
            np.minimum(prev_right + room, wheel_speed_max),
            -np.maximum(prev_right - room, -wheel_speed_max),
            np.full(n, speed_max),
            np.full(n, speed_max),
        ],
        axis=1,
    )
    return a, b


def pad_rows(
    who: Index, a: Array, b: Array, n: int, keep: int
) -> tuple[Array, Array, NDArray[np.bool_]]:
    """Sparse rows (R,) of robots ``who`` as padded per-robot arrays (n, K, 2), (n, K) and
    a validity mask, K <= ``keep``: a robot with more rows keeps its ``keep`` tightest
    (smallest b), which are the closest bodies."""
    order = np.lexsort((b, who))
    who_s = who[order]
    first = np.searchsorted(who_s, who_s, side="left")
    rank = np.arange(len(who)) - first
    sel = rank < keep
    k = int(min(keep, rank.max() + 1)) if len(who) else 0
    aa = np.zeros((n, k, 2))
    bb = np.zeros((n, k))
    valid = np.zeros((n, k), dtype=np.bool_)
    rows, cols = who_s[sel], rank[sel]
    aa[rows, cols] = a[order][sel]
    bb[rows, cols] = b[order][sel]
    valid[rows, cols] = True
    return aa, bb, valid


def closest_feasible(
    u: Array,
    a: Array,
    b: Array,
    valid: NDArray[np.bool_],
    hard: NDArray[np.bool_],
    fallback: bool = True,
) -> tuple[Array, NDArray[np.bool_]]:
    """Exact solution of min |x - u|^2 s.t. a . x <= b, per robot in the plane (compiled;
    see :func:`closest_feasible_numpy` for the definition and the shapes). Without
    ``fallback`` an infeasible robot's x is u instead of the least-violation choice
    (for callers that only need to know it is infeasible)."""
    from formation_control.rules import closest_feasible as safety_kernels

    f64 = np.float64
    return safety_kernels.closest_feasible_rows(
        np.ascontiguousarray(u, f64),
        np.ascontiguousarray(a, f64),
        np.ascontiguousarray(b, f64),
        np.ascontiguousarray(valid, np.bool_),
        np.ascontiguousarray(hard, np.bool_),
        fallback,
    )


def closest_feasible_numpy(
    u: Array, a: Array, b: Array, valid: NDArray[np.bool_], hard: NDArray[np.bool_]
) -> tuple[Array, NDArray[np.bool_]]:
    """Exact solution of min |x - u|^2 s.t. a . x <= b, per robot in the plane.

    u (M, 2); a (M, K, 2), b (M, K), valid (M, K) rows (padding is invalid); hard (K,)
    marks the rows that must hold (the wheel box), the others are the safety rows. The
    optimum of a 2-D QP lies at u, at u's projection on one line or at the meeting point
    of two lines, so every such candidate is scored (no iteration, no tolerance on
    convergence). When no candidate meets every row, the one meeting the hard rows with
    the smallest worst safety violation (m/s) is returned. Returns (x (M, 2), feasible
    (M,)).
    """
    m, k = b.shape
    norm = np.sqrt(np.maximum(np.einsum("mkd,mkd->mk", a, a), 1e-24))
    an, bn = a / norm[..., None], b / norm  # unit rows: violation in the units of u
    viol_u = np.einsum("mkd,md->mk", an, u) - bn
    proj = u[:, None, :] - viol_u[..., None] * an  # (M, K, 2)
    p, q = np.triu_indices(k, 1)
    ap, aq, bp, bq = an[:, p], an[:, q], bn[:, p], bn[:, q]
    det = ap[..., 0] * aq[..., 1] - ap[..., 1] * aq[..., 0]
    ok_pair = (np.abs(det) > 1e-9) & valid[:, p] & valid[:, q]
    sdet = np.where(ok_pair, det, 1.0)
    cross = np.stack(
        [(bp * aq[..., 1] - bq * ap[..., 1]) / sdet, (ap[..., 0] * bq - aq[..., 0] * bp) / sdet],
        axis=-1,
    )
    cand = np.concatenate([u[:, None, :], proj, cross], axis=1)  # (M, C, 2)
    cand_ok = np.concatenate([np.ones((m, 1), np.bool_), valid, ok_pair], axis=1)
    viol = np.einsum("mkd,mcd->mck", an, cand) - bn[:, None, :]
    viol = np.where(valid[:, None, :], viol, -np.inf)
    tol = 1e-9
    hard_ok = np.max(np.where(hard, viol, -np.inf), axis=2) <= tol
    safe_viol = np.max(np.where(hard, -np.inf, viol), axis=2)
    cost = np.sum((cand - u[:, None, :]) ** 2, axis=2)
    usable = cand_ok & hard_ok
    feasible = usable & (safe_viol <= tol)
    any_feasible = np.any(feasible, axis=1)
    score = np.where(feasible, cost, np.inf)
    # fallback: least worst safety violation, then the closest
    fallback = np.where(usable, np.maximum(safe_viol, 0.0) * 1e6 + cost, np.inf)
    pick = np.where(any_feasible, np.argmin(score, axis=1), np.argmin(fallback, axis=1))
    return cand[np.arange(m), pick], any_feasible


def filter_command(
    v_req: Array,
    omega_req: Array,
    v_lim: Array,
    omega_lim: Array,
    who: Index,
    a: Array,
    b: Array,
    box_a: Array,
    box_b: Array,
    lever: float,
    soft: tuple[Index, Array, Array] | None = None,
    *,
    max_rows: int,
    max_soft: int,
    soft_turn_max: float,
) -> tuple[Array, Array, NDArray[np.bool_]]:
    """The safety filter's decision for N robots.

    ``(v_lim, omega_lim)`` (N,) is the requested command ``(v_req, omega_req)`` after the
    wheel limits. A robot whose limited command meets all its safety rows
    ``a . (v, omega) <= b`` (from :func:`constraints`) and its ``soft`` rows (who, a, b,
    e.g. :mod:`reciprocal`) keeps it. Every other robot gets the command closest to its
    request (omega weighted by ``lever``, m, so both are m/s at the corners) among those
    its wheels can reach this tick (``box_a``, ``box_b`` from :func:`wheel_box`) that
    meet its safety and soft rows: an exact 2-D QP (:func:`closest_feasible`), so what
    reaches the wheels is what the filter chose. Where the soft rows leave no feasible
    command they are relaxed by the first slack of SOFT_SLACK (m/s) that leaves one
    (ORCA's "least violation" fallback, in steps), and dropped past the last. A command
    that meets soft rows turns no faster than ``soft_turn_max`` rad/s; each robot keeps its
    tightest ``max_rows`` safety rows and ``max_soft`` soft rows
    (``ControllerParams.safety.max_rows``, ``reciprocal.max_rows``, ``reciprocal.turn_max``).
    Returns (v, omega, governed (N,)).
    """
    n = v_req.shape[0]
    governed = np.zeros(n, dtype=np.bool_)
    if soft is None:
        soft = (np.zeros(0, np.intp), np.zeros((0, 2)), np.zeros(0))
    if len(who) == 0 and len(soft[0]) == 0:
        return v_lim, omega_lim, governed
    for rw, ra, rb in ((who, a, b), soft):
        over = ra[:, 0] * v_lim[rw] + ra[:, 1] * omega_lim[rw] - rb > 1e-9
        governed[rw[over]] = True
    if not np.any(governed):
        return v_lim, omega_lim, governed
    bad = np.flatnonzero(governed)
    u = np.stack([v_req[bad], lever * omega_req[bad]], axis=1)
    limits = (max_rows, max_soft, soft_turn_max)
    x, feasible = _solve(u, bad, n, (who, a, b), soft, box_a, box_b, lever, limits)
    for slack in SOFT_SLACK if len(soft[0]) else ():
        if np.all(feasible):
            break
        left = np.flatnonzero(~feasible)
        args = (n, (who, a, b), soft, box_a, box_b, lever, limits, slack)
        x[left], feasible[left] = _solve(u[left], bad[left], *args)
    if not np.all(feasible):  # not even with the largest slack: safety rows only
        left = np.flatnonzero(~feasible)
        rows = (who, a, b)
        x[left], _ = _solve(u[left], bad[left], n, rows, None, box_a, box_b, lever, limits)
    v_out, w_out = v_lim.copy(), omega_lim.copy()
    v_out[bad], w_out[bad] = x[:, 0], x[:, 1] / lever
    return v_out, w_out, governed


SOFT_SLACK = (0.02, 0.05, 0.1, 0.2, 0.4)
"""m/s by which infeasible soft rows are relaxed in turn, all of a robot's at once."""


def _solve(
    u: Array,
    bad: Index,
    n: int,
    rows: tuple[Index, Array, Array],
    soft: tuple[Index, Array, Array] | None,
    box_a: Array,
    box_b: Array,
    lever: float,
    limits: tuple[int, int, float],
    slack: float = 0.0,
) -> tuple[Array, NDArray[np.bool_]]:
    """The QP of :func:`filter_command` for robots ``bad`` (M,) with requests u (M, 2) in
    (v, lever omega): the wheel box as hard rows (with the soft rows, also
    |omega| <= soft_turn_max), then the safety rows and (if given) the soft rows loosened
    by ``slack`` (m/s), each robot's tightest max_rows and max_soft of them
    (``limits = (max_rows, max_soft, soft_turn_max)``)."""
    max_rows, max_soft, soft_turn_max = limits
    slot = np.full(n, -1, dtype=np.intp)
    slot[bad] = np.arange(len(bad))
    scale = np.array([1.0, 1.0 / lever])  # rows in u = (v, lever omega)
    ba, bb = box_a[bad], box_b[bad]
    if soft is not None:  # what the soft rows may ask: turning within soft_turn_max
        m = len(bad)
        ba = np.concatenate([ba, np.tile(np.array([[[0.0, 1.0], [0.0, -1.0]]]), (m, 1, 1))], 1)
        bb = np.concatenate([bb, np.full((m, 2), soft_turn_max)], axis=1)
    parts_a, parts_b = [ba * scale], [bb]
    parts_v = [np.ones(bb.shape, np.bool_)]
    tiers = [(rows, max_rows, 0.0)] + ([(soft, max_soft, slack)] if soft is not None else [])
    for (rw, ra, rb), keep, loosen in tiers:
        if len(rw) == 0:
            continue
        mine = slot[rw] >= 0
        ra = ra[mine] * scale
        rb = rb[mine] + loosen * np.linalg.norm(ra, axis=1)  # loosen m/s along the unit row
        sa, sb, sv = pad_rows(slot[rw[mine]], ra, rb, len(bad), keep)
        parts_a.append(sa)
        parts_b.append(sb)
        parts_v.append(sv)
    rows_a = np.concatenate(parts_a, axis=1)
    rows_b = np.concatenate(parts_b, axis=1)
    valid = np.concatenate(parts_v, axis=1)
    hard = np.arange(rows_b.shape[1]) < bb.shape[1]
    # with soft rows an infeasible robot goes on to a larger slack or to the safety rows
    # alone, so only the last of those needs the least-violation choice
    return closest_feasible(u, rows_a, rows_b, valid, hard, fallback=soft is None)


def separation_rows(
    xy: Array,
    heading: Array,
    pair_i: Index,
    pair_j: Index,
    pair_clear: Array,
    pair_normal: Array,
    pair_pa: Array,
    pair_pb: Array,
    lever: float,
    depth: float,
    rate: float,
    soft: tuple[Index, Array, Array] | None,
) -> tuple[Index, Array, Array] | None:
    """The separation rule: every robot pair closer than ``depth`` (m) gives each of its
    robots the soft row a . u <= -rate (depth - c) (a its contact row, as in
    :func:`constraints`), appended to ``soft`` (rows for i, then for j); ``soft`` itself
    when no pair is that close."""
    near = pair_clear < depth
    if not near.any():
        return soft
    i, j, c = pair_i[near], pair_j[near], pair_clear[near]
    nrm, pa, pb = pair_normal[near], pair_pa[near], pair_pb[near]
    whos, rows_a, rows_b = [], [], []
    if soft is not None:
        whos.append(soft[0])
        rows_a.append(soft[1])
        rows_b.append(soft[2])
    for who, n, p in ((i, nrm, pa), (j, -nrm, pb)):
        r = p - xy[who] + lever * heading[who]
        whos.append(who)
        rows_a.append(contact_rows(heading[who], r, n))
        rows_b.append(-rate * (depth - c))
    return (
        np.concatenate(whos).astype(np.intp),
        np.concatenate(rows_a),
        np.concatenate(rows_b),
    )
