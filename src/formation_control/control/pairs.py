"""Neighbour pairs (the paper's d_ij < P) for the compiled step: a cell list in numba.

The robots are binned into square cells of side P/2 (a counting sort; cells grow when the
field would need more than CELLS_PER_ROBOT cells a robot); each robot scans the 5 x 5
cells around its own for partners of higher index, their coordinates copied in cell
order so the scan reads memory in sequence. Pairs come out in lexicographic order
(i ascending, then j), the order of
``numpy_ref.neighbours.neighbour_pairs``, so sums over pairs and the
tie-breaking of the rules that rank pairs match it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]
Index = NDArray[np.intp]


CELLS_PER_ROBOT = 4
"""At most this many cells a robot (at least 1,024 in all): a sparse field gets larger
cells, not a grid of empty ones."""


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
    # cells of side >= radius / 2: a pair closer than radius is at most 2 cells apart
    side = max(0.5 * radius, 1e-9)
    most = max(CELLS_PER_ROBOT * n, 1024)
    while (min((x1 - x0) / side, 1e9) + 1.0) * (min((y1 - y0) / side, 1e9) + 1.0) > most:
        side *= 2.0
    w = int((x1 - x0) / side) + 1
    h = int((y1 - y0) / side) + 1
    cell = np.full(n, -1, np.intp)
    start = np.zeros(w * h + 1, np.intp)
    for a in range(n):
        x, y = xy[a, 0], xy[a, 1]
        if math.isfinite(x) and math.isfinite(y):
            cx = min(int((x - x0) / side), w - 1)
            cy = min(int((y - y0) / side), h - 1)
            cell[a] = cy * w + cx
            start[cell[a] + 1] += 1
    for c in range(w * h):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.intp)
    sx = np.empty(n)
    sy = np.empty(n)
    for a in range(n):  # ascending index inside every cell
        if cell[a] >= 0:
            q = fill[cell[a]]
            order[q], sx[q], sy[q] = a, xy[a, 0], xy[a, 1]
            fill[cell[a]] += 1
    cap = 16 * n
    pi = np.empty(cap, np.intp)
    pj = np.empty(cap, np.intp)
    k = 0
    found = np.empty(n, np.intp)
    for a in range(n):
        if cell[a] < 0:
            continue
        xa, ya = xy[a, 0], xy[a, 1]
        cx, cy = cell[a] % w, cell[a] // w
        m = 0
        for gy in range(max(cy - 2, 0), min(cy + 3, h)):
            row = gy * w
            lo = start[row + max(cx - 2, 0)]  # cells of a row are contiguous in order
            hi = start[row + min(cx + 3, w)]
            for q in range(lo, hi):
                dx = sx[q] - xa
                dy = sy[q] - ya
                found[m] = order[q]
                m += 1 if (order[q] > a) & (dx * dx + dy * dy < r2) else 0
        for q in range(1, m):  # insertion sort: a few tens, each cell's run ascending
            b = found[q]
            t = q
            while t > 0 and found[t - 1] > b:
                found[t] = found[t - 1]
                t -= 1
            found[t] = b
        if k + m > cap:  # room for the rest at the rate so far, and a tenth more
            cap = k + m + int(1.1 * (k + m) / (a + 1) * (n - a)) + 16
            pi2 = np.empty(cap, np.intp)
            pj2 = np.empty(cap, np.intp)
            pi2[:k] = pi[:k]
            pj2[:k] = pj[:k]
            pi, pj = pi2, pj2
        for q in range(m):
            pi[k] = a
            pj[k] = found[q]
            k += 1
    return pi[:k], pj[:k]


SKIN = 0.2
"""m: the neighbour list of :func:`listed_pairs` holds the pairs closer than radius +
SKIN, so it stays a superset of the pairs closer than radius until some robot has moved
SKIN / 2 (at 0.1 m/s, 20 ticks of 50 ms)."""
LIST_FLEET = 64
"""Fleets of fewer robots find their pairs afresh every tick: for them the list's
bookkeeping costs more than the search it spares."""
_SAFE = 0.999
"""Share of SKIN / 2 a robot may move before the list is rebuilt: the rest (0.1 mm)
covers the rounding of the distances compared."""


@njit(cache=True, error_model="numpy")
def pairs_within(xy: Array, ci: Index, cj: Index, count: int, radius: float) -> tuple[Index, Index]:
    """The pairs among the first ``count`` of (ci, cj) whose centres are closer than
    ``radius`` (m), in their order, compared as :func:`neighbour_pairs` compares them
    (xy (N, 2) m)."""
    r2 = radius * radius
    oi = np.empty(count, np.intp)
    oj = np.empty(count, np.intp)
    k = 0
    for q in range(count):
        a, b = ci[q], cj[q]
        dx = xy[b, 0] - xy[a, 0]
        dy = xy[b, 1] - xy[a, 1]
        oi[k], oj[k] = a, b
        k += 1 if dx * dx + dy * dy < r2 else 0
    return oi[:k], oj[:k]


@njit(cache=True, error_model="numpy")
def list_holds(xy: Array, at: Array, radius: float, skin: float) -> bool:
    """Whether a list built at positions at[:N] (rows of (N + 1, 2), m; row N holds the
    list's radius and skin) with that radius and skin still holds every pair of xy (N, 2)
    closer than ``radius``: no robot moved _SAFE * skin / 2 or more, or is not finite."""
    n = xy.shape[0]
    if at.shape[0] != n + 1 or at[n, 0] != radius or at[n, 1] != skin:
        return False
    lim = (0.5 * _SAFE * skin) ** 2
    for r in range(n):
        dx = xy[r, 0] - at[r, 0]
        dy = xy[r, 1] - at[r, 1]
        if not dx * dx + dy * dy < lim:
            return False
    return True


@njit(cache=True, error_model="numpy")
def listed_pairs(
    xy: Array, radius: float, skin: float, buf: Index, at: Array
) -> tuple[Index, Index]:
    """:func:`neighbour_pairs` (xy (N, 2) m, radius m), the same pairs in the same order,
    from a neighbour list kept between calls (a Verlet list).

    buf (2, C + 1) intp holds the list: column 0 is (count, pairs needed), columns
    1..count its pairs i, j, those closer than radius + skin (m) at positions at[:N] (at
    (N + 1, 2) m; row N: radius, skin). While :func:`list_holds`, the pairs are picked
    from the list (:func:`pairs_within`); else they are searched afresh with radius +
    skin and stored when C is enough (else buf[0, 0] = -1 and buf[1, 0] the count needed,
    for the caller to grow buf). A buf of no column (C = -1) keeps no list."""
    cap = buf.shape[1] - 1
    if cap < 0:
        return neighbour_pairs(xy, radius)
    if buf[0, 0] >= 0 and list_holds(xy, at, radius, skin):
        return pairs_within(xy, buf[0, 1:], buf[1, 1:], buf[0, 0], radius)
    ci, cj = neighbour_pairs(xy, radius + skin)
    k = ci.shape[0]
    buf[0, 0], buf[1, 0] = -1, k
    if k <= cap and at.shape[0] == xy.shape[0] + 1:
        buf[0, 1 : k + 1] = ci
        buf[1, 1 : k + 1] = cj
        at[:-1] = xy
        at[-1, 0], at[-1, 1] = radius, skin
        buf[0, 0] = k
    return pairs_within(xy, ci, cj, k, radius)
