"""The velocity safety filter's decision, compiled: ``safety.filter_command`` without the
stepped slack ladder.

A robot whose wheel-limited command breaks one of its rows (safety rows from
:mod:`.safety_rows`, soft rows from :mod:`.orca`) by more than ``row_sets.GOVERN_TOL`` is governed:
it gets the command closest to its request u = (v, half_diagonal omega) (both m/s at the
corners) among those that meet

- hard: its wheel box (6 rows, ``safety.wheel_box``), the turning cap
  |omega| <= soft_turn_max (2 rows) and its max_rows tightest safety rows;
- soft: its max_soft tightest soft rows,

the exact 2-D QP, solved incrementally (RVO2's linearProgram2, :mod:`.safety_qp`: O(R)
expected in a robot's R rows) where numpy's ``safety.closest_feasible`` tries every
candidate point (O(R^3)); the closest point is unique, so both give the same command up
to round-off. The rows are those ``safety._solve`` and ``safety.pad_rows`` keep. While
that QP has a solution everything here is ``safety.filter_command``'s arithmetic.

Where it has none, numpy relaxed the soft rows by the first slack of
``safety.SOFT_SLACK`` = (0.02, 0.05, 0.1, 0.2, 0.4) m/s that left a command, and dropped
them (and the turning cap) past the last. Here instead (the issue's infeasible case,
solved exactly) the smallest worst soft violation t* (m/s, along the unit rows in u) over
the hard rows is found by RVO2's linearProgram3 (:mod:`.safety_lp`), and the QP is
solved again with every soft row loosened by t* + SOFT_TOL: the command closest to the
request among those that break no soft row by more than the least possible (numpy's
ladder could return twice that: 0.20 m/s where 0.1005 was possible). The soft rows kept
are the max_soft tightest by b, as in the unrelaxed QP (numpy re-ranked them by the
loosened b at each slack). The turning cap is a hard row whenever the soft rows are (for
a robot with no soft rows too, as numpy's first QP), held at the last command's turn rate
when that is faster (:func:`held_turn_cap`, so it stays within the wheels' reach; numpy
kept it at soft_turn_max), and goes with the soft rows only when the hard rows alone
(box, cap, safety rows) have no common point; then, as numpy does past its last slack,
numpy's candidate QP (``closest_feasible.closest_feasible_rows``, imported, not copied)
over the wheel box and the safety rows alone picks the command with the least worst
safety violation.

The row counts and the turning cap are arguments: ``max_rows`` (safety rows a robot
keeps, ``ControllerParams.safety.max_rows``), ``max_soft`` (soft rows,
``reciprocal.max_rows``) and ``soft_turn_max`` (rad/s, ``reciprocal.turn_max``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.rules.closest_feasible import closest_feasible_rows
from formation_control.rules.row_sets import mark_governed
from formation_control.rules.safety_lp import min_max_violation
from formation_control.rules.safety_qp import (
    by_robot,
    by_robot_of,
    closest_point,
    set_line,
    tightest,
)

Array = NDArray[np.float64]
Index = NDArray[np.intp]
Mask = NDArray[np.bool_]

SOFT_TOL = 1e-9
"""m/s: the soft rows are loosened by t* + SOFT_TOL in the second QP, so that the LP's
round-off (1e-15) never leaves it without a command; the command returned breaks no soft
row by more than t* + SOFT_TOL + ``closest_feasible.TOL`` (2e-9 m/s over the least)."""
N_BOX = 6
"""Wheel-box rows per robot, the first of its rows (``safety.wheel_box``)."""
N_CAPPED = N_BOX + 2
"""The wheel box and the two turning-cap rows: the QP's hard rows."""
CAP_ROOM = 1e-9
"""rad/s the held turning cap lies beyond the last command's turn rate."""


