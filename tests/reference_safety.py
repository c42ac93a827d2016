"""The numpy/scipy reference of the safety filter's decision (tests only).

:func:`filter_command` is what the compiled ``rules.safety_filter.filter_command``
computes, written independently: the QP is ``safety.closest_feasible_numpy`` (the
vectorised candidate enumeration, not the compiled kernel) and the infeasible soft case
is a linear program solved by scipy's HiGHS instead of the compiled incremental LP.

A robot whose wheel-limited command breaks one of its safety or soft rows by more than
GOVERN_TOL is governed. Its command is the point closest to its request in
u = (v, lever omega) (m/s at the corners) that meets

- hard: its wheel box (6 rows), the turning cap |omega| <= soft_turn_max, or <= its last
  command's |omega| when that is faster (2 rows, :func:`held_turn_cap`), and its
  max_rows tightest safety rows (smallest b);
- soft: its max_soft tightest soft rows (smallest b, the original b throughout),

rows laid out in that order. Where no point meets them all and the robot has soft rows,
t* = min over the hard rows of the worst soft violation (m/s along the unit rows in u)
is found by ``scipy.optimize.linprog`` over (u, t), and the QP is solved again with every
soft row loosened by t* + SOFT_TOL (the LP's point if even that finds none). Where the
hard rows have no common point, or the robot has no soft rows, the QP over the wheel box
(hard) and its safety rows alone (no turning cap) returns the least worst safety
violation. No slack ladder.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linprog

from numpy_ref import safety

Array = NDArray[np.float64]
Index = NDArray[np.intp]
Mask = NDArray[np.bool_]

GOVERN_TOL = 1e-9
"""A row broken by more than this (its own units) governs the robot."""
SOFT_TOL = 1e-9
"""m/s: the soft rows are loosened by t* + SOFT_TOL in the second QP."""
N_BOX = 6
"""Wheel-box rows per robot."""
N_CAPPED = N_BOX + 2
"""The wheel box and the turning cap: the QP's hard rows."""
LP_TOL = 1e-10
"""HiGHS's primal and dual feasibility tolerances for t*."""


def _tier(
    slot: Index, rows: tuple[Index, Array, Array], scale: Array, m: int, keep: int
) -> tuple[Array, Array, Mask]:
    """The rows (who, a, b) of the M governed robots (slot >= 0) in u, padded per robot,
    each robot's ``keep`` tightest by b (``safety.pad_rows``)."""
    rw, ra, rb = rows
    mine = slot[rw] >= 0
    if not np.any(mine):
        return np.zeros((m, 0, 2)), np.zeros((m, 0)), np.zeros((m, 0), np.bool_)
    return safety.pad_rows(slot[rw[mine]], ra[mine] * scale, rb[mine], m, keep)


def _unit(a: Array, b: Array) -> tuple[Array, Array]:
    """Rows divided by |a| (|a|^2 floored at 1e-24, as the QP does)."""
    norm = np.sqrt(np.maximum(np.einsum("kd,kd->k", a, a), 1e-24))
    return a / norm[:, None], b / norm


def min_max_violation(
    hard_a: Array, hard_b: Array, soft_a: Array, soft_b: Array
) -> tuple[float, Array]:
    """t* = min over x meeting the hard rows of max(0, worst soft violation), by linprog
    over (x0, x1, t): minimise t s.t. hard rows, n_k . x - t <= c_k (unit soft rows),
    t >= 0. Returns (t*, x (2,)); (inf, 0) when the hard rows have no common point."""
    ha, hb = _unit(hard_a, hard_b)
    sa, sb = _unit(soft_a, soft_b)
    a_ub = np.concatenate(
        [
            np.concatenate([ha, np.zeros((len(hb), 1))], axis=1),
            np.concatenate([sa, -np.ones((len(sb), 1))], axis=1),
        ]
    )
    b_ub = np.concatenate([hb, sb])
    res = linprog(
        np.array([0.0, 0.0, 1.0]),
        A_ub=a_ub,
        b_ub=b_ub,
        bounds=[(None, None), (None, None), (0.0, None)],
        method="highs-ds",
        options={"primal_feasibility_tolerance": LP_TOL, "dual_feasibility_tolerance": LP_TOL},
    )
    if res.status == 2:
        return np.inf, np.zeros(2)
    if res.status != 0:
        raise RuntimeError(f"linprog: {res.message}")
    x = np.asarray(res.x[:2], dtype=np.float64)
    return max(float(np.max(sa @ x - sb, initial=0.0)), 0.0), x


