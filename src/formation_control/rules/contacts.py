"""Contacts, compiled: footprints, body-to-obstacle and body-to-body clearances, and the
corner contacts of one pair for the safety filter.

The per-tick geometry of the default controller (``FleetController`` in
tests/reference_controller.py), one small pure numba function per rule and one
fleet-level function per numpy function it mirrors:

========================  ========================================================
``rect_vertices``         ``geometry.rect_vertices``: footprints (N, 4, 2)
``obstacle_clearance``    ``controller.obstacle_clearance``: (N, K) body clearances
``body_pairs``            ``FleetController._body_pairs``: neighbour pairs' clearances
``corner_row``            ``corners.pair_corner_contacts``: one corner contact
========================  ========================================================

The fleet-level corner contacts are in :mod:`formation_control.rules.corner_contacts`.

Clearances of rounded convex polygons run the compiled distance of
:mod:`formation_control.geometry.kernels` (``clearance_row``, the row kernel behind
``geometry.clearance``), so they agree with numpy to the last bit. Obstacles arrive as
``verts (K, V, 2)`` and ``radius (K,)`` (the fields of ``geometry.Shapes``); lengths are
metres, float64; indices int64 (np.intp).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.geometry.kernels import clearance_row

Array = NDArray[np.float64]
Index = NDArray[np.intp]

__all__ = [
    "body_pairs",
    "body_pairs_within",
    "corner_contact",
    "corner_row",
    "enclosing_disc",
    "obstacle_clearance",
    "pair_corner_contacts",
    "point_polygon",
    "point_polygon_rows",
    "rect_vertices",
    "rect_vertices_along",
    "refine_pairs",
]

EPS = 1e-12
"""corners.EPS: squared edge lengths and distances below this are degenerate."""
BOUND_TOL = 1e-9
"""Relative margin (m per m of coordinate) added to an enclosing disc's radius: a corner is
skipped only when it is farther than its reach by more than any round-off."""


@njit(cache=True, error_model="numpy")
def rect_vertices(center: Array, theta: Array, length: float, width: float) -> Array:
    """Footprints: corners (N, 4, 2) of rectangles ``length`` x ``width`` (m) centred at
    ``center`` (N, 2) and turned by ``theta`` (N,) rad, CCW from the rear-right corner
    (rear-right, front-right, front-left, rear-left), as ``geometry.rect_vertices``
    (:func:`rect_vertices_along` of the unit headings)."""
    n = center.shape[0]
    heading = np.empty((n, 2))
    for r in range(n):
        heading[r, 0] = math.cos(theta[r])
        heading[r, 1] = math.sin(theta[r])
    return rect_vertices_along(center, heading, length, width)


@njit(cache=True, error_model="numpy")
def rect_vertices_along(center: Array, heading: Array, length: float, width: float) -> Array:
    """:func:`rect_vertices` with the unit headings (cos theta, sin theta) (N, 2) given,
    as the fleet step has them (no second cos and sin a robot)."""
    n = center.shape[0]
    out = np.empty((n, 4, 2))
    hl = 0.5 * length
    hw = 0.5 * width
    for r in range(n):
        c = heading[r, 0]
        s = heading[r, 1]
        for q in range(4):
            lx = (-1.0 if q == 0 or q == 3 else 1.0) * hl
            ly = (-1.0 if q < 2 else 1.0) * hw
            out[r, q, 0] = center[r, 0] + c * lx - s * ly
            out[r, q, 1] = center[r, 1] + s * lx + c * ly
    return out


@njit(cache=True, error_model="numpy")
def obstacle_clearance(
    body: Array, verts: Array, radius: Array, body_radius: float
) -> tuple[Array, Array, Array]:
    """Body-to-surface clearance of every robot to every obstacle (eq. 3's distance
    measured from the body), as ``controller.obstacle_clearance``.

    body (N, 4, 2) footprint cores rounded by ``body_radius`` (m); verts (K, V, 2) and
    radius (K,) the obstacles. Returns clear (N, K) m, normal (N, K, 2) unit vectors from
    each obstacle towards each robot, point (N, K, 2) the nearest point on each robot's
    rounded surface, m. K = 0 gives (N, 0[, 2]) arrays.
    """
    n = body.shape[0]
    k = verts.shape[0]
    clear = np.empty((n, k))
    normal = np.empty((n, k, 2))
    point = np.empty((n, k, 2))
    for r in range(n):
        for o in range(k):
            c, nx, ny, pax, pay, _, _ = clearance_row(body[r], body_radius, verts[o], radius[o])
            clear[r, o] = c
            normal[r, o, 0] = nx
            normal[r, o, 1] = ny
            point[r, o, 0] = pax
            point[r, o, 1] = pay
    return clear, normal, point


@njit(cache=True, error_model="numpy")
def body_pairs(
    xy: Array,
    body: Array,
    i: Index,
    j: Index,
    body_radius: float,
    half_diagonal: float,
    body_reach: float,
    enabled: bool,
) -> tuple[Index, Index, Array, Array, Array, Array]:
    """Footprint clearances of the neighbour pairs whose bodies can come within
    ``body_reach`` (the contact barrier's and the safety filter's pairs), as
    ``FleetController._body_pairs``: :func:`body_pairs_within` with every clearance
    exact. Returns the BodyPairs fields in the pairs' order: i, j (M,), clear (M,) m,
    normal (M, 2) from j's body towards i's, point_i, point_j (M, 2) the nearest points
    on each rounded body."""
    no_group = np.zeros(xy.shape[0], np.intp)
    ci, cj, clear, normal, pi, pj, _ = body_pairs_within(
        xy, body, i, j, body_radius, half_diagonal, body_reach, enabled, np.inf, no_group,
        np.inf, np.inf,
    )  # fmt: skip
    return ci, cj, clear, normal, pi, pj


@njit(cache=True, error_model="numpy")
def body_pairs_within(
    xy: Array,
    body: Array,
    i: Index,
    j: Index,
    body_radius: float,
    half_diagonal: float,
    body_reach: float,
    enabled: bool,
    exact_reach: float,
    group: Index,
    value_reach: float,
    other_reach: float,
) -> tuple[Index, Index, Array, Array, Array, Array, NDArray[np.bool_]]:
    """The body pairs of :func:`body_pairs`, their clearances exact only where a rule
    reads them: below ``value_reach`` (m), or below ``other_reach`` (m) for robots of
    different formations (group (N,)).

    xy (N, 2) centres, body (N, 4, 2) footprint cores rounded by ``body_radius`` (m);
    i, j (P,) the neighbour pairs. A pair is kept when its centres are closer than
    2 half_diagonal + body_reach (squared distances compared); none when ``enabled`` is
    False (contact_gain == 0 and no governor). A pair whose clearance is at least c,
    where c lies at or beyond the reaches, gets c as its clear, normal (1, 0) and its
    centres as points, and exact False, until :func:`refine_pairs` measures it:

    - centres d >= 2 half_diagonal + exact_reach apart (exact_reach >= both reaches):
      c = d - 2 half_diagonal - tol, the enclosing discs' bound;
    - closer ones: c = the gap of the cores' projections on the centres' direction,
      less 2 body_radius and tol, when c >= value_reach (and >= other_reach across
      formations); the others are measured (:func:`refine_pairs`), as are coincident
      centres and cores with a non-finite corner.

    tol = BOUND_TOL (1 + |x_i| + |y_i| + |x_j| + |y_j|) covers the round-off of both
    bounds and of the measured clearance. Returns (i, j, clear, normal, point_i,
    point_j, exact (M,) bool)."""
    reach = 2.0 * half_diagonal + body_reach
    reach2 = reach * reach
    near = 2.0 * half_diagonal + exact_reach
    near2 = near * near
    p = i.shape[0]
    kept = np.empty(p, dtype=np.intp)  # the pairs kept, in order
    m = 0
    if enabled:
        for q in range(p):
            dx = xy[j[q], 0] - xy[i[q], 0]
            dy = xy[j[q], 1] - xy[i[q], 1]
            if dx * dx + dy * dy < reach2:
                kept[m] = q
                m += 1
    ci = np.empty(m, dtype=np.intp)
    cj = np.empty(m, dtype=np.intp)
    clear = np.empty(m)
    normal = np.empty((m, 2))
    pi = np.empty((m, 2))
    pj = np.empty((m, 2))
    exact = np.zeros(m, np.bool_)
    near_pair = np.zeros(m, np.bool_)  # measured below, by refine_pairs
    for r in range(m):
        a, b = i[kept[r]], j[kept[r]]
        ci[r] = a
        cj[r] = b
        dx = xy[b, 0] - xy[a, 0]
        dy = xy[b, 1] - xy[a, 1]
        d2 = dx * dx + dy * dy
        tol = BOUND_TOL * (1.0 + abs(xy[a, 0]) + abs(xy[a, 1]) + abs(xy[b, 0]) + abs(xy[b, 1]))
        if d2 < near2:
            # the cores' gap along u = (dx, dy) / d: min over b's corners of u . corner
            # less max over a's (written here: a helper taking body costs a count a pair)
            d = math.sqrt(d2)
            ux, uy = dx / d, dy / d
            top = -np.inf
            low = np.inf
            every = 0.0  # the projections' sum: not finite when one is not (or d = 0)
            for q in range(body.shape[1]):
                sa = body[a, q, 0] * ux + body[a, q, 1] * uy
                sb = body[b, q, 0] * ux + body[b, q, 1] * uy
                top = max(top, sa)
                low = min(low, sb)
                every += sa + sb
            c = low - top - 2.0 * body_radius - tol
            floor = value_reach if group[a] == group[b] else max(value_reach, other_reach)
            if not (c >= floor and math.isfinite(every)):  # the clearance may be read
                near_pair[r] = True
                continue
        else:
            c = math.sqrt(d2) - 2.0 * half_diagonal - tol
        clear[r] = c
        normal[r, 0], normal[r, 1] = 1.0, 0.0
        pi[r, 0], pi[r, 1], pj[r, 0], pj[r, 1] = xy[a, 0], xy[a, 1], xy[b, 0], xy[b, 1]
    refine_pairs(body, ci, cj, body_radius, near_pair, exact, clear, normal, pi, pj)
    return ci, cj, clear, normal, pi, pj, exact


@njit(cache=True, error_model="numpy")
def refine_pairs(
    body: Array,
    bi: Index,
    bj: Index,
    body_radius: float,
    mask: NDArray[np.bool_],
    exact: NDArray[np.bool_],
    clear: Array,
    normal: Array,
    pi: Array,
    pj: Array,
) -> None:
    """Measures, in place, the pairs of a :func:`body_pairs_within` list with mask[k]
    (M,) whose clearance is not exact yet, as :func:`body_pairs` measures them
    (``clearance_row``). The rows are written here, in the loop: an inlined helper taking
    the output arrays would cost a reference count of each a pair."""
    for r in range(bi.shape[0]):
        if mask[r] and not exact[r]:
            c, nx, ny, pax, pay, pbx, pby = clearance_row(
                body[bi[r]], body_radius, body[bj[r]], body_radius
            )
            clear[r] = c
            normal[r, 0], normal[r, 1] = nx, ny
            pi[r, 0], pi[r, 1] = pax, pay
            pj[r, 0], pj[r, 1] = pbx, pby
            exact[r] = True


@njit(cache=True, error_model="numpy", inline="always")
def point_polygon(
    px: float, py: float, poly: Array, radius: float
) -> tuple[float, float, float, float, float]:
    """Signed distance from the point (px, py) to a rounded convex polygon (core ``poly``
    (V, 2) CCW, repeated vertices, segments and single points allowed; radius m), as one
    entry of ``corners.point_polygon``.

    Returns ``dist, nx, ny, qx, qy``: the distance to the rounded surface (m, negative
    inside), the unit normal from the polygon towards the point and the nearest point on
    the rounded surface. The nearest edge is the first of the minimal squared distance;
    on the core's boundary the normal is that edge's outward normal, then (1, 0).
    """
    nv = poly.shape[0]
    best = np.inf
    qx = 0.0
    qy = 0.0
    ex_k = 0.0
    ey_k = 0.0
    inside = True
    any_edge = False
    for v in range(nv):
        w = v + 1 if v + 1 < nv else 0
        ax = poly[v, 0]
        ay = poly[v, 1]
        ex = poly[w, 0] - ax
        ey = poly[w, 1] - ay
        len2 = ex * ex + ey * ey
        wx = px - ax
        wy = py - ay
        t = 0.0
        if len2 > EPS:
            t = (wx * ex + wy * ey) / max(len2, EPS)
            t = min(max(t, 0.0), 1.0)
            any_edge = True
        fx = ax + t * ex
        fy = ay + t * ey
        d2 = (px - fx) ** 2 + (py - fy) ** 2
        if v == 0 or d2 < best:
            best = d2
            qx = fx
            qy = fy
            ex_k = ex
            ey_k = ey
        cross = ex * wy - ey * wx
        if not (cross > EPS or len2 <= EPS):
            inside = False
    inside = inside and any_edge
    dn = math.sqrt(best)
    if dn > EPS:
        den = max(dn, EPS)
        nx = (px - qx) / den
        ny = (py - qy) / den
        if inside:
            nx = -nx
            ny = -ny
    else:
        ox = ey_k
        oy = -ex_k
        olen = math.sqrt(ox * ox + oy * oy)
        if olen > EPS:
            nx = ox / max(olen, EPS)
            ny = oy / max(olen, EPS)
        else:
            nx = 1.0
            ny = 0.0
    dist = (-dn if inside else dn) - radius
    return dist, nx, ny, qx + radius * nx, qy + radius * ny


@njit(cache=True, error_model="numpy")
def point_polygon_rows(points: Array, poly: Array, radius: Array) -> tuple[Array, Array, Array]:
    """``corners.point_polygon`` over rows: points (K, P, 2) against row-paired rounded
    polygons poly (K, V, 2), radius (K,). Returns dist (K, P) m, normal (K, P, 2) from
    the polygon towards each point, nearest (K, P, 2) points on the rounded surface."""
    k, npt = points.shape[0], points.shape[1]
    dist = np.empty((k, npt))
    normal = np.empty((k, npt, 2))
    nearest = np.empty((k, npt, 2))
    for r in range(k):
        for q in range(npt):
            d, nx, ny, qx, qy = point_polygon(points[r, q, 0], points[r, q, 1], poly[r], radius[r])
            dist[r, q] = d
            normal[r, q, 0] = nx
            normal[r, q, 1] = ny
            nearest[r, q, 0] = qx
            nearest[r, q, 1] = qy
    return dist, normal, nearest


@njit(cache=True, error_model="numpy", inline="always")
def corner_row(
    cx: float, cy: float, other: Array, radius: float, of_i: bool
) -> tuple[float, float, float, float, float, float, float]:
    """One corner contact (``corners.pair_corner_contacts``): the corner (cx, cy) of one
    body of a pair against the other's rounded core ``other`` (4, 2); ``of_i``: the
    corner is i's (else j's). Returns the clearance (m), the normal from j's body towards
    i's (2), the point on i (2) and the point on j (2)."""
    d, nx, ny, qx, qy = point_polygon(cx, cy, other, radius)
    if of_i:  # normal from j towards the corner
        return d, nx, ny, cx - radius * nx, cy - radius * ny, qx, qy
    return d, -nx, -ny, qx, qy, cx - radius * nx, cy - radius * ny  # from i, reversed