@njit(cache=True, error_model="numpy", inline="always")
def held_turn_cap(box_a: Array, box_b: Array, soft_turn_max: float) -> float:
    """The turning cap (rad/s) of one governed robot: ``soft_turn_max``, or its last
    command's turn rate when that is faster (plus CAP_ROOM): a governed robot's spin
    never grows past the cap.

    Before, a robot spinning faster than the cap, which its wheels cannot bring down to
    the cap in one tick, had hard rows with no common point; the cap went with the soft
    rows, and the spin could grow while the robot was governed (2.0 to 2.8 rad/s beside
    a robot of its own formation, whose corner it then swept 5 mm into). Holding the cap
    at the last turn rate keeps it within reach. The last command's turn rate is the
    centre of the wheel box (box_a (6, 2), box_b (6,), ``safety.wheel_box``; rows 0..3
    bound the wheels, v_L <= b0, -v_L <= b1, v_R <= b2, -v_R <= b3, wheel base
    2 x (-box_a[0, 1])): exact while neither wheel's bound is clipped at its top speed,
    and inside the box in any case."""
    base = -2.0 * box_a[0, 1]
    lo = (-box_b[3] - box_b[0]) / base  # slowest right wheel minus fastest left
    hi = (box_b[2] + box_b[1]) / base  # fastest right wheel minus slowest left
    return max(soft_turn_max, abs(0.5 * (lo + hi)) + CAP_ROOM)


@njit(cache=True, error_model="numpy")
def pad_rows(who: Index, a: Array, b: Array, n: int, keep: int) -> tuple[Array, Array, Mask]:
    """``safety.pad_rows``: sparse rows (R,) of robots ``who`` (values in 0..n-1) as
    padded per-robot arrays a (n, K, 2), b (n, K) and a validity mask (n, K), each robot's
    rows in increasing b (ties in input order, as ``np.lexsort((b, who))``), at most
    ``keep`` of them (its tightest); K = min(keep, most rows of one robot), 0 if R = 0."""
    r = who.shape[0]
    start, order = by_robot(who, n)
    k = min(keep, np.max(start[1:] - start[:-1])) if r > 0 else 0
    aa = np.zeros((n, k, 2))
    bb = np.zeros((n, k))
    valid = np.zeros((n, k), np.bool_)
    sel = np.empty(k, np.intp)
    for g in range(n):
        for c in range(tightest(order, start[g], start[g + 1], b, k, sel)):
            i = sel[c]
            aa[g, c, 0], aa[g, c, 1] = a[i, 0], a[i, 1]
            bb[g, c] = b[i]
            valid[g, c] = True
    return aa, bb, valid


@njit(cache=True, error_model="numpy")
def _tier(
    slot: Index, who: Index, a: Array, b: Array, inv_lever: float, m: int, keep: int
) -> tuple[Array, Array, Mask]:
    """The rows of the M governed robots (``slot`` >= 0) among (who, a, b), omega scaled
    to u = (v, lever omega) (a1 / lever), padded by :func:`pad_rows` (``safety._solve``)."""
    mine = 0
    for i in range(who.shape[0]):
        if slot[who[i]] >= 0:
            mine += 1
    w = np.empty(mine, np.intp)
    ra = np.empty((mine, 2))
    rb = np.empty(mine)
    c = 0
    for i in range(who.shape[0]):
        if slot[who[i]] >= 0:
            w[c] = slot[who[i]]
            ra[c, 0], ra[c, 1] = a[i, 0], a[i, 1] * inv_lever
            rb[c] = b[i]
            c += 1
    return pad_rows(w, ra, rb, m, keep)


