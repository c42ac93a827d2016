"""Corner contacts: the clearance of each corner of a footprint to another body.

A footprint's nearest point to a body gives one safety row; a rotating square brings
another corner in (at |omega| times 0.21 m, faster than the nearest point moves), so the
safety filter also takes one row per corner that is near a body. For a convex body and a
fixed direction the extreme approach is at a corner, so corner rows bound the whole
footprint's approach.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

EPS = 1e-12


def point_polygon(points: Array, poly: Array, radius: Array) -> tuple[Array, Array, Array]:
    """Signed distance from points to row-paired rounded convex polygons.

    Parameters
    ----------
    points : (K, P, 2) query points, m.
    poly : (K, V, 2) convex polygon cores, counter-clockwise (repeated vertices, segments
        and single points allowed), m.
    radius : (K,) rounding radius of each polygon, m.

    Returns
    -------
    dist : (K, P) signed distance to the rounded polygon's surface (negative inside), m.
    normal : (K, P, 2) unit normal from the polygon towards the point.
    nearest : (K, P, 2) nearest point on the rounded polygon's surface.
    """
    a = poly[:, None, :, :]  # (K, 1, V, 2)
    b = np.roll(poly, -1, axis=1)[:, None, :, :]
    p = points[:, :, None, :]  # (K, P, 1, 2)
    e = b - a
    len2 = np.sum(e * e, axis=-1)
    t = np.clip(np.sum((p - a) * e, axis=-1) / np.maximum(len2, EPS), 0.0, 1.0)
    t = np.where(len2 > EPS, t, 0.0)
    q = a + t[..., None] * e  # (K, P, V, 2)
    d2 = np.sum((p - q) ** 2, axis=-1)
    k = np.argmin(d2, axis=2)  # nearest edge
    rows = np.arange(points.shape[0])[:, None]
    cols = np.arange(points.shape[1])[None, :]
    qn = q[rows, cols, k]  # (K, P, 2)
    dn = np.sqrt(d2[rows, cols, k])
    cross = e[..., 0] * (p - a)[..., 1] - e[..., 1] * (p - a)[..., 0]
    inside = np.all((cross > EPS) | (len2 <= EPS), axis=2) & np.any(len2 > EPS, axis=2)
    ek = e[:, 0][rows, k]  # (K, P, 2) nearest edge direction
    edge_out = np.stack([ek[..., 1], -ek[..., 0]], axis=-1)
    edge_len = np.linalg.norm(edge_out, axis=-1, keepdims=True)
    fallback = np.where(edge_len > EPS, edge_out / np.maximum(edge_len, EPS), np.array([1.0, 0.0]))
    diff = points - qn
    unit = diff / np.maximum(dn, EPS)[..., None]
    normal = np.where((dn > EPS)[..., None], np.where(inside[..., None], -unit, unit), fallback)
    dist = np.where(inside, -dn, dn) - radius[:, None]
    nearest = qn + radius[:, None, None] * normal
    return dist, normal, nearest


def pair_corner_contacts(
    body_i: Array, body_j: Array, radius: float
) -> tuple[Array, Array, Array, Array, NDArray[np.intp]]:
    """Corner contacts of K robot pairs with footprints ``body_i``, ``body_j`` (K, 4, 2).

    Every corner of i against j's body and every corner of j against i's body: 8
    contacts per pair. Returns, each (K, 8[, 2]): clearance (m), normal from j's body
    towards i's, the point on i, the point on j, and the pair row index (K, 8).
    """
    rad = np.full(body_i.shape[0], radius)
    ci, ni, qi = point_polygon(body_i, body_j, rad)  # i's corners vs j
    cj, nj, qj = point_polygon(body_j, body_i, rad)  # j's corners vs i (normal towards j)
    corner_i = body_i - radius * ni  # on i's rounded surface, facing j
    corner_j = body_j - radius * nj
    clear = np.concatenate([ci, cj], axis=1)
    normal = np.concatenate([ni, -nj], axis=1)
    point_i = np.concatenate([corner_i, qj], axis=1)
    point_j = np.concatenate([qi, corner_j], axis=1)
    index = np.repeat(np.arange(body_i.shape[0])[:, None], 8, axis=1)
    return clear, normal, point_i, point_j, index
