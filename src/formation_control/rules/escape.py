"""The tangential escape around obstacles (default controller), compiled.

Mirrors ``numpy_ref.conflict.choose_side`` (the side each robot circulates
around its nearest obstacle), ``numpy_ref.forces.vortex_force`` (the
tangential force) and their composition in ``FleetController._escape``. Lengths in m,
forces in N; obstacles arrive as clearances ``oc`` (N, K), normals ``on`` (N, K, 2) from
each obstacle towards each robot and centroids (K, 2).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.laws.attraction import unit

Array = NDArray[np.float64]
Side = NDArray[np.int8]
Bool = NDArray[np.bool_]

SIDE_TIE = 0.02
"""m: a robot closer than this to the line through the obstacle's centroid along its way
to the slot is dead centre and takes side +1 (``conflict.choose_side``'s default)."""


@njit(cache=True, error_model="numpy", inline="always")
def _sign(x: float) -> float:
    """np.sign for a finite float: -1, 0 or +1."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@njit(cache=True, error_model="numpy", inline="always")
def side_of(
    x: float,
    y: float,
    gx: float,
    gy: float,
    cx: float,
    cy: float,
    nx: float,
    ny: float,
    near: bool,
    prev: int,
    tie: float,
) -> int:
    """Circulation side of one robot around its nearest obstacle (default's escape rule).

    Robot at (x, y) m with unit goal direction (gx, gy), obstacle centroid (cx, cy) m and
    unit normal (nx, ny) from the obstacle towards the robot. lateral = g x (p - c) > 0
    when the robot is left of the line through the centroid along g; the fresh side is
    the sign s with s J n pointing to that side (J = +90 degrees), +1 when
    |lateral| < ``tie`` (m) or when that sign is 0. A kept side ``prev`` (+-1) wins over
    the fresh one; away from the obstacle (``near`` False) the side resets to 0.
    Returns -1, 0 or +1.
    """
    if not near:
        return 0
    if prev != 0:
        return prev
    rx = x - cx
    ry = y - cy
    lateral = gx * ry - gy * rx
    if abs(lateral) < tie:
        return 1
    s = _sign(lateral)
    # (J n) . (s J g), J n = (-ny, nx), J g = (-gy, gx)
    dot = -ny * (s * -gy) + nx * (s * gx)
    fresh = _sign(dot)
    return 1 if fresh == 0.0 else int(fresh)


@njit(cache=True, error_model="numpy", inline="always")
def vortex_term(
    clear: float,
    nx: float,
    ny: float,
    ax: float,
    ay: float,
    side: float,
    gain: float,
    influence: float,
) -> tuple[float, float]:
    """Tangential escape of one robot from one obstacle (default's escape rule), N.

    gain * max(-F_att . n, 0) * clip(1 - c / influence, 0, 1) along side * J n, J = +90
    degrees: clearance c (m), unit normal (nx, ny) from the obstacle towards the robot,
    attraction (ax, ay) N, side +-1, influence m. Zero when the attraction does not
    point into the obstacle or beyond the influence distance.
    """
    push = nx * ax + ny * ay
    w = 1.0 - clear / influence
    if w < 0.0:
        w = 0.0
    elif w > 1.0:
        w = 1.0
    m = -push
    if m < 0.0:
        m = 0.0
    mag = gain * m * w
    return mag * (-ny * side), mag * (nx * side)


@njit(cache=True, error_model="numpy")
def choose_side(
    xy: Array,
    goal_dir: Array,
    centroid: Array,
    normal: Array,
    near: Bool,
    prev: Side,
    tie: float,
) -> Side:
    """Sides (N,) int8 around each robot's nearest obstacle (default's escape rule).

    Mirrors ``numpy_ref.conflict.choose_side`` (:func:`side_of` per robot).
    xy (N, 2) m; goal_dir (N, 2) unit; centroid (N, 2) m of each robot's nearest
    obstacle; normal (N, 2) from it towards the robot; near (N,) bool; prev (N,) int8;
    tie m (numpy's default SIDE_TIE).
    """
    n = xy.shape[0]
    out = np.zeros(n, np.int8)
    for r in range(n):
        out[r] = side_of(
            xy[r, 0],
            xy[r, 1],
            goal_dir[r, 0],
            goal_dir[r, 1],
            centroid[r, 0],
            centroid[r, 1],
            normal[r, 0],
            normal[r, 1],
            near[r],
            prev[r],
            tie,
        )
    return out


@njit(cache=True, error_model="numpy", inline="always")
def _add_vortex(
    out: Array,
    r: int,
    clearance: Array,
    normal: Array,
    attraction: Array,
    side: float,
    gain: float,
    influence: float,
) -> None:
    """Add robot r's tangential escape from every obstacle to out[r]."""
    fx = 0.0
    fy = 0.0
    for k in range(clearance.shape[1]):
        tx, ty = vortex_term(
            clearance[r, k],
            normal[r, k, 0],
            normal[r, k, 1],
            attraction[r, 0],
            attraction[r, 1],
            side,
            gain,
            influence,
        )
        fx += tx
        fy += ty
    out[r, 0] = fx
    out[r, 1] = fy


@njit(cache=True, error_model="numpy")
def vortex_force(
    clearance: Array,
    normal: Array,
    attraction: Array,
    side: Array,
    gain: float,
    influence: float,
) -> Array:
    """Tangential escape summed over obstacles (default's escape rule), (N, 2) N.

    Mirrors ``numpy_ref.forces.vortex_force`` (:func:`vortex_term` per robot
    and obstacle). clearance (N, K) m; normal (N, K, 2) unit, from each obstacle towards
    each robot; attraction (N, 2) N; side (N,) float +-1; gain (dimensionless);
    influence m. Zeros with no obstacles or gain 0.
    """
    n = clearance.shape[0]
    out = np.zeros((n, 2))
    if clearance.shape[1] == 0 or gain == 0.0:
        return out
    for r in range(n):
        _add_vortex(out, r, clearance, normal, attraction, side[r], gain, influence)
    return out


@njit(cache=True, error_model="numpy", inline="always")
def _argmin(row: Array) -> int:
    """np.argmin of a 1-d row: the first minimum, or the first NaN if there is one."""
    best = 0
    low = row[0]
    if low != low:
        return 0
    for k in range(1, row.shape[0]):
        v = row[k]
        if v != v:
            return k
        if v < low:
            best = k
            low = v
    return best


@njit(cache=True, error_model="numpy")
def escape(
    xy: Array,
    heading: Array,
    slot_xy: Array,
    centroid: Array,
    oc: Array,
    on: Array,
    f_att: Array,
    side: Side,
    vortex_gain: float,
    influence: float,
) -> tuple[Array, Side]:
    """Tangential escape around the nearest obstacle and the kept sides (default).

    Mirrors ``FleetController._escape``: per robot, the nearest obstacle k (first
    minimum of ``oc``), near = oc[k] < influence, the goal direction the unit vector to
    the slot (the heading where the robot sits on its slot), the side from
    :func:`side_of` (tie SIDE_TIE), and the escape force of :func:`vortex_term` summed
    over all obstacles with side 0 taken as +1.

    xy, heading, slot_xy (N, 2): positions m, unit headings, slot positions m;
    centroid (K, 2) m; oc (N, K) m clearances; on (N, K, 2) unit normals from each
    obstacle towards each robot; f_att (N, 2) N attraction; side (N,) int8 previous
    sides; vortex_gain dimensionless; influence m. Returns (force (N, 2) N, side (N,)
    int8). With vortex_gain <= 0 or no obstacles: zeros and a copy of ``side``.
    """
    n = xy.shape[0]
    k_obs = oc.shape[1]
    out = np.zeros((n, 2))
    new = side.copy()
    if not (vortex_gain > 0.0 and k_obs > 0):
        return out, new
    for r in range(n):
        k = _argmin(oc[r])
        gx, gy, _ = unit(
            slot_xy[r, 0] - xy[r, 0], slot_xy[r, 1] - xy[r, 1], heading[r, 0], heading[r, 1]
        )
        s = side_of(
            xy[r, 0],
            xy[r, 1],
            gx,
            gy,
            centroid[k, 0],
            centroid[k, 1],
            on[r, k, 0],
            on[r, k, 1],
            oc[r, k] < influence,
            side[r],
            SIDE_TIE,
        )
        new[r] = s
        _add_vortex(out, r, oc, on, f_att, 1.0 if s == 0 else float(s), vortex_gain, influence)
    return out, new