@njit(cache=True, error_model="numpy")
def row_blocks(
    bad: Index,
    who: Index,
    a: Array,
    b: Array,
    soft_who: Index,
    soft_a: Array,
    soft_b: Array,
    box_a: Array,
    box_b: Array,
    half_diagonal: float,
    max_rows: int,
    max_soft: int,
    soft_turn_max: float,
) -> tuple[Array, Array, Mask, int]:
    """The QP rows of the governed robots ``bad`` (M,) in u = (v, half_diagonal omega), as
    ``safety._solve`` lays them out with soft rows and no slack: columns 0..5 the wheel
    box (box_a (N, 6, 2), box_b (N, 6)), 6..7 omega <= soft_turn_max and
    -omega <= soft_turn_max (rad/s), then the tightest ``max_rows`` safety rows (who,
    a (R, 2), b), from column ``n_front`` the tightest ``max_soft`` soft rows. Returns
    (rows_a (M, K, 2), rows_b (M, K), valid (M, K), n_front)."""
    n, m = box_b.shape[0], bad.shape[0]
    slot = np.full(n, -1, np.intp)
    for r in range(m):
        slot[bad[r]] = r
    inv = 1.0 / half_diagonal
    ha, hb, hv = _tier(slot, who, a, b, inv, m, max_rows)
    sa, sb, sv = _tier(slot, soft_who, soft_a, soft_b, inv, m, max_soft)
    n_front = N_CAPPED + hb.shape[1]
    k = n_front + sb.shape[1]
    rows_a = np.zeros((m, k, 2))
    rows_b = np.zeros((m, k))
    valid = np.ones((m, k), np.bool_)
    for r in range(m):
        for q in range(N_BOX):
            rows_a[r, q, 0] = box_a[bad[r], q, 0]
            rows_a[r, q, 1] = box_a[bad[r], q, 1] * inv
            rows_b[r, q] = box_b[bad[r], q]
        rows_a[r, N_BOX, 1], rows_a[r, N_BOX + 1, 1] = inv, -inv
        cap = held_turn_cap(box_a[bad[r]], box_b[bad[r]], soft_turn_max)
        rows_b[r, N_BOX], rows_b[r, N_BOX + 1] = cap, cap
        rows_a[r, N_CAPPED:n_front] = ha[r]
        rows_b[r, N_CAPPED:n_front] = hb[r]
        valid[r, N_CAPPED:n_front] = hv[r]
        rows_a[r, n_front:] = sa[r]
        rows_b[r, n_front:] = sb[r]
        valid[r, n_front:] = sv[r]
    return rows_a, rows_b, valid, n_front


@njit(cache=True, error_model="numpy")
def block_slack(
    rows_a: Array, rows_b: Array, valid: Mask, n_front: int
) -> tuple[float, float, float]:
    """t* (m/s) of one robot's block from :func:`row_blocks` (rows_a (K, 2), rows_b (K,),
    valid (K,)): the least worst violation of its soft rows (columns >= n_front) over its
    hard rows (:func:`safety_lp.min_max_violation`). Returns (t*, x, y): inf if the hard
    rows have no common point, 0 without soft rows; (x, y) in u attains t*."""
    k = rows_b.shape[0]
    n_hard, n_soft = 0, 0
    for q in range(k):
        if valid[q]:
            if q < n_front:
                n_hard += 1
            else:
                n_soft += 1
    ha, hb = np.empty((n_hard, 2)), np.empty(n_hard)
    sa, sb = np.empty((n_soft, 2)), np.empty(n_soft)
    ih, js = 0, 0
    for q in range(k):
        if not valid[q]:
            continue
        if q < n_front:
            ha[ih, 0], ha[ih, 1], hb[ih] = rows_a[q, 0], rows_a[q, 1], rows_b[q]
            ih += 1
        else:
            sa[js, 0], sa[js, 1], sb[js] = rows_a[q, 0], rows_a[q, 1], rows_b[q]
            js += 1
    return min_max_violation(ha, hb, sa, sb)


@njit(cache=True, error_model="numpy")
def _loosened(
    u0: float, u1: float, rows_a: Array, rows_b: Array, valid: Mask, n_front: int, slack: float
) -> tuple[bool, float, float]:
    """The QP of one robot's block with its soft rows loosened by ``slack`` m/s along the
    unit row (b + slack |a|, |a|^2 floored at 1e-24 as the QP normalises). Returns
    (found, x, y) in u."""
    k = rows_b.shape[0]
    lines = np.empty((k, 3))
    c = 0
    for q in range(k):
        if not valid[q]:
            continue
        bq = rows_b[q]
        if q >= n_front:
            sq = rows_a[q, 0] * rows_a[q, 0] + rows_a[q, 1] * rows_a[q, 1]
            bq += slack * math.sqrt(max(sq, 1e-24))
        set_line(lines, c, rows_a[q, 0], rows_a[q, 1], bq)
        c += 1
    return closest_point(lines, c, u0, u1)


