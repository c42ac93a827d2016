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
def closest_feasible_rows(
    u: Array, a: Array, b: Array, valid: NDArray[np.bool_], hard: NDArray[np.bool_]
) -> tuple[Array, NDArray[np.bool_]]:
    """u (M, 2), a (M, K, 2), b (M, K), valid (M, K), hard (K,): see
    ``safety.closest_feasible``. Returns (x (M, 2), feasible (M,))."""
    m, k = b.shape
    out = np.empty((m, 2))
    feasible = np.zeros(m, dtype=np.bool_)
    an = np.empty((k, 2))
    bn = np.empty(k)
    for r in range(m):
        for q in range(k):
            nn = math.sqrt(max(a[r, q, 0] * a[r, q, 0] + a[r, q, 1] * a[r, q, 1], 1e-24))
            an[q, 0] = a[r, q, 0] / nn
            an[q, 1] = a[r, q, 1] / nn
            bn[q] = b[r, q] / nn
        ux, uy = u[r, 0], u[r, 1]
        best_cost, best_x, best_y = np.inf, ux, uy
        fb_score, fb_x, fb_y = np.inf, ux, uy
        vr = valid[r]
        # candidates in the reference's order: u, projections, pairwise meeting points
        for c in range(1 + k + k * (k - 1) // 2):
            if c == 0:
                x, y = ux, uy
            elif c <= k:
                q = c - 1
                if not vr[q]:
                    continue
                viol = an[q, 0] * ux + an[q, 1] * uy - bn[q]
                x, y = ux - viol * an[q, 0], uy - viol * an[q, 1]
            else:
                # c - 1 - k -> (p, q) in np.triu_indices(k, 1) order
                t = c - 1 - k
                p = 0
                while t >= k - 1 - p:
                    t -= k - 1 - p
                    p += 1
                q = p + 1 + t
                if not (vr[p] and vr[q]):
                    continue
                det = an[p, 0] * an[q, 1] - an[p, 1] * an[q, 0]
                if abs(det) <= 1e-9:
                    continue
                x = (bn[p] * an[q, 1] - bn[q] * an[p, 1]) / det
                y = (an[p, 0] * bn[q] - an[q, 0] * bn[p]) / det
            hard_ok, worst = _score(x, y, an, bn, vr, hard)
            if not hard_ok:
                continue
            cost = (x - ux) ** 2 + (y - uy) ** 2
            if worst <= TOL:
                if cost < best_cost:
                    best_cost, best_x, best_y = cost, x, y
            else:
                s = max(worst, 0.0) * 1e6 + cost
                if s < fb_score:
                    fb_score, fb_x, fb_y = s, x, y
        if best_cost < np.inf:
            out[r, 0], out[r, 1] = best_x, best_y
            feasible[r] = True
        else:
            out[r, 0], out[r, 1] = fb_x, fb_y
    return out, feasible
