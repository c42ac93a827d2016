"""Compiled (numba) kernels behind ``geometry.polygon_distance`` and ``geometry.clearance``.

One loop over the K rows runs inside compiled code; each row repeats, scalar by scalar, the
arithmetic of the vectorised numpy reference ``geometry.polygon_distance_numpy``: the same
operations in the same order, no fused multiply-add (numba's default, ``fastmath=False``),
and the first index kept on ties, as ``np.argmin`` / ``np.argmax`` do.  Both therefore agree
to the last bits for finite input (whose squared coordinates do not overflow).

Arrays are float64, lengths in metres.  Importing this module compiles each kernel for one
signature (vertices: 3-d C-contiguous, radii: 1-d any layout, all read-only, which writable
arrays convert to) or loads it from numba's on-disk cache (``cache=True``), then disables
further compilation, so no call ever triggers another specialisation.  ``geometry`` imports
it on the first distance query.  No input validation happens here.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numpy.typing import NDArray

from formation_control.geometry.clearance import SQUARE_UNDERFLOW

Array = NDArray[np.float64]

__all__ = ["clearance_row", "clearance_rows", "polygon_distance_rows"]

# np.finfo(np.float64).tiny: the smallest positive normal float64.  An edge whose squared
# length is not above it is treated as a point when projecting onto it.
_TINY = 2.2250738585072014e-308


@njit(cache=True, nogil=True)
def _closest_vertex_edge(p: Array, q: Array) -> tuple[float, int, float, float]:
    """Closest pair between the vertices of ``p`` (P, 2) and the edges of ``q`` (Q, 2).

    Edges are q[j] -> q[(j + 1) % Q]; zero-length edges act as points.  Returns the squared
    distance (m^2), the index of the vertex of ``p`` and the point (x, y) on the boundary of
    ``q`` (m).  Ties go to the first pair in (vertex, edge) order, as ``np.argmin`` over the
    flattened (P, Q) grid.
    """
    npts = p.shape[0]
    nq = q.shape[0]
    best_d2 = np.inf
    best_i = 0
    best_x = 0.0
    best_y = 0.0
    # Edges outer, so each edge is set up once; the first pair in (vertex, edge) order
    # still wins a tie (an equal distance replaces the best only from a lower vertex).
    for j in range(nq):
        jn = j + 1 if j + 1 < nq else 0
        sx = q[j, 0]
        sy = q[j, 1]
        ex = q[jn, 0] - sx
        ey = q[jn, 1] - sy
        ee = ex * ex + ey * ey
        segment = ee > _TINY
        for i in range(npts):
            px = p[i, 0]
            py = p[i, 1]
            wx = px - sx
            wy = py - sy
            # t = clip(we / ee, 0, 1), 0 for a point-like edge; the division is skipped
            # where the clip decides (correct rounding: we >= ee > 0 gives we / ee >= 1).
            t = 0.0
            if segment:
                we = wx * ex + wy * ey
                if we >= ee:
                    t = 1.0
                elif we > 0.0:
                    t = we / ee
            fx = sx + t * ex
            fy = sy + t * ey
            dx = px - fx
            dy = py - fy
            d2 = dx * dx + dy * dy
            if (i == 0 and j == 0) or d2 < best_d2 or (d2 == best_d2 and i < best_i):
                best_d2 = d2
                best_i = i
                best_x = fx
                best_y = fy
    return best_d2, best_i, best_x, best_y


@njit(cache=True, nogil=True)
def _project_range(v: Array, nx: float, ny: float) -> tuple[float, float]:
    """(min, max) over the vertices ``v`` (V, 2) of their projection on (nx, ny), m."""
    lo = v[0, 0] * nx + v[0, 1] * ny
    hi = lo
    for i in range(1, v.shape[0]):
        s = v[i, 0] * nx + v[i, 1] * ny
        if s < lo:
            lo = s
        if s > hi:
            hi = s
    return lo, hi


@njit(cache=True, nogil=True)
def _edge_normal(v: Array, i: int) -> tuple[float, float, bool]:
    """Unit normal (nx, ny) of the edge v[i] -> v[(i + 1) % V] of ``v`` (V, 2) and whether
    the edge has non-zero length (else the normal is (1, 0))."""
    n = v.shape[0]
    i1 = i + 1 if i + 1 < n else 0
    ex = v[i1, 0] - v[i, 0]
    ey = v[i1, 1] - v[i, 1]
    length = math.hypot(ex, ey)
    if length > 0:
        return ey / length, -ex / length, True
    return 1.0, 0.0, False


@njit(cache=True, nogil=True)
def _row_distance(a: Array, b: Array) -> tuple[float, float, float, float, float, float, float]:
    """Signed distance of one row: polygons ``a`` (Va, 2) and ``b`` (Vb, 2).

    Returns ``dist, pa_x, pa_y, pb_x, pb_y, n_x, n_y`` (m, m, m, unit vector from b towards
    a), as one row of ``geometry.polygon_distance``.
    """
    va = a.shape[0]
    vb = b.shape[0]

    # 1. Boundary distance: min over vertex(a)-edge(b) and vertex(b)-edge(a).
    d2_ab, ia, qbx, qby = _closest_vertex_edge(a, b)
    d2_ba, ib, qax, qay = _closest_vertex_edge(b, a)
    if d2_ab <= d2_ba:
        d_sep = math.sqrt(d2_ab)
        cax = a[ia, 0]
        cay = a[ia, 1]
        cbx = qbx
        cby = qby
    else:
        d_sep = math.sqrt(d2_ba)
        cax = qax
        cay = qay
        cbx = b[ib, 0]
        cby = b[ib, 1]
    pos = d_sep > 0
    if pos and min(d2_ab, d2_ba) < SQUARE_UNDERFLOW:  # sqrt of a subnormal square is coarse
        d_sep = math.hypot(cax - cbx, cay - cby)
    ux = 0.0
    uy = 0.0
    if pos:
        ux = (cax - cbx) / d_sep
        uy = (cay - cby) / d_sep

    # (Step numbers are those of geometry.polygon_distance_numpy.)
    # 3a. Disjoint if the boundaries are apart and the closest-points direction separates
    #     the projections.  Checked before the SAT, which such rows do not need.
    if pos:
        lo_a, _ = _project_range(a, ux, uy)
        _, hi_b = _project_range(b, ux, uy)
        if lo_a - hi_b > 0:
            return d_sep, cax, cay, cbx, cby, ux, uy

    # 2. SAT over the edge normals of both polygons (first minimum wins, as np.argmin).
    sat = np.inf
    best = 0
    sign = 1.0
    snx = 1.0
    sny = 0.0
    for k in range(va + vb):
        if k < va:
            nx, ny, valid = _edge_normal(a, k)
        else:
            nx, ny, valid = _edge_normal(b, k - va)
        if not valid:
            continue  # overlap = +inf: never below the running minimum
        lo_a, hi_a = _project_range(a, nx, ny)
        lo_b, hi_b = _project_range(b, nx, ny)
        push_pos = hi_b - lo_a  # overlap if a moves along +n
        push_neg = hi_a - lo_b  # overlap if a moves along -n
        overlap = push_pos if push_pos <= push_neg else push_neg
        if overlap < sat:
            sat = overlap
            best = k
            sign = 1.0 if push_pos <= push_neg else -1.0
            snx = nx
            sny = ny
    has_axis = sat < np.inf

    # 3b. ... or if the boundaries are apart and some edge normal separates them.
    if pos and sat < 0:
        return d_sep, cax, cay, cbx, cby, ux, uy

    if not has_axis:
        # 5. Two points (every edge has zero length): the fallback normal is the direction
        #    between the points (their distinct-vertex means), then (1, 0).
        dcx = a[0, 0] - b[0, 0]
        dcy = a[0, 1] - b[0, 1]
        dc_len = math.hypot(dcx, dcy)
        fx = 1.0
        fy = 0.0
        if dc_len > 0:
            fx = dcx / dc_len
            fy = dcy / dc_len
        return 0.0, a[0, 0], a[0, 1], b[0, 0], b[0, 1], fx, fy

    # 4. Deepest points along the SAT normal: support of a in -n, of b in +n, then the
    #    deepest point projected onto the penetrated face's supporting line.
    pen = sat if sat >= 0.0 else 0.0
    nsx = sign * snx
    nsy = sign * sny
    ja = 0
    lo = a[0, 0] * nsx + a[0, 1] * nsy
    for i in range(1, va):
        s = a[i, 0] * nsx + a[i, 1] * nsy
        if s < lo:
            lo = s
            ja = i
    jb = 0
    hi = b[0, 0] * nsx + b[0, 1] * nsy
    for i in range(1, vb):
        s = b[i, 0] * nsx + b[i, 1] * nsy
        if s > hi:
            hi = s
            jb = i
    shx = pen * nsx
    shy = pen * nsy
    if best < va:  # the face is one of a's: b's deepest vertex projected onto it
        return (0.0 - pen, b[jb, 0] - shx, b[jb, 1] - shy, b[jb, 0], b[jb, 1], nsx, nsy)
    return (0.0 - pen, a[ja, 0], a[ja, 1], a[ja, 0] + shx, a[ja, 1] + shy, nsx, nsy)


@njit(cache=True, nogil=True)
def polygon_distance_rows(a: Array, b: Array) -> tuple[Array, Array, Array, Array]:
    """Row-by-row ``geometry.polygon_distance`` of ``a`` (K, Va, 2) and ``b`` (K, Vb, 2).

    Returns dist (K,) m, pa (K, 2) m, pb (K, 2) m, normal (K, 2) unit vectors from b
    towards a.  Inputs are not validated (the caller checks shapes and K >= 1).
    """
    k = a.shape[0]
    dist = np.empty(k)
    pa = np.empty((k, 2))
    pb = np.empty((k, 2))
    normal = np.empty((k, 2))
    for r in range(k):
        d, pax, pay, pbx, pby, nx, ny = _row_distance(a[r], b[r])
        dist[r] = d
        pa[r, 0] = pax
        pa[r, 1] = pay
        pb[r, 0] = pbx
        pb[r, 1] = pby
        normal[r, 0] = nx
        normal[r, 1] = ny
    return dist, pa, pb, normal


@njit(cache=True, nogil=True, inline="always")
def clearance_row(
    a: Array, ra: float, b: Array, rb: float
) -> tuple[float, float, float, float, float, float, float]:
    """Signed clearance of one row of ``geometry.clearance``: cores ``a`` (Va, 2) and
    ``b`` (Vb, 2) rounded by radii ``ra`` and ``rb``, m.

    Returns ``clear, nx, ny, pax, pay, pbx, pby``: the gap (m, minus the penetration depth
    when <= 0), the unit normal from b towards a, the points on the rounded surfaces of a
    and b (m). Never NaN for finite input (coincident points fall back to (1, 0)).
    """
    d, pax, pay, pbx, pby, nx, ny = _row_distance(a, b)
    return d - ra - rb, nx, ny, pax - ra * nx, pay - ra * ny, pbx + rb * nx, pby + rb * ny


@njit(cache=True, nogil=True)
def clearance_rows(a: Array, ra: Array, b: Array, rb: Array) -> tuple[Array, Array, Array, Array]:
    """Row-by-row ``geometry.clearance`` (:func:`clearance_row` per row): cores ``a``
    (K, Va, 2) and ``b`` (K, Vb, 2) rounded by radii ``ra`` (K,) and ``rb`` (K,), m.

    Returns clear (K,) m, normal (K, 2) unit vectors from b towards a, pa (K, 2) and
    pb (K, 2) points on the rounded surfaces, m.  Inputs are not validated.
    """
    k = a.shape[0]
    clear = np.empty(k)
    pa = np.empty((k, 2))
    pb = np.empty((k, 2))
    normal = np.empty((k, 2))
    for r in range(k):
        c, nx, ny, pax, pay, pbx, pby = clearance_row(a[r], ra[r], b[r], rb[r])
        clear[r] = c
        normal[r, 0] = nx
        normal[r, 1] = ny
        pa[r, 0] = pax
        pa[r, 1] = pay
        pb[r, 0] = pbx
        pb[r, 1] = pby
    return clear, normal, pa, pb


# One specialisation per kernel (see the module docstring).  Writable arrays convert safely
# to the read-only types, so writable and read-only inputs (e.g. ``Shapes.vertices``) share it.
_VERTS = types.Array(types.float64, 3, "C", readonly=True)
_RADII = types.Array(types.float64, 1, "A", readonly=True)
polygon_distance_rows.compile((_VERTS, _VERTS))
polygon_distance_rows.disable_compile()
clearance_rows.compile((_VERTS, _RADII, _VERTS, _RADII))
clearance_rows.disable_compile()