@njit(cache=True, error_model="numpy")
def _safety_only(
    u0: float, u1: float, rows_a: Array, rows_b: Array, valid: Mask, n_front: int
) -> tuple[float, float]:
    """numpy's last resort for one robot (``safety._solve`` without soft rows): the QP
    over the wheel box (hard) and the safety rows, no turning cap, least worst safety
    violation if none meets them all. Returns (x, y) in u."""
    k = N_BOX + n_front - N_CAPPED
    a1 = np.empty((1, k, 2))
    b1 = np.empty((1, k))
    v1 = np.empty((1, k), np.bool_)
    hard = np.zeros(k, np.bool_)
    hard[:N_BOX] = True
    for c in range(k):
        q = c if c < N_BOX else c + N_CAPPED - N_BOX
        a1[0, c, 0], a1[0, c, 1] = rows_a[q, 0], rows_a[q, 1]
        b1[0, c], v1[0, c] = rows_b[q], valid[q]
    u = np.empty((1, 2))
    u[0, 0], u[0, 1] = u0, u1
    x, _ = closest_feasible_rows(u, a1, b1, v1, hard, True)
    return x[0, 0], x[0, 1]


@njit(cache=True, error_model="numpy")
def infeasible_command(
    u0: float, u1: float, rows_a: Array, rows_b: Array, valid: Mask, n_front: int
) -> tuple[float, float]:
    """The command (x, y) in u of one governed robot whose block (:func:`row_blocks`)
    the QP cannot meet: with soft rows and non-empty hard rows, the closest to u among
    those breaking no soft row by more than t* + SOFT_TOL (the LP's own point in the
    round-off case where that QP finds none); otherwise numpy's last resort
    (:func:`_safety_only`)."""
    has_soft = False
    for q in range(n_front, rows_b.shape[0]):
        has_soft = has_soft or valid[q]
    if has_soft:
        t, px, py = block_slack(rows_a, rows_b, valid, n_front)
        if t < np.inf:
            found, x, y = _loosened(u0, u1, rows_a, rows_b, valid, n_front, t + SOFT_TOL)
            if found:
                return x, y
            return px, py
    return _safety_only(u0, u1, rows_a, rows_b, valid, n_front)


