"""Eq. 1 compiled: the attraction of each robot to its virtual robot (formation slot).

Per element: :func:`unit` (the fallback rule of ``numpy_ref.forces.unit``),
:func:`attraction_paper_robot` and :func:`attraction_pd_robot` (one robot, scalars in,
the force (fx, fy) out). Fleet level: :func:`attraction_paper` and :func:`attraction_pd`,
which mirror ``numpy_ref.forces.attraction_paper`` and
``numpy_ref.forces.attraction_pd`` argument for argument and operation for
operation (no fused multiply-add, the same order of operations), so they agree with numpy
to the last bit up to the rounding of numpy's own dot products.

Units: positions m, velocities m/s, accelerations m/s^2, I1 N/m, mu N s/m, mass kg;
forces N. Arrays are float64, robots on the leading axis.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]

EPS = 1e-12
"""Norm (m or N) at or below which a vector has no direction (``forces._EPS``)."""


@njit(cache=True, error_model="numpy", inline="always")
def unit(x: float, y: float, fallback_x: float, fallback_y: float) -> tuple[float, float, float]:
    """The unit vector and norm of one 2-vector, ``numpy_ref.forces.unit``.

    Returns ``(ux, uy, norm)`` with norm = sqrt(x^2 + y^2). Where the norm is not above
    1e-12 (including NaN) the unit vector is ``(fallback_x, fallback_y)``: pass (0, 0)
    for numpy's default (no fallback), (1, 0) for the neighbour pairs. Never NaN for
    finite input.
    """
    norm = math.sqrt(x * x + y * y)
    if norm > EPS:
        return x / norm, y / norm, norm
    return fallback_x, fallback_y, norm


@njit(cache=True, error_model="numpy")
def attraction_paper_robot(
    dx: float, dy: float, vx: float, vy: float, svx: float, svy: float, I1: float, mu: float
) -> tuple[float, float]:
    """Eq. 1 as printed, one robot: (I1 ||d|| + mu (v_r - v_ir)) along u = d / ||d||.

    d = (dx, dy) = slot - robot (m); (vx, vy) the robot's velocity and (svx, svy) the
    slot's (m/s); v_r = sv . u and v_ir = v . u. Returns the force (fx, fy), N; zero when
    the robot sits on its slot (||d|| <= 1e-12, where u has no direction).
    """
    ux, uy, dist = unit(dx, dy, 0.0, 0.0)
    v_r = svx * ux + svy * uy
    v_ir = vx * ux + vy * uy
    mag = I1 * dist + mu * (v_r - v_ir)
    return mag * ux, mag * uy


@njit(cache=True, error_model="numpy")
def attraction_pd_robot(
    dx: float,
    dy: float,
    vx: float,
    vy: float,
    svx: float,
    svy: float,
    ax: float,
    ay: float,
    I1: float,
    mu: float,
    mass: float,
    limit: float,
) -> tuple[float, float]:
    """Eq. 1, default variant, one robot: sat(I1 d) + mu (v* - v) + M a*.

    d = slot - robot (m), v the robot's and v* the slot's velocity (m/s), a* = (ax, ay)
    the slot's acceleration (m/s^2; pass (0, 0) without feed-forward). sat scales the
    spring term down to magnitude ``limit`` (N) when it is larger; no saturation when
    limit <= 0. Returns (fx, fy), N; finite for finite input (the saturation divides by
    max(|spring|, 1e-12)).
    """
    spx, spy = I1 * dx, I1 * dy
    if limit > 0:
        mag = math.sqrt(spx * spx + spy * spy)
        k = min(1.0, limit / max(mag, 1e-12))
        spx, spy = spx * k, spy * k
    return spx + mu * (svx - vx) + mass * ax, spy + mu * (svy - vy) + mass * ay


@njit(cache=True, error_model="numpy")
def attraction_paper(
    xy: Array, vel: Array, slot_xy: Array, slot_vel: Array, I1: float, mu: float
) -> Array:
    """Eq. 1 as printed for the fleet, ``numpy_ref.forces.attraction_paper``.

    xy, vel (N, 2): robot positions (m) and velocities (m/s); slot_xy, slot_vel (N, 2):
    the virtual robots'. I1 N/m, mu N s/m. Returns (N, 2) forces, N (zero rows for
    robots on their slot). N = 0 gives a (0, 2) array.
    """
    n = xy.shape[0]
    out = np.empty((n, 2))
    for r in range(n):
        out[r, 0], out[r, 1] = attraction_paper_robot(
            slot_xy[r, 0] - xy[r, 0],
            slot_xy[r, 1] - xy[r, 1],
            vel[r, 0],
            vel[r, 1],
            slot_vel[r, 0],
            slot_vel[r, 1],
            I1,
            mu,
        )
    return out


@njit(cache=True, error_model="numpy")
def attraction_pd(
    xy: Array,
    vel: Array,
    slot_xy: Array,
    slot_vel: Array,
    slot_acc: Array,
    I1: float,
    mu: float,
    mass: float,
    limit: float = 0.0,
) -> Array:
    """Eq. 1, default variant for the fleet, ``numpy_ref.forces.attraction_pd``.

    F = sat(I1 (p* - p)) + mu (v* - v) + M a*: xy, vel, slot_xy, slot_vel, slot_acc
    (N, 2) in m, m/s, m/s^2 (pass zeros for no feed-forward); I1 N/m, mu N s/m, mass kg,
    limit N (0: no saturation). Returns (N, 2) forces, N.
    """
    n = xy.shape[0]
    out = np.empty((n, 2))
    for r in range(n):
        out[r, 0], out[r, 1] = attraction_pd_robot(
            slot_xy[r, 0] - xy[r, 0],
            slot_xy[r, 1] - xy[r, 1],
            vel[r, 0],
            vel[r, 1],
            slot_vel[r, 0],
            slot_vel[r, 1],
            slot_acc[r, 0],
            slot_acc[r, 1],
            I1,
            mu,
            mass,
            limit,
        )
    return out