def _qp(u: Array, a: Array, b: Array, valid: Mask, n_hard: int) -> tuple[Array, bool]:
    """``safety.closest_feasible_numpy`` for one robot (first ``n_hard`` rows hard)."""
    hard = np.arange(len(b)) < n_hard
    x, ok = safety.closest_feasible_numpy(u[None], a[None], b[None], valid[None], hard)
    return x[0], bool(ok[0])


def infeasible_command(u: Array, a: Array, b: Array, valid: Mask, n_front: int) -> Array:
    """The command (in u) of one governed robot whose block (a (K, 2), b (K,), valid (K,),
    soft rows from column ``n_front``) the QP cannot meet (module docstring)."""
    soft = valid.copy()
    soft[:n_front] = False
    if np.any(soft):
        hard = valid.copy()
        hard[n_front:] = False
        t, px = min_max_violation(a[hard], b[hard], a[soft], b[soft])
        if np.isfinite(t):
            loose = b.copy()
            norm = np.sqrt(np.maximum(np.einsum("kd,kd->k", a, a), 1e-24))
            loose[n_front:] += (t + SOFT_TOL) * norm[n_front:]
            x, ok = _qp(u, a, loose, valid, N_CAPPED)
            return x if ok else px
    # the wheel box (hard) and the safety rows alone, least worst violation
    keep = np.r_[np.arange(N_BOX), np.arange(N_CAPPED, n_front)]
    x, _ = _qp(u, a[keep], b[keep], valid[keep], N_BOX)
    return x


def held_turn_cap(box_a: Array, box_b: Array, soft_turn_max: float) -> Array:
    """(M,) turning caps, rad/s: soft_turn_max, or the last command's |omega| (the centre
    of each wheel box (M, 6, 2), (M, 6)) plus 1e-9 when that is faster."""
    base = -2.0 * box_a[:, 0, 1]
    last = 0.5 * ((box_b[:, 2] - box_b[:, 3]) - (box_b[:, 0] - box_b[:, 1])) / base
    return np.maximum(soft_turn_max, np.abs(last) + 1e-9)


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
) -> tuple[Array, Array, Mask]:
    """The safety filter's decision for N robots (module docstring); the arguments as
    ``safety.filter_command``'s (``max_rows``, ``max_soft``, ``soft_turn_max``:
    ``ControllerParams.safety.max_rows``, ``reciprocal.max_rows``,
    ``reciprocal.turn_max``). Returns (v, omega, governed (N,))."""
    n = v_req.shape[0]
    governed = np.zeros(n, dtype=np.bool_)
    if soft is None:
        soft = (np.zeros(0, np.intp), np.zeros((0, 2)), np.zeros(0))
    for rw, ra, rb in ((who, a, b), soft):
        over = ra[:, 0] * v_lim[rw] + ra[:, 1] * omega_lim[rw] - rb > GOVERN_TOL
        governed[rw[over]] = True
    v_out, w_out = v_lim.copy(), omega_lim.copy()
    bad = np.flatnonzero(governed)
    m = len(bad)
    if m == 0:
        return v_out, w_out, governed
    slot = np.full(n, -1, dtype=np.intp)
    slot[bad] = np.arange(m)
    scale = np.array([1.0, 1.0 / lever])  # rows in u = (v, lever omega)
    cap_a = np.tile(np.array([[[0.0, 1.0], [0.0, -1.0]]]), (m, 1, 1)) * scale
    ha, hb, hv = _tier(slot, (who, a, b), scale, m, max_rows)
    sa, sb, sv = _tier(slot, soft, scale, m, max_soft)
    rows_a = np.concatenate([box_a[bad] * scale, cap_a, ha, sa], axis=1)
    cap = held_turn_cap(box_a[bad], box_b[bad], soft_turn_max)
    rows_b = np.concatenate([box_b[bad], np.repeat(cap[:, None], 2, axis=1), hb, sb], axis=1)
    valid = np.concatenate([np.ones((m, N_CAPPED), np.bool_), hv, sv], axis=1)
    n_front = N_CAPPED + hb.shape[1]
    u = np.stack([v_req[bad], lever * omega_req[bad]], axis=1)
    hard = np.arange(rows_b.shape[1]) < N_CAPPED
    x, feasible = safety.closest_feasible_numpy(u, rows_a, rows_b, valid, hard)
    for r in np.flatnonzero(~feasible):
        x[r] = infeasible_command(u[r], rows_a[r], rows_b[r], valid[r], n_front)
    v_out[bad], w_out[bad] = x[:, 0], x[:, 1] / lever
    return v_out, w_out, governed
