"""Cell list: robots binned into square cells and sorted by cell (counting sort).

Each scene (independent scenario of a batch; one scene for a single fleet) gets its own
grid over its robots' bounding box, so pairs never cross scenes and a scene's layout
(hence the order of every floating-point sum) does not depend on the other scenes.
Cell side is at least the search radius, so every pair closer than the radius lies in
the same cell or in one of the 8 around it; visiting the cell itself and 4 of them
(E, NW, N, NE) lists each pair exactly once.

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


@njit(cache=True)
def scene_grids(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    scene: Index,
    n_scene: int,
    side: float,
) -> tuple[
    NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], Index, Index, Index, bool
]:
    """Grid of each scene: origin (S,) x0, y0, cell side (S,), columns nx (S,),
    rows ny (S,), first global cell index base (S + 1,), and whether every position was
    finite. ``side`` (m) is the smallest cell side; robots of scene s are x (N,), y (N,)
    with ``scene == s``."""
    n = x.shape[0]
    inf = np.inf
    x0 = np.full(n_scene, inf)
    y0 = np.full(n_scene, inf)
    x1 = np.full(n_scene, -inf)
    y1 = np.full(n_scene, -inf)
    count = np.zeros(n_scene, np.intp)
    finite = True
    for i in range(n):
        xi, yi = x[i], y[i]
        if not (np.isfinite(xi) and np.isfinite(yi)):
            finite = False
            continue
        s = scene[i]
        count[s] += 1
        if xi < x0[s]:
            x0[s] = xi
        if xi > x1[s]:
            x1[s] = xi
        if yi < y0[s]:
            y0[s] = yi
        if yi > y1[s]:
            y1[s] = yi
    cell = np.full(n_scene, side)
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
            nx[s] = int(w / c) + 1
            ny[s] = int(h / c) + 1
        else:
            x0[s] = 0.0
            y0[s] = 0.0
        base[s + 1] = base[s] + nx[s] * ny[s]
    return x0, y0, cell, nx, ny, base, finite


@njit(cache=True)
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
) -> tuple[Index, Index, Index]:
    """Counting sort of N robots by global cell index (stable: robots of one cell keep
    their input order). Returns perm (N,) (sorted position -> robot), rank (N,) (robot ->
    sorted position) and start (C + 1,) (robots of cell c are perm[start[c]:start[c+1]])."""
    n = x.shape[0]
    total = base[base.shape[0] - 1]
    key = np.empty(n, np.intp)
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
    perm = np.empty(n, np.intp)
    rank = np.empty(n, np.intp)
    for i in range(n):
        k = key[i]
        pos = fill[k]
        fill[k] = pos + 1
        perm[pos] = i
        rank[i] = pos
    return perm, rank, start


@njit(cache=True)
def _count_pairs(
    sx: NDArray[np.float64],
    sy: NDArray[np.float64],
    start: Index,
    nx: Index,
    ny: Index,
    base: Index,
    r2: float,
    out_a: Index,
    out_b: Index,
) -> int:
    """Walk every pair once (cell, then E, NW, N, NE); write sorted positions into
    out_a/out_b when they are large enough; return the pair count."""
    k = 0
    cap = out_a.shape[0]
    for s in range(nx.shape[0]):
        w, h = nx[s], ny[s]
        for cy in range(h):
            for cx in range(w):
                c = base[s] + cy * w + cx
                for a in range(start[c], start[c + 1]):
                    xa, ya = sx[a], sy[a]
                    for t in range(5):
                        if t == 0:
                            lo, hi = a + 1, start[c + 1]
                        else:
                            ox = (1, -1, 0, 1)[t - 1]
                            oy = (0, 1, 1, 1)[t - 1]
                            qx, qy = cx + ox, cy + oy
                            if qx < 0 or qx >= w or qy >= h:
                                continue
                            q = base[s] + qy * w + qx
                            lo, hi = start[q], start[q + 1]
                        for b in range(lo, hi):
                            dx = sx[b] - xa
                            dy = sy[b] - ya
                            if dx * dx + dy * dy < r2:
                                if k < cap:
                                    out_a[k] = a
                                    out_b[k] = b
                                k += 1
    return k


def cell_pairs(
    xy: NDArray[np.float64], radius: float, scene: Index | None = None
) -> tuple[Index, Index]:
    """Every pair (i < j) of robots of the same scene closer than ``radius`` (m), through
    the cell list; same result as :func:`formation_control.neighbours.neighbour_pairs`
    (two (K,) arrays in lexicographic order). xy (N, 2); scene (N,) or None (one scene)."""
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    n = xy.shape[0]
    sc = np.zeros(n, np.intp) if scene is None else np.asarray(scene, dtype=np.intp)
    n_scene = int(sc.max()) + 1 if n else 1
    x, y = np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1])
    x0, y0, cell, nx, ny, base, finite = scene_grids(x, y, sc, n_scene, float(radius))
    if not finite:
        raise ValueError("cell_pairs: positions must be finite")
    perm, _, start = cell_sort(x, y, sc, x0, y0, cell, nx, ny, base)
    sx, sy = x[perm], y[perm]
    empty = np.zeros(0, np.intp)
    k = _count_pairs(sx, sy, start, nx, ny, base, radius * radius, empty, empty)
    a, b = np.empty(k, np.intp), np.empty(k, np.intp)
    _count_pairs(sx, sy, start, nx, ny, base, radius * radius, a, b)
    i, j = perm[a], perm[b]
    i, j = np.minimum(i, j), np.maximum(i, j)
    order = np.lexsort((j, i))
    return i[order].astype(np.intp), j[order].astype(np.intp)
