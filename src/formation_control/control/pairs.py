"""Neighbour pairs (the paper's d_ij < P) for the compiled step: a cell list in numba.

The robots are binned into square cells of side P (a counting sort); each robot scans
its own and the eight surrounding cells for partners of higher index. Pairs come out in
lexicographic order (i ascending, then j), the order of
:func:`formation_control.neighbours.neighbour_pairs`, so sums over pairs and the
tie-breaking of the rules that rank pairs match it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]
Index = NDArray[np.intp]


@njit(cache=True, error_model="numpy")
def neighbour_pairs(xy: Array, radius: float) -> tuple[Index, Index]:
    """Every pair (i < j) of robots whose centres are closer than ``radius`` (m).

    xy (N, 2) m. Returns two (K,) index arrays in lexicographic order. Non-finite
    positions have no neighbours."""
    n = xy.shape[0]
    if n < 2:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    r2 = radius * radius
    x0, y0 = np.inf, np.inf
    x1, y1 = -np.inf, -np.inf
    for a in range(n):
        x, y = xy[a, 0], xy[a, 1]
        if math.isfinite(x) and math.isfinite(y):
            x0, y0, x1, y1 = min(x0, x), min(y0, y), max(x1, x), max(y1, y)
    if not x0 <= x1:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    side = max(radius, 1e-9)
    w = min(int((x1 - x0) / side) + 1, 4096)
    h = min(int((y1 - y0) / side) + 1, 4096)
    side_x = max((x1 - x0) / w, side) if w == 4096 else side
    side_y = max((y1 - y0) / h, side) if h == 4096 else side
    cell = np.full(n, -1, np.intp)
    start = np.zeros(w * h + 1, np.intp)
    for a in range(n):
        x, y = xy[a, 0], xy[a, 1]
        if math.isfinite(x) and math.isfinite(y):
            cx = min(int((x - x0) / side_x), w - 1)
            cy = min(int((y - y0) / side_y), h - 1)
            cell[a] = cy * w + cx
            start[cell[a] + 1] += 1
    for c in range(w * h):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.intp)
    for a in range(n):  # ascending index inside every cell
        if cell[a] >= 0:
            order[fill[cell[a]]] = a
            fill[cell[a]] += 1
    cap = 16 * n
    pi = np.empty(cap, np.intp)
    pj = np.empty(cap, np.intp)
    k = 0
    found = np.empty(n, np.intp)
    for a in range(n):
        if cell[a] < 0:
            continue
        cx, cy = cell[a] % w, cell[a] // w
        m = 0
        for gy in range(max(cy - 1, 0), min(cy + 2, h)):
            for gx in range(max(cx - 1, 0), min(cx + 2, w)):
                c = gy * w + gx
                for q in range(start[c], start[c + 1]):
                    b = order[q]
                    if b > a:
                        dx = xy[b, 0] - xy[a, 0]
                        dy = xy[b, 1] - xy[a, 1]
                        if dx * dx + dy * dy < r2:
                            found[m] = b
                            m += 1
        found[:m].sort()
        if k + m > cap:
            cap = 2 * (k + m)
            pi2 = np.empty(cap, np.intp)
            pj2 = np.empty(cap, np.intp)
            pi2[:k] = pi[:k]
            pj2[:k] = pj[:k]
            pi, pj = pi2, pj2
        for q in range(m):
            pi[k] = a
            pj[k] = found[q]
            k += 1
    return pi[:k].copy(), pj[:k].copy()
