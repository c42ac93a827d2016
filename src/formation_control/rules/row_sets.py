"""Row sets of the safety filter, compiled: the governed test and picking and joining
rows a . (v, omega) <= b.

A robot whose command breaks one of its rows by more than GOVERN_TOL is governed
(:func:`mark_governed`, the test of ``safety.filter_command``). The filter reads only the
governed robots' rows, so the step hands it theirs alone (:func:`rows_of`,
:func:`join_rows`). Rows are (who (R,) robot index, a (R, 2), b (R,)) in (m/s, rad/s).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]
Index = NDArray[np.intp]
Mask = NDArray[np.bool_]

GOVERN_TOL = 1e-9
"""A row broken by more than this (in its own units) governs the robot (numpy's test)."""
QUIET_TOL = 1e-9
"""m, m/s: the margin by which a bound proving a row idle must hold (the bounds of
``rules.corner_contacts`` and ``rules.orca_governing``; the rows' round-off and
GOVERN_TOL lie far below)."""


@njit(cache=True, error_model="numpy", inline="always")
def row_excess(a0: float, a1: float, b: float, v: float, omega: float) -> float:
    """By how much the command (v m/s, omega rad/s) breaks the row a . (v, omega) <= b,
    in the row's units (numpy's governed test: > GOVERN_TOL governs)."""
    return a0 * v + a1 * omega - b


@njit(cache=True, error_model="numpy")
def mark_governed(who: Index, a: Array, b: Array, v: Array, omega: Array, governed: Mask) -> None:
    """The governed test of the safety filter over rows who (R,), a (R, 2), b (R,):
    sets governed[who[k]] (governed (N,) bool, in place) where the command (v, omega)
    (N,) m/s, rad/s of robot who[k] breaks row k by more than GOVERN_TOL
    (:func:`row_excess`)."""
    for k in range(who.shape[0]):
        i = who[k]
        if row_excess(a[k, 0], a[k, 1], b[k], v[i], omega[i]) > GOVERN_TOL:
            governed[i] = True


@njit(cache=True, error_model="numpy")
def join_rows(
    who: Index, a: Array, b: Array, who2: Index, a2: Array, b2: Array
) -> tuple[Index, Array, Array]:
    """Rows who (R,), a (R, 2), b (R,) followed by who2 (R2,), a2 (R2, 2), b2 (R2,);
    the first three themselves when R2 = 0."""
    if who2.shape[0] == 0:
        return who, a, b
    m = who.shape[0]
    total = m + who2.shape[0]
    w = np.empty(total, np.intp)
    aa = np.empty((total, 2))
    bb = np.empty(total)
    w[:m], aa[:m], bb[:m] = who, a, b
    w[m:], aa[m:], bb[m:] = who2, a2, b2
    return w, aa, bb


@njit(cache=True, error_model="numpy")
def rows_of(who: Index, a: Array, b: Array, mask: Mask) -> tuple[Index, Array, Array]:
    """The rows who (R,), a (R, 2), b (R,) of the robots in ``mask`` (N,) bool, in their
    order (the filter reads only governed robots' rows)."""
    count = 0
    for k in range(who.shape[0]):
        count += 1 if mask[who[k]] else 0
    w = np.empty(count, np.intp)
    aa = np.empty((count, 2))
    bb = np.empty(count)
    row = 0
    for k in range(who.shape[0]):
        if mask[who[k]]:
            w[row], aa[row, 0], aa[row, 1], bb[row] = who[k], a[k, 0], a[k, 1], b[k]
            row += 1
    return w, aa, bb