@njit(cache=True, error_model="numpy")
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
    half_diagonal: float,
    soft_who: Index,
    soft_a: Array,
    soft_b: Array,
    max_rows: int,
    max_soft: int,
    soft_turn_max: float,
) -> tuple[Array, Array, Mask]:
    """The safety filter's decision for N robots (``safety.filter_command``, the
    infeasible soft case solved exactly; see the module docstring).

    v_req, omega_req (N,): the request (m/s, rad/s); v_lim, omega_lim (N,): it after the
    wheel limits; who (R,) intp, a (R, 2), b (R,): safety rows a . (v, omega) <= b;
    box_a (N, 6, 2), box_b (N, 6): the wheel box; half_diagonal (m): omega's weight in the
    QP; soft_who (S,), soft_a (S, 2), soft_b (S,): soft rows (empty arrays: none);
    max_rows, max_soft: safety and soft rows a robot keeps (its tightest); soft_turn_max
    (rad/s): the turning cap while soft rows are met.
    Returns (v (N,), omega (N,), governed (N,)): ungoverned robots keep (v_lim,
    omega_lim) (copies)."""
    n = v_req.shape[0]
    governed = np.zeros(n, np.bool_)
    mark_governed(who, a, b, v_lim, omega_lim, governed)
    mark_governed(soft_who, soft_a, soft_b, v_lim, omega_lim, governed)
    v_out, w_out = v_lim.copy(), omega_lim.copy()
    bad = np.flatnonzero(governed)
    if bad.shape[0] == 0:
        return v_out, w_out, governed
    inv = 1.0 / half_diagonal
    h_start, h_order = by_robot_of(who, n, governed)
    s_start, s_order = by_robot_of(soft_who, n, governed)
    raw = np.empty((N_CAPPED + max_rows + max_soft, 3))  # one robot's rows (a0, a1, b) in u
    lines = np.empty_like(raw)
    h_sel = np.empty(max_rows, np.intp)
    s_sel = np.empty(max_soft, np.intp)
    for g in bad:
        for q in range(N_BOX):
            raw[q, 0], raw[q, 1], raw[q, 2] = box_a[g, q, 0], box_a[g, q, 1] * inv, box_b[g, q]
        cap = held_turn_cap(box_a[g], box_b[g], soft_turn_max)
        raw[N_BOX, 0], raw[N_BOX, 1], raw[N_BOX, 2] = 0.0, inv, cap
        raw[N_BOX + 1, 0], raw[N_BOX + 1, 1], raw[N_BOX + 1, 2] = 0.0, -inv, cap
        nh = tightest(h_order, h_start[g], h_start[g + 1], b, max_rows, h_sel)
        for c in range(nh):
            q = h_sel[c]
            raw[N_CAPPED + c, 0], raw[N_CAPPED + c, 1] = a[q, 0], a[q, 1] * inv
            raw[N_CAPPED + c, 2] = b[q]
        n_front = N_CAPPED + nh
        ns = tightest(s_order, s_start[g], s_start[g + 1], soft_b, max_soft, s_sel)
        for c in range(ns):
            q = s_sel[c]
            raw[n_front + c, 0], raw[n_front + c, 1] = soft_a[q, 0], soft_a[q, 1] * inv
            raw[n_front + c, 2] = soft_b[q]
        rows = n_front + ns
        for q in range(rows):
            set_line(lines, q, raw[q, 0], raw[q, 1], raw[q, 2])
        u0, u1 = v_req[g], half_diagonal * omega_req[g]
        found, x, y = closest_point(lines, rows, u0, u1)
        if not found:
            ra, rb, rv = raw[:rows, :2].copy(), raw[:rows, 2].copy(), np.ones(rows, np.bool_)
            x, y = infeasible_command(u0, u1, ra, rb, rv, n_front)
        v_out[g], w_out[g] = x, y / half_diagonal
    return v_out, w_out, governed


@njit(cache=True, error_model="numpy")
def soft_slack(
    box_a: Array,
    box_b: Array,
    a: Array,
    b: Array,
    soft_a: Array,
    soft_b: Array,
    half_diagonal: float,
    max_rows: int,
    max_soft: int,
    soft_turn_max: float,
) -> float:
    """t* (m/s in u = (v, half_diagonal omega)) of one robot, as :func:`filter_command`
    computes it: the least worst violation of its ``max_soft`` tightest soft rows (soft_a
    (S, 2), soft_b (S,)) over its wheel box (box_a (6, 2), box_b (6,)), the turning cap
    ``soft_turn_max`` (rad/s) and its ``max_rows`` tightest safety rows (a (R, 2), b (R,)),
    rows in (v, omega). inf if those hard rows have no common point; 0 if the soft rows
    can all be met."""
    ba = np.empty((1, N_BOX, 2))
    bb = np.empty((1, N_BOX))
    ba[0], bb[0] = box_a, box_b
    rows_a, rows_b, valid, n_front = row_blocks(
        np.zeros(1, np.intp),
        np.zeros(b.shape[0], np.intp),
        a,
        b,
        np.zeros(soft_b.shape[0], np.intp),
        soft_a,
        soft_b,
        ba,
        bb,
        half_diagonal,
        max_rows,
        max_soft,
        soft_turn_max,
    )
    return block_slack(rows_a[0], rows_b[0], valid[0], n_front)[0]
