"""The safety filter's infeasible case, compiled: the smallest worst soft-row violation.

When no command meets every soft row of a robot, the filter
(:mod:`formation_control.rules.safety_filter`) asks for

    t* = min over x in P of max(0, max_k (n_k . x - c_k))

where P is the polygon of the hard rows (the wheel box, the turning cap and the safety
rows) and (n_k, c_k) are the soft rows scaled to unit normals, so t* is in the units of x
(m/s, with omega scaled by the half diagonal as the QP does). This is RVO2's
``linearProgram3`` (van den Berg et al., ``src/Agent.cc``): a 3-D LP in (x, t) solved
incrementally. Soft row i is taken in turn; while the current point meets it within the
current t nothing happens, otherwise the new optimum lies on the plane t = n_i . x - c_i
(Seidel's argument), so a 2-D LP minimises n_i . x over P and the "bisectors"
(n_j - n_i) . x <= c_j - c_i of the earlier soft rows j < i. The current point meets
those strictly, so that LP is never empty (RVO2 keeps the point if round-off says
otherwise). The 2-D LP is RVO2's ``linearProgram2``/``linearProgram1``: rows in turn,
and a row the current point breaks moves it to the best point of that row's line
within the earlier rows, a 1-D LP. RVO2's maximum-speed disk becomes a disk of radius
LP_RADIUS (m/s) that only bounds the search: the wheel box bounds P long before.

Cost: the rows are taken in a fixed pseudo-random order (:func:`shuffled`), so, as in
Seidel's algorithm, a row moves the point of a 2-D LP with probability at most 2/k (k
rows so far) and a soft row needs a new 2-D LP with probability at most 3/i: each 2-D LP
is expected linear in its rows, and about 3 ln S of them are solved, H hard and S soft
rows costing O((H + S) log S) expected, whatever order the rows come in (the RVO2 order
alone was quadratic on rows sorted by angle). Measured: 0.3 us for 10 rows, 2 us for 42
(the default filter's caps: 8 + safety.max_rows = 32 hard, reciprocal.max_rows = 10
soft), 25 us for 296, 1.3 ms for 4,736.

Rows are (a, b) with a . x <= b; a row is divided by |a| as ``closest_feasible`` does
(|a|^2 floored at 1e-24: a zero row is the constant 0 <= b). The optimum is exact (no
row is loosened; t* agrees with an exact LP solver to round-off, 1e-15), but a 1-D LP
counts as empty only when it is empty by more than LP_TOL (m/s of violation), so a P
that is a segment or a point (two opposite rows on one line, a wheel at its limit) is
not lost to round-off; a point so found breaks a row by at most LP_TOL, ten times below
the QP's own tolerance (``closest_feasible.TOL``), so a P the LP finds is one the QP
accepts.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]

LP_RADIUS = 1.0e3
"""m/s: the LP searches within this disk (RVO2's maximum-speed circle); far beyond any
command, only there to keep every 1-D LP bounded."""
LP_TOL = 1.0e-10
"""m/s: a 1-D LP is empty only when its rows conflict by more than this (module docstring)."""
SEED = 20250101
"""Seed of the LP's fixed row order (:func:`shuffled`)."""
RESOLVE_TOL = 1.0e-13
"""m/s: a soft row broken by no more than t + this leaves the LP's point where it is (so
rows that are all active at the optimum are not solved again for round-off); the t*
returned is still the worst violation at the point returned."""
PARALLEL = 1.0e-12
"""|sin| of the angle between two lines below which the 1-D LP treats them as parallel."""


@njit(cache=True, error_model="numpy", inline="always")
def unit_row(a0: float, a1: float, b: float) -> tuple[float, float, float]:
    """Row a . x <= b as (n0, n1, c) with n = a / |a|, c = b / |a|, |a|^2 floored at
    1e-24 as in ``closest_feasible.closest_feasible_rows``; a row that small becomes the
    constant 0 <= c (n = 0), so n . x - c is its violation in the units of x."""
    sq = a0 * a0 + a1 * a1
    if sq < 1e-24:
        return 0.0, 0.0, b / 1e-12
    nn = math.sqrt(sq)
    return a0 / nn, a1 / nn, b / nn


@njit(cache=True, error_model="numpy", inline="always")
def excess(lines: Array, k: int, x: float, y: float) -> float:
    """Violation n_k . (x, y) - c_k of line k of ``lines`` (L, 3) rows (n0, n1, c)."""
    return lines[k, 0] * x + lines[k, 1] * y - lines[k, 2]


@njit(cache=True, error_model="numpy")
def line_program(
    lines: Array, k: int, ox: float, oy: float, direction: bool, radius: float
) -> tuple[bool, float, float]:
    """RVO2's linearProgram1: the best point on line k of ``lines`` (L, 3) (unit rows
    (n0, n1, c), the line n_k . x = c_k) that meets lines 0..k-1 and |x| <= radius.

    ``direction``: minimise (ox, oy) . x; otherwise the point closest to (ox, oy). Lines
    within PARALLEL of parallel to line k are kept or fail as a whole. Returns
    (found, x, y); not found means lines 0..k within the disk have no common point
    (they conflict by more than LP_TOL); a point found breaks none by more than that."""
    nx, ny, c = lines[k, 0], lines[k, 1], lines[k, 2]
    if nx * nx + ny * ny < 0.5:  # a constant row, called only when it fails: empty
        return False, 0.0, 0.0
    px, py = c * nx, c * ny  # the point of the line nearest the origin
    dx, dy = -ny, nx  # along the line
    disc = radius * radius - c * c
    if disc < 0.0:
        return False, 0.0, 0.0
    s_hi = math.sqrt(disc)
    s_lo = -s_hi
    for j in range(k):
        denom = lines[j, 0] * dx + lines[j, 1] * dy
        num = lines[j, 2] - (lines[j, 0] * px + lines[j, 1] * py)
        if abs(denom) <= PARALLEL:
            if num < -LP_TOL:
                return False, 0.0, 0.0
            continue
        s = num / denom
        if denom > 0.0:
            s_hi = min(s_hi, s)
        else:
            s_lo = max(s_lo, s)
        if s_lo > s_hi + LP_TOL:  # |denom| <= 1: s_hi then breaks a row by <= LP_TOL
            return False, 0.0, 0.0
    if s_lo > s_hi:
        s_lo = s_hi
    if direction:
        s = s_lo if ox * dx + oy * dy >= 0.0 else s_hi
    else:
        s = min(max(dx * (ox - px) + dy * (oy - py), s_lo), s_hi)
    return True, px + s * dx, py + s * dy


@njit(cache=True, error_model="numpy")
def plane_program(
    lines: Array, count: int, ox: float, oy: float, direction: bool, radius: float
) -> tuple[int, float, float]:
    """RVO2's linearProgram2 over the first ``count`` lines of ``lines`` (L, 3): the
    point of |x| <= radius meeting them that minimises (ox, oy) . x (``direction``) or
    is closest to (ox, oy). Lines in turn; one the point breaks moves it to the best
    point of that line (:func:`line_program`). Returns (count, x, y) when solved, else
    (i, x, y): lines 0..i have no common point, and (x, y) meets lines 0..i-1."""
    norm = math.sqrt(ox * ox + oy * oy)
    if direction:  # the disk's lowest point, (0, 0) for a zero direction
        x, y = (-radius * ox / norm, -radius * oy / norm) if norm > 0.0 else (0.0, 0.0)
    else:  # the target, or its nearest point of the disk
        x, y = (radius * ox / norm, radius * oy / norm) if norm > radius else (ox, oy)
    for i in range(count):
        if excess(lines, i, x, y) > 0.0:
            found, nx_, ny_ = line_program(lines, i, ox, oy, direction, radius)
            if not found:
                return i, x, y
            x, y = nx_, ny_
    return count, x, y


@njit(cache=True, error_model="numpy")
def shuffled(n: int) -> NDArray[np.intp]:
    """A fixed pseudo-random permutation of 0..n-1 (Fisher-Yates drawing j in 0..i from
    the high bits of the LCG s <- (1103515245 s + 12345) mod 2^31, s = SEED first): the
    same for every call, so the LP is reproducible, and unrelated to the rows, so the
    incremental LP's expected cost does not depend on the order they come in (Seidel)."""
    perm = np.arange(n)
    s = SEED
    for i in range(n - 1, 0, -1):
        s = (1103515245 * s + 12345) % 2147483648
        j = (s * (i + 1)) // 2147483648
        perm[i], perm[j] = perm[j], perm[i]
    return perm


@njit(cache=True, error_model="numpy")
def min_max_violation(
    hard_a: Array, hard_b: Array, soft_a: Array, soft_b: Array
) -> tuple[float, float, float]:
    """t* = min over x meeting every hard row of max(0, max_k soft violation), for one
    robot (RVO2's linearProgram3; see the module docstring).

    hard_a (H, 2), hard_b (H,), soft_a (S, 2), soft_b (S,): rows a . x <= b, x in any
    units (the filter passes u = (v, half_diagonal omega), m/s); violations are measured
    along unit rows, so t* is in the units of x. Returns (t*, x, y) with (x, y) a point
    meeting the hard rows (within LP_TOL) at which the worst soft violation is t*.
    Empty hard rows (within LP_RADIUS): (inf, 0, 0). No soft rows, or all met at once:
    t* = 0."""
    n_hard, n_soft = hard_b.shape[0], soft_b.shape[0]
    lines = np.empty((n_hard + n_soft, 3))  # hard rows, then soft, each in shuffled order
    order = shuffled(n_hard)
    for k in range(n_hard):
        q = order[k]
        n0, n1, c = unit_row(hard_a[q, 0], hard_a[q, 1], hard_b[q])
        lines[k, 0], lines[k, 1], lines[k, 2] = n0, n1, c
    order = shuffled(n_soft)
    for k in range(n_soft):
        q = order[k]
        n0, n1, c = unit_row(soft_a[q, 0], soft_a[q, 1], soft_b[q])
        lines[n_hard + k, 0], lines[n_hard + k, 1], lines[n_hard + k, 2] = n0, n1, c
    # every row as a hard one: RVO2's first linearProgram2, from the origin
    fail, x, y = plane_program(lines, n_hard + n_soft, 0.0, 0.0, False, LP_RADIUS)
    if fail < n_hard:
        return np.inf, 0.0, 0.0
    if fail == n_hard + n_soft:
        return 0.0, x, y
    # linearProgram3 from the first soft row that failed
    proj = np.empty((n_hard + n_soft, 3))
    proj[:n_hard] = lines[:n_hard]
    t = 0.0
    for i in range(fail, n_hard + n_soft):
        if excess(lines, i, x, y) <= t + RESOLVE_TOL:
            continue
        count = n_hard
        for j in range(n_hard, i):  # soft row j no worse than soft row i
            m0, m1 = lines[j, 0] - lines[i, 0], lines[j, 1] - lines[i, 1]
            norm = math.sqrt(m0 * m0 + m1 * m1)
            if norm <= PARALLEL:  # the same normal: j no worse than i anywhere (else i
                continue  # could not break t where j meets it)
            proj[count, 0], proj[count, 1] = m0 / norm, m1 / norm
            proj[count, 2] = (lines[j, 2] - lines[i, 2]) / norm
            count += 1
        got, nx_, ny_ = plane_program(proj, count, lines[i, 0], lines[i, 1], True, LP_RADIUS)
        if got == count:  # else round-off: keep the point, as RVO2 does
            x, y = nx_, ny_
        t = max(excess(lines, i, x, y), 0.0)
    worst = 0.0  # t* is the worst violation of the point returned
    for k in range(n_hard, n_hard + n_soft):
        worst = max(worst, excess(lines, k, x, y))
    return worst, x, y
