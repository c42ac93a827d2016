"""The safety filter's QP, compiled: the command closest to a request within a robot's rows.

A governed robot's command is the point x of the plane closest to its request u (both in
u = (v, half_diagonal omega), m/s) among those meeting its rows a . x <= b. That point is
unique (a strictly convex cost over a convex polygon), and RVO2's ``linearProgram2`` with
``optimizeDirection = false`` finds it incrementally (van den Berg et al.,
``src/Agent.cc``): rows in turn, and a row the current point breaks moves it to the point
of that row's line closest to u within the earlier rows (a 1-D problem: the projection
clamped to an interval). By Seidel's argument the optimum over rows 0..i either meets row
i already or lies on its line, so the point after the last row is the optimum, found in
O(R) expected (O(R^2) at worst) for R rows, where the candidate enumeration of
``closest_feasible.closest_feasible_rows`` (u, its projection on every row, the meeting
point of every pair, the closest one meeting every row) costs O(R^3). Both give the same
point up to round-off (1e-12 on the filter's rows); the solver is
:func:`formation_control.rules.safety_lp.plane_program` (imported, not copied), whose
1-D problems count as empty only beyond ``safety_lp.LP_TOL`` (1e-10 m/s).

The filter keeps a robot's tightest rows (smallest b, ties in input order): the rows of
one robot are found through a stable counting sort by robot (:func:`by_robot`) and the
tightest picked by :func:`tightest`, as ``safety.pad_rows`` picks them.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.rules.safety_lp import LP_RADIUS, plane_program, unit_row

Array = NDArray[np.float64]
Index = NDArray[np.intp]


@njit(cache=True, error_model="numpy")
def by_robot(who: Index, n: int) -> tuple[Index, Index]:
    """Rows grouped by robot, a stable counting sort: who (R,) robot of each row (values
    in 0..n-1). Returns (start (n + 1,), order (R,)): robot g's rows are
    order[start[g]:start[g + 1]], in input order."""
    r = who.shape[0]
    start = np.zeros(n + 1, np.intp)
    ascending = True
    for i in range(1, r):
        if who[i] < who[i - 1]:
            ascending = False
            break
    if ascending:  # runs counted at once: one increment a row would wait on the last
        i = 0
        while i < r:
            e = i + 1
            while e < r and who[e] == who[i]:
                e += 1
            start[who[i] + 1] = e - i
            i = e
    else:
        for i in range(r):
            start[who[i] + 1] += 1
    for g in range(n):
        start[g + 1] += start[g]
    if ascending:  # already in robot order
        return start, np.arange(r)
    fill = start[:n].copy()
    order = np.empty(r, np.intp)
    for i in range(r):
        order[fill[who[i]]] = i
        fill[who[i]] += 1
    return start, order


@njit(cache=True, error_model="numpy")
def by_robot_of(who: Index, n: int, mask: NDArray[np.bool_]) -> tuple[Index, Index]:
    """:func:`by_robot` for the rows of the robots in ``mask`` (n,) only (the governed
    robots of the safety filter): the others' rows are skipped and their groups empty.
    Returns (start (n + 1,), order (R',)), R' the rows of masked robots."""
    r = who.shape[0]
    start = np.zeros(n + 1, np.intp)
    for i in range(r):
        if mask[who[i]]:
            start[who[i] + 1] += 1
    for g in range(n):
        start[g + 1] += start[g]
    fill = start[:n].copy()
    order = np.empty(start[n], np.intp)
    for i in range(r):
        if mask[who[i]]:
            order[fill[who[i]]] = i
            fill[who[i]] += 1
    return start, order


@njit(cache=True, error_model="numpy")
def tightest(order: Index, lo: int, hi: int, b: Array, keep: int, out: Index) -> int:
    """The at most ``keep`` rows of order[lo:hi] with the smallest b (R,), in increasing
    b, ties in their order there (the first ``keep`` of a stable sort by b, as
    ``np.argsort(kind="mergesort")``), written to out[:count]. Returns count =
    min(keep, hi - lo). A stable insertion sort: a robot has tens of rows."""
    count = 0
    if keep <= 0:
        return 0
    for p in range(lo, hi):
        q = order[p]
        bq = b[q]
        if count == keep and not bq < b[out[count - 1]]:
            continue  # no tighter than the loosest kept (ties: the earlier stays)
        c = count if count < keep else keep - 1
        while c > 0 and bq < b[out[c - 1]]:
            out[c] = out[c - 1]
            c -= 1
        out[c] = q
        if count < keep:
            count += 1
    return count


@njit(cache=True, error_model="numpy", inline="always")
def set_line(lines: Array, k: int, a0: float, a1: float, b: float) -> None:
    """Row a0 x + a1 y <= b as unit line k of ``lines`` (L, 3) (``safety_lp.unit_row``)."""
    n0, n1, c = unit_row(a0, a1, b)
    lines[k, 0], lines[k, 1], lines[k, 2] = n0, n1, c


@njit(cache=True, error_model="numpy")
def closest_point(lines: Array, count: int, u0: float, u1: float) -> tuple[bool, float, float]:
    """The point closest to (u0, u1) meeting the first ``count`` unit lines (n0, n1, c)
    of ``lines`` (L, 3) (n . x <= c; see the module docstring), within the disk of radius
    ``safety_lp.LP_RADIUS``. Returns (found, x, y); not found: the lines have no common
    point (they conflict by more than ``safety_lp.LP_TOL``), (x, y) is then meaningless."""
    got, x, y = plane_program(lines, count, u0, u1, False, LP_RADIUS)
    return got == count, x, y
