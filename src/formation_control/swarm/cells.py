"""Cell list: robots binned into square cells and sorted by cell (counting sort).

Each scene (independent scenario of a batch; one scene for a single fleet) gets its own
grid over its robots' bounding box, so pairs never cross scenes and a scene's layout
(hence the order of every floating-point sum) does not depend on the other scenes.
Cells are a fraction of the search radius wide (``CELL_DIVISIONS``), so a pair closer
than the radius lies at most ``reach`` cells apart along each axis; robots of one grid
row are contiguous in the sorted order, so each robot's candidates are a few contiguous
ranges (its own row to the right, the rows above), and each pair is listed once.

All functions are compiled with numba (``cache=True``) and run on one thread.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

Index = NDArray[np.intp]

MAX_CELLS_PER_ROBOT = 8
"""A scene spread far wider than its robot count gets larger cells, so the grid never
holds more than this many cells per robot (plus 16)."""


CELL_DIVISIONS = 2
"""Cells are radius / CELL_DIVISIONS wide: finer cells test fewer candidate pairs
(3.1 P^2 of area per robot with 2 divisions against 4.5 P^2 with cells of side P)."""


@njit(cache=True, error_model="numpy")
def scene_grids(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    scene: Index,
    n_scene: int,
    radius: float,
    divisions: int,
) -> tuple[
    NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], Index, Index, Index, Index, bool
]:
    """Grid of each scene: origin (S,) x0, y0, cell side (S,), columns nx (S,), rows
    ny (S,), reach (S,) in cells (a pair closer than ``radius`` is at most this many
    cells apart along x and along y), first global cell index base (S + 1,), and whether
    every position was finite. Cells are radius / divisions wide (wider for a scene
    whose bounding box would need more than MAX_CELLS_PER_ROBOT cells a robot); robots
    of scene s are x (N,), y (N,) with ``scene == s``."""
    n = x.shape[0]
    inf = np.inf
    x0 = np.full(n_scene, inf)
    y0 = np.full(n_scene, inf)
    x1 = np.full(n_scene, -inf)
    y1 = np.full(n_scene, -inf)
    count = np.zeros(n_scene, np.intp)
    finite = True
    # the box of the current run of one scene in registers (scenes are runs of robots in
    # a batch; any order is correct, the box is written back when the scene changes)
    cur = -1
    lx, hx, ly, hy, cnt = inf, -inf, inf, -inf, 0
    for i in range(n):
        xi, yi = x[i], y[i]
        if not (np.isfinite(xi) and np.isfinite(yi)):
            finite = False
            continue
        s = scene[i]
        if s != cur:
            if cur >= 0:
                x0[cur], x1[cur], y0[cur], y1[cur], count[cur] = lx, hx, ly, hy, cnt
            cur = s
            lx, hx, ly, hy, cnt = x0[s], x1[s], y0[s], y1[s], count[s]
        cnt += 1
        lx = xi if xi < lx else lx
        hx = xi if xi > hx else hx
        ly = yi if yi < ly else ly
        hy = yi if yi > hy else hy
    if cur >= 0:
        x0[cur], x1[cur], y0[cur], y1[cur], count[cur] = lx, hx, ly, hy, cnt
    # a hair wider than radius / divisions, so that ``divisions`` cells always span radius
    side = radius / divisions * (1.0 + 1e-9)
    cell = np.full(n_scene, side)
    reach = np.full(n_scene, divisions)
    nx = np.ones(n_scene, np.intp)
    ny = np.ones(n_scene, np.intp)
    base = np.zeros(n_scene + 1, np.intp)
    for s in range(n_scene):
        if count[s] > 0:
            w = x1[s] - x0[s]
            h = y1[s] - y0[s]
            cap = MAX_CELLS_PER_ROBOT * count[s] + 16
            c = side
            while (int(w / c) + 1) * (int(h / c) + 1) > cap:
                c *= 1.5
            cell[s] = c
            reach[s] = int(np.ceil(radius / c))
            nx[s] = int(w / c) + 1
            ny[s] = int(h / c) + 1
        else:
            x0[s] = 0.0
            y0[s] = 0.0
        base[s + 1] = base[s] + nx[s] * ny[s]
    return x0, y0, cell, nx, ny, reach, base, finite


@njit(cache=True, error_model="numpy")
def cell_sort(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    scene: Index,
    x0: NDArray[np.float64],
    y0: NDArray[np.float64],
    cell: NDArray[np.float64],
    nx: Index,
    ny: Index,
    base: Index,
    key: Index,
    perm: Index,
    rank: Index,
) -> Index:
    """Counting sort of N robots by global cell index (stable: robots of one cell keep
    their input order). Writes perm (N,) (sorted position -> robot) and rank (N,) (robot
    -> sorted position), using key (N,) as scratch; returns start (C + 1,) (robots of
    cell c are perm[start[c]:start[c+1]])."""
    n = x.shape[0]
    total = base[base.shape[0] - 1]
    start = np.zeros(total + 1, np.intp)
    for i in range(n):
        s = scene[i]
        cx = min(int((x[i] - x0[s]) / cell[s]), nx[s] - 1)
        cy = min(int((y[i] - y0[s]) / cell[s]), ny[s] - 1)
        k = base[s] + cy * nx[s] + cx
        key[i] = k
        start[k + 1] += 1
    for c in range(total):
        start[c + 1] += start[c]
    fill = start[:total].copy()
    for i in range(n):
        k = key[i]
        pos = fill[k]
        fill[k] = pos + 1
        perm[pos] = i
        rank[i] = pos
    return start


@njit(cache=True, error_model="numpy")
def pair_ranges(
    a: int, cx: int, cy: int, w: int, h: int, r: int, first: int, start: Index, ranges: Index
) -> int:
    """The candidate partners of robot a (sorted position) in cell (cx, cy) of a scene
    grid w x h with reach r whose first global cell is ``first``, as contiguous ranges of
    sorted positions (cells of one row are consecutive): the rest of its row up to r cells
    to the right, then r rows above, each r cells either side. Writes (lo, hi) pairs into
    ranges (2 (r + 1),) and returns how many; every pair is visited from one end only."""
    row = first + cy * w
    ranges[0] = a + 1
    ranges[1] = start[row + min(cx + r, w - 1) + 1]
    k = 1
    lo_x, hi_x = max(cx - r, 0), min(cx + r, w - 1)
    for dy in range(1, r + 1):
        if cy + dy >= h:
            break
        row += w
        ranges[2 * k] = start[row + lo_x]
        ranges[2 * k + 1] = start[row + hi_x + 1]
        k += 1
    return k


@njit(cache=True, error_model="numpy")
def _count_pairs(
    sx: NDArray[np.float64],
    sy: NDArray[np.float64],
    start: Index,
    nx: Index,
    ny: Index,
    reach: Index,
    base: Index,
    r2: float,
    out_a: Index,
    out_b: Index,
) -> int:
    """Walk every pair once; write sorted positions into out_a/out_b when they are large
    enough; return the pair count."""
    k = 0
    cap = out_a.shape[0]
    ranges = np.empty(2 * (int(reach.max()) + 1) if reach.shape[0] else 2, np.intp)
    for s in range(nx.shape[0]):
        w, h, r = nx[s], ny[s], reach[s]
        for cy in range(h):
            for cx in range(w):
                c = base[s] + cy * w + cx
                for a in range(start[c], start[c + 1]):
                    xa, ya = sx[a], sy[a]
                    m = pair_ranges(a, cx, cy, w, h, r, base[s], start, ranges)
                    for t in range(m):
                        for b in range(ranges[2 * t], ranges[2 * t + 1]):
                            dx = sx[b] - xa
                            dy = sy[b] - ya
                            if dx * dx + dy * dy < r2:
                                if k < cap:
                                    out_a[k] = a
                                    out_b[k] = b
                                k += 1
    return k


def cell_pairs(
    xy: NDArray[np.float64],
    radius: float,
    scene: Index | None = None,
    divisions: int = CELL_DIVISIONS,
) -> tuple[Index, Index]:
    """Every pair (i < j) of robots of the same scene closer than ``radius`` (m), through
    the cell list; same result as ``numpy_ref.neighbours.neighbour_pairs``
    (two (K,) arrays in lexicographic order). xy (N, 2); scene (N,) or None (one scene)."""
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    n = xy.shape[0]
    sc = np.zeros(n, np.intp) if scene is None else np.asarray(scene, dtype=np.intp)
    n_scene = int(sc.max()) + 1 if n else 1
    x, y = np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1])
    x0, y0, cell, nx, ny, reach, base, finite = scene_grids(
        x, y, sc, n_scene, float(radius), divisions
    )
    if not finite:
        raise ValueError("cell_pairs: positions must be finite")
    perm, rank, key = (np.empty(n, np.intp) for _ in range(3))
    start = cell_sort(x, y, sc, x0, y0, cell, nx, ny, base, key, perm, rank)
    sx, sy = x[perm], y[perm]
    empty = np.zeros(0, np.intp)
    r2 = radius * radius
    k = _count_pairs(sx, sy, start, nx, ny, reach, base, r2, empty, empty)
    a, b = np.empty(k, np.intp), np.empty(k, np.intp)
    _count_pairs(sx, sy, start, nx, ny, reach, base, r2, a, b)
    i, j = perm[a], perm[b]
    i, j = np.minimum(i, j), np.maximum(i, j)
    order = np.lexsort((j, i))
    return i[order].astype(np.intp), j[order].astype(np.intp)
