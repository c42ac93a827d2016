"""Distances and clearances between rounded convex polygons: :func:`polygon_distance`,
:func:`clearance` (compiled, :mod:`formation_control.geometry.kernels`), their numpy
reference :func:`polygon_distance_numpy`, pairwise and footprint matrices. See
:mod:`formation_control.geometry`."""

from __future__ import annotations

from types import ModuleType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from formation_control.geometry.shapes import Shapes, ShapesLike, _distinct_mean

SQUARE_UNDERFLOW = 2.2250738585072014e-308
"""The smallest normal float64: a squared distance below it (a distance under 1.5e-154
m) has lost bits, so the distance is taken from the two points' ``hypot`` instead (here
and in the compiled ``kernels``); above it the arithmetic is unchanged."""

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]


def _as_batch(verts: ArrayLike, name: str) -> Array:
    arr = np.asarray(verts, dtype=np.float64)
    if arr.ndim != 3 or arr.shape[2] != 2 or arr.shape[1] < 1:
        raise ValueError(f"{name} must have shape (K, V>=1, 2), got {arr.shape}")
    return arr


def _closest_vertex_edge(p: Array, q: Array) -> tuple[Array, Array, Array]:
    """Closest pair between the vertices of ``p`` (K, P, 2) and the edges of ``q`` (K, Q, 2).

    The edges of ``q`` are q[i] -> q[(i + 1) % Q]; zero-length (padding) edges act as
    points.  Returns the squared distance (K,), the vertex of p (K, 2) and the point on
    q's boundary (K, 2).
    """
    k, npts, _ = p.shape
    s0 = q
    e = np.roll(q, -1, axis=1) - q  # (K, Q, 2)
    ee = np.einsum("kqi,kqi->kq", e, e)
    w = p[:, :, None, :] - s0[:, None, :, :]  # (K, P, Q, 2)
    we = np.einsum("kpqi,kqi->kpq", w, e)
    den = np.broadcast_to(ee[:, None, :], we.shape)
    t = np.zeros_like(we)
    np.divide(we, den, out=t, where=den > np.finfo(np.float64).tiny)
    t = np.clip(t, 0.0, 1.0)
    foot = s0[:, None, :, :] + t[..., None] * e[:, None, :, :]  # (K, P, Q, 2)
    diff = p[:, :, None, :] - foot
    d2 = np.einsum("kpqi,kpqi->kpq", diff, diff).reshape(k, -1)
    best = np.argmin(d2, axis=1)
    rows = np.arange(k)
    vert = p[rows, best // q.shape[1]]
    on_q = foot.reshape(k, -1, 2)[rows, best]
    return d2[rows, best], vert, on_q


def _edge_normals(verts: Array) -> tuple[Array, NDArray[np.bool_]]:
    """Unit normals (K, V, 2) of the edges verts[i] -> verts[i+1] and a (K, V) validity
    mask (False for zero-length edges, whose normal is set to (1, 0))."""
    e = np.roll(verts, -1, axis=1) - verts
    length = np.hypot(e[..., 0], e[..., 1])
    valid = length > 0
    safe = np.where(valid, length, 1.0)
    n = np.stack([e[..., 1] / safe, -e[..., 0] / safe], axis=-1)
    n[~valid] = (1.0, 0.0)
    return n, valid


_KERNELS: ModuleType | None = None


def _kernels() -> ModuleType:
    """The compiled kernels (module ``geometry.kernels``), imported - and so compiled or
    loaded from numba's on-disk cache - on the first distance query, not with this module."""
    global _KERNELS
    if _KERNELS is None:
        from formation_control.geometry import kernels

        _KERNELS = kernels
    return _KERNELS


def _radii(r: ArrayLike, k: int) -> Array:
    """Radii (K,) or a scalar as a float64 (K,) array (a read-only broadcast view)."""
    arr = np.asarray(r, dtype=np.float64)
    return arr if arr.shape == (k,) else np.broadcast_to(arr, (k,))


def _as_pair(a: ArrayLike, b: ArrayLike) -> tuple[Array, Array]:
    """Validated float64 batches a (K, Va, 2) and b (K, Vb, 2) with the same K."""
    pa_v = _as_batch(a, "a")
    pb_v = _as_batch(b, "b")
    if pa_v.shape[0] != pb_v.shape[0]:
        raise ValueError(f"a and b must have the same K, got {pa_v.shape[0]} and {pb_v.shape[0]}")
    return pa_v, pb_v


def polygon_distance(a: ArrayLike, b: ArrayLike) -> tuple[Array, Array, Array, Array]:
    """Signed distance between row-paired convex polygons (no rounding).

    Parameters
    ----------
    a : (K, Va, 2) convex polygons, vertices in order (CCW or CW), possibly degenerate
        (1 distinct vertex = point, 2 = segment) and padded by repeating a vertex.
    b : (K, Vb, 2) the same for the second polygon of each row.

    Returns
    -------
    dist : (K,) ``> 0``: Euclidean distance between disjoint polygons; ``<= 0``: minus the
        penetration depth (SAT minimum over the unit edge normals of both polygons, which
        for segments includes the segment normal).  Exactly 0 when they touch; continuous
        across contact.
    pa : (K, 2) closest point of ``a``; when intersecting, the deepest point of ``a``
        (a vertex) or its projection onto the face of ``a`` being penetrated.
    pb : (K, 2) closest point of ``b``; when intersecting, the matching point on ``b`` so
        that ``pa - pb == dist * normal`` up to rounding.
    normal : (K, 2) unit vector from ``b`` towards ``a``: translating ``a`` by
        ``-dist * normal`` (overlap) brings the polygons into contact.  Never NaN: for two
        coincident points it falls back to the direction between the centroids, then
        to (1, 0).

    Notes
    -----
    Disjoint/intersecting is decided exactly (up to rounding) also for degenerate
    polygons: the rows are disjoint iff the boundary distance is positive and either an
    edge normal or the closest-points direction separates the projections.  Runs the
    compiled kernel ``kernels.polygon_distance_rows`` (time O(K * (Va + Vb)^2),
    memory O(K)); ``polygon_distance_numpy`` is the numpy reference it matches to rounding.
    """
    pa_v, pb_v = _as_pair(a, b)
    if pa_v.shape[0] == 0:
        z = np.zeros((0, 2))
        return np.zeros(0), z, z.copy(), z.copy()
    dist, pa, pb, normal = _kernels().polygon_distance_rows(
        np.ascontiguousarray(pa_v), np.ascontiguousarray(pb_v)
    )
    return dist, pa, pb, normal


def polygon_distance_numpy(a: ArrayLike, b: ArrayLike) -> tuple[Array, Array, Array, Array]:
    """Vectorised numpy reference implementation of ``polygon_distance``.

    Same parameters a (K, Va, 2) and b (K, Vb, 2), returns dist (K,), pa (K, 2), pb (K, 2)
    and normal (K, 2) (m, m, m, unit vectors from b towards a) and raises the same errors;
    kept to test the compiled kernel against.  Memory is O(K * Va * Vb).
    """
    pa_v, pb_v = _as_pair(a, b)
    k = pa_v.shape[0]
    if k == 0:
        z = np.zeros((0, 2))
        return np.zeros(0), z, z.copy(), z.copy()
    rows = np.arange(k)

    # 1. Boundary distance: min over vertex(a)-edge(b) and vertex(b)-edge(a).
    d2_ab, va, qb = _closest_vertex_edge(pa_v, pb_v)
    d2_ba, vb, qa = _closest_vertex_edge(pb_v, pa_v)
    use_ab = d2_ab <= d2_ba
    d2 = np.minimum(d2_ab, d2_ba)
    d_sep = np.sqrt(d2)
    close_a = np.where(use_ab[:, None], va, qa)
    close_b = np.where(use_ab[:, None], qb, vb)
    delta = close_a - close_b
    pos = d_sep > 0
    coarse = pos & (d2 < SQUARE_UNDERFLOW)  # sqrt of a subnormal square has lost bits
    if coarse.any():
        d_sep = np.where(coarse, np.hypot(delta[:, 0], delta[:, 1]), d_sep)
    u = np.zeros_like(delta)
    np.divide(delta, np.where(pos, d_sep, 1.0)[:, None], out=u, where=pos[:, None])

    # 2. SAT over the edge normals of both polygons.
    na, valid_a = _edge_normals(pa_v)
    nb, valid_b = _edge_normals(pb_v)
    axes = np.concatenate([na, nb], axis=1)  # (K, Na + Nb, 2)
    valid = np.concatenate([valid_a, valid_b], axis=1)
    proj_a = np.einsum("kni,kvi->knv", axes, pa_v)
    proj_b = np.einsum("kni,kvi->knv", axes, pb_v)
    push_pos = proj_b.max(axis=2) - proj_a.min(axis=2)  # overlap if a moves along +n
    push_neg = proj_a.max(axis=2) - proj_b.min(axis=2)  # overlap if a moves along -n
    overlap = np.where(valid, np.minimum(push_pos, push_neg), np.inf)
    best = np.argmin(overlap, axis=1)
    sat = overlap[rows, best]  # +inf when neither polygon has an edge (two points)
    sign = np.where(push_pos[rows, best] <= push_neg[rows, best], 1.0, -1.0)
    n_sat = sign[:, None] * axes[rows, best]
    has_axis = np.isfinite(sat)

    # 3. Disjoint iff the boundaries are apart and some axis separates the projections.
    lo_a = np.einsum("kvi,ki->kv", pa_v, u).min(axis=1)
    hi_b = np.einsum("kvi,ki->kv", pb_v, u).max(axis=1)
    gap = lo_a - hi_b  # == d_sep when disjoint, <= -d_sep when one contains a vertex of the other
    disjoint = pos & ((gap > 0) | (sat < 0))
    pen = np.where(has_axis, np.maximum(sat, 0.0), 0.0)

    # 4. Deepest points along the SAT normal: pa = support of a in -n, pb = support of b in +n,
    #    then project the deepest point onto the penetrated face's supporting line.
    deep_a = pa_v[rows, np.argmin(np.einsum("kvi,ki->kv", pa_v, n_sat), axis=1)]
    deep_b = pb_v[rows, np.argmax(np.einsum("kvi,ki->kv", pb_v, n_sat), axis=1)]
    from_a = (best < na.shape[1])[:, None]
    shift = pen[:, None] * n_sat
    in_a = np.where(from_a, deep_b - shift, deep_a)
    in_b = np.where(from_a, deep_b, deep_a + shift)

    # 5. Fallback normal (no axis: coincident points) - centroid direction, then (1, 0).
    dc = _distinct_mean(pa_v) - _distinct_mean(pb_v)
    dc_len = np.hypot(dc[:, 0], dc[:, 1])
    fallback = np.tile(np.array([1.0, 0.0]), (k, 1))
    ok = dc_len > 0
    np.divide(dc, np.where(ok, dc_len, 1.0)[:, None], out=fallback, where=ok[:, None])
    n_in = np.where(has_axis[:, None], n_sat, fallback)
    in_a = np.where(has_axis[:, None], in_a, pa_v[:, 0])
    in_b = np.where(has_axis[:, None], in_b, pb_v[:, 0])

    dist = np.where(disjoint, d_sep, 0.0 - pen)
    normal = np.where(disjoint[:, None], u, n_in)
    out_a = np.where(disjoint[:, None], close_a, in_a)
    out_b = np.where(disjoint[:, None], close_b, in_b)
    return dist, out_a, out_b, normal


def clearance(
    a_vertices: ArrayLike, a_radius: ArrayLike, b_vertices: ArrayLike, b_radius: ArrayLike
) -> tuple[Array, Array, Array, Array]:
    """Signed clearance between row-paired rounded convex polygons.

    Parameters
    ----------
    a_vertices : (K, Va, 2) core polygons of the first shapes (see ``polygon_distance``).
    a_radius : (K,) or scalar rounding radius of the first shapes, >= 0.
    b_vertices : (K, Vb, 2) core polygons of the second shapes.
    b_radius : (K,) or scalar rounding radius of the second shapes, >= 0.

    Returns
    -------
    clear : (K,) ``polygon_distance - ra - rb``: the gap between the rounded surfaces when
        ``> 0``, minus the penetration depth of the rounded shapes when ``<= 0`` (exact
        for Minkowski sums with discs).
    normal : (K, 2) unit vector from b towards a (as in ``polygon_distance``).
    pa : (K, 2) point on the rounded surface of a: core point ``- ra * normal``.
    pb : (K, 2) point on the rounded surface of b: core point ``+ rb * normal``.

    One pass of the compiled kernel ``kernels.clearance_rows``; equal, up to
    rounding, to ``polygon_distance_numpy`` followed by the three formulas above.
    """
    av, bv = _as_pair(a_vertices, b_vertices)
    k = av.shape[0]
    ra = _radii(a_radius, k)
    rb = _radii(b_radius, k)
    if k == 0:
        z = np.zeros((0, 2))
        return np.zeros(0), z, z.copy(), z.copy()
    clear, normal, pa, pb = _kernels().clearance_rows(
        np.ascontiguousarray(av), ra, np.ascontiguousarray(bv), rb
    )
    return clear, normal, pa, pb


def _unpack(shapes: ShapesLike) -> tuple[Array, Array]:
    if isinstance(shapes, Shapes):
        return shapes.vertices, shapes.radius
    verts, rad = shapes
    v = _as_batch(verts, "vertices")
    r = np.broadcast_to(np.asarray(rad, dtype=np.float64), (v.shape[0],))
    return v, r


def pairwise_clearance(
    a: ShapesLike, b: ShapesLike, i_idx: ArrayLike, j_idx: ArrayLike
) -> tuple[Array, Array, Array, Array]:
    """Clearance between the rows ``a[i_idx]`` and ``b[j_idx]``.

    Parameters
    ----------
    a, b : ``Shapes`` or ``(vertices (K, V, 2), radius (K,) or scalar)`` pairs.
    i_idx : (P,) integer indices into a.
    j_idx : (P,) integer indices into b.

    Returns
    -------
    clear, normal, pa, pb : (P,), (P, 2), (P, 2), (P, 2) as in ``clearance``.
    """
    av, ar = _unpack(a)
    bv, br = _unpack(b)
    i = np.asarray(i_idx, dtype=np.intp).reshape(-1)
    j = np.asarray(j_idx, dtype=np.intp).reshape(-1)
    if i.shape != j.shape:
        raise ValueError(f"i_idx and j_idx must have the same length, got {i.size} and {j.size}")
    return clearance(av[i], ar[i], bv[j], br[j])


def footprint_clearance_matrix(
    verts_a: ArrayLike,
    verts_b: ArrayLike,
    ra: ArrayLike | None = None,
    rb: ArrayLike | None = None,
) -> Array:
    """Clearance between every shape of a set and every shape of another (small N * M).

    Parameters
    ----------
    verts_a : (N, V, 2) core polygons of the first set.
    verts_b : (M, W, 2) core polygons of the second set.
    ra : (N,) or scalar radii of the first set (default 0).
    rb : (M,) or scalar radii of the second set (default 0).

    Returns
    -------
    (N, M) signed clearance, entry [i, j] between a[i] and b[j].  For the self-clearance
    of one set (a is b) the diagonal is minus the size of each shape; mask it yourself.
    """
    av = _as_batch(verts_a, "verts_a")
    bv = _as_batch(verts_b, "verts_b")
    n, m = av.shape[0], bv.shape[0]
    ra_arr = np.broadcast_to(np.asarray(0.0 if ra is None else ra, dtype=np.float64), (n,))
    rb_arr = np.broadcast_to(np.asarray(0.0 if rb is None else rb, dtype=np.float64), (m,))
    i, j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    clear = pairwise_clearance((av, ra_arr), (bv, rb_arr), i.ravel(), j.ravel())[0]
    return clear.reshape(n, m)


def overlaps(clear: ArrayLike, tol: float = 0.0) -> NDArray[np.bool_]:
    """Collision test on clearances: ``clear <= tol``.

    Touching exactly (``clear == 0``) counts as a collision, so a strict safety margin
    is ``clear > 0``.  ``tol`` > 0 flags near-misses as collisions too.
    """
    return np.asarray(np.asarray(clear, dtype=np.float64) <= tol)