@njit(cache=True, error_model="numpy", inline="always")
def corner_contact(
    cx: float, cy: float, other: Array, radius: float, of_i: bool, out: Array, row: int
) -> None:
    """:func:`corner_row` written to out[row] (7,)."""
    c = corner_row(cx, cy, other, radius, of_i)
    for k in range(7):
        out[row, k] = c[k]


@njit(cache=True, error_model="numpy", inline="always")
def pair_corner_contacts(body_i: Array, body_j: Array, radius: float, out: Array) -> None:
    """The 8 corner contacts of one robot pair (``corners.pair_corner_contacts``): the
    corners of i (4, 2) against j's rounded body, then j's corners against i's
    (:func:`corner_contact`).

    Writes ``out`` (8, 7): per contact the clearance (m), the normal from j's body
    towards i's (2), the point on i (2) and the point on j (2).
    """
    for q in range(4):
        corner_contact(body_i[q, 0], body_i[q, 1], body_j, radius, True, out, q)
    for q in range(4):
        corner_contact(body_j[q, 0], body_j[q, 1], body_i, radius, False, out, 4 + q)


@njit(cache=True, error_model="numpy", inline="always")
def enclosing_disc(poly: Array) -> tuple[float, float, float]:
    """A disc holding the polygon ``poly`` (V, 2): (cx, cy) its vertex mean, radius the
    distance to the farthest vertex plus BOUND_TOL (1 + |cx| + |cy|) (m), so that round-off
    never makes it smaller than the polygon."""
    nv = poly.shape[0]
    cx, cy = 0.0, 0.0
    for v in range(nv):
        cx += poly[v, 0]
        cy += poly[v, 1]
    cx, cy = cx / nv, cy / nv
    r2 = 0.0
    for v in range(nv):
        r2 = max(r2, (poly[v, 0] - cx) ** 2 + (poly[v, 1] - cy) ** 2)
    return cx, cy, math.sqrt(r2) + BOUND_TOL * (1.0 + abs(cx) + abs(cy))
