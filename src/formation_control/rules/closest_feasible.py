"""Compiled (numba) kernel behind ``safety.closest_feasible``: the exact 2-D QP per robot.

Same candidates and the same choice as the numpy reference
``safety.closest_feasible_numpy`` (the request, its projection on every row, the meeting
point of every pair of rows; the closest one meeting every row, else the one meeting the
hard rows with the least worst violation), one robot at a time inside compiled code, so
the (M, C, K) candidate-by-row array of the numpy version is never built. Ties between
candidates go to the first in that order, as ``np.argmin`` does; the results agree with
the reference to round-off (1e-12). ``safety`` imports it on the first call.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]

TOL = 1e-9


@njit(cache=True, nogil=True)
def _score(
    x: float, y: float, an: Array, bn: Array, valid: NDArray[np.bool_], hard: NDArray[np.bool_]
) -> tuple[bool, float]:
    """(hard rows hold, worst safety violation) of the point (x, y) for one robot."""
    hard_ok = True
    worst = -np.inf
    for k in range(bn.shape[0]):
        if not valid[k]:
            continue
        v = an[k, 0] * x + an[k, 1] * y - bn[k]
        if hard[k]:
            if v > TOL:
                hard_ok = False
        elif v > worst:
            worst = v
    return hard_ok, worst


@njit(cache=True, nogil=True)
def _meets(x: float, y: float, an: Array, bn: Array, valid: NDArray[np.bool_]) -> bool:
    """Whether the point (x, y) meets every valid row of one robot (within TOL)."""
    for k in range(bn.shape[0]):
        if valid[k] and an[k, 0] * x + an[k, 1] * y - bn[k] > TOL:
            return False
    return True


@njit(cache=True, nogil=True)
def closest_feasible_rows(
    u: Array,
    a: Array,
    b: Array,
    valid: NDArray[np.bool_],
    hard: NDArray[np.bool_],
    fallback: bool = True,
) -> tuple[Array, NDArray[np.bool_]]:
    """u (M, 2), a (M, K, 2), b (M, K), valid (M, K), hard (K,): see
    ``safety.closest_feasible``. Returns (x (M, 2), feasible (M,)).

    Every candidate's cost (distance to u, squared) is computed first and the candidates
    are tried cheapest first (a stable sort, so ties keep the reference's order); the
    first that meets every row is the reference's choice, found after a few checks of
    K rows instead of all C of them. Only when none does, and ``fallback`` is set, are
    all candidates scored for the least worst violation; without it such a robot's x
    is u (its caller discards it)."""
    m, k = b.shape
    n_cand = 1 + k + k * (k - 1) // 2
    out = np.empty((m, 2))
    feasible = np.zeros(m, dtype=np.bool_)
    an = np.empty((k, 2))
    bn = np.empty(k)
    cx = np.empty(n_cand)
    cy = np.empty(n_cand)
    cost = np.empty(n_cand)
    pp = np.empty(n_cand, np.intp)  # pair (p, q) of each meeting-point candidate,
    qq = np.empty(n_cand, np.intp)  # in np.triu_indices(k, 1) order
    c = 1 + k
    for p in range(k):
        for q in range(p + 1, k):
            pp[c], qq[c] = p, q
            c += 1
    for r in range(m):
        for q in range(k):
            nn = math.sqrt(max(a[r, q, 0] * a[r, q, 0] + a[r, q, 1] * a[r, q, 1], 1e-24))
            an[q, 0] = a[r, q, 0] / nn
            an[q, 1] = a[r, q, 1] / nn
            bn[q] = b[r, q] / nn
        ux, uy = u[r, 0], u[r, 1]
        vr = valid[r]
        # candidates in the reference's order: u, projections, pairwise meeting points
        for c in range(n_cand):
            cost[c] = np.inf
            if c == 0:
                x, y = ux, uy
            elif c <= k:
                q = c - 1
                if not vr[q]:
                    continue
                viol = an[q, 0] * ux + an[q, 1] * uy - bn[q]
                x, y = ux - viol * an[q, 0], uy - viol * an[q, 1]
            else:
                p, q = pp[c], qq[c]
                if not (vr[p] and vr[q]):
                    continue
                det = an[p, 0] * an[q, 1] - an[p, 1] * an[q, 0]
                if abs(det) <= 1e-9:
                    continue
                x = (bn[p] * an[q, 1] - bn[q] * an[p, 1]) / det
                y = (an[p, 0] * bn[q] - an[q, 0] * bn[p]) / det
            cx[c], cy[c] = x, y
            cost[c] = (x - ux) ** 2 + (y - uy) ** 2
        order = np.argsort(cost, kind="mergesort")
        out[r, 0], out[r, 1] = ux, uy
        for c in order:
            if cost[c] == np.inf:
                break
            if cost[c] != cost[c]:  # NaN: never chosen, as in the reference
                continue
            if _meets(cx[c], cy[c], an, bn, vr):
                out[r, 0], out[r, 1] = cx[c], cy[c]
                feasible[r] = True
                break
        if feasible[r] or not fallback:
            continue
        fb_score = np.inf
        for c in range(n_cand):
            if cost[c] == np.inf:
                continue
            hard_ok, worst = _score(cx[c], cy[c], an, bn, vr, hard)
            if not hard_ok:
                continue
            s = max(worst, 0.0) * 1e6 + cost[c]
            if s < fb_score:
                fb_score, out[r, 0], out[r, 1] = s, cx[c], cy[c]
    return out, feasible
