"""Eq. 3 compiled: repulsion from obstacles within an influence distance, and the
default controller's near-contact barrier from obstacles.

Per element: :func:`obstacle_magnitude` (eq. 3 for one robot and one obstacle) and
:func:`barrier_magnitude` (the 1/c barrier for one clearance; the robot-robot contact
barrier of the rules uses the same formula). Fleet level: :func:`obstacle_force` and
:func:`obstacle_barrier` mirror ``numpy_ref.forces.obstacle_force`` and
``numpy_ref.forces.obstacle_barrier``.

The clearances and normals are computed elsewhere (robot bodies against obstacle
polygons, :mod:`formation_control.geometry.kernels`): clearance (N, K) m from robot i's
body to obstacle k's surface (<= 0 when touching), normal (N, K, 2) the unit vector from
obstacle k's nearest point towards robot i. Forces (N, 2) N, pointing away from the
obstacles (so eq. 4 adds them).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]

BARRIER_FLOOR = 1e-3
"""m: the barrier's clearance is floored here, so touching bodies get a large finite push."""


@njit(cache=True, error_model="numpy", inline="always")
def obstacle_magnitude(
    clearance: float, approach: float, I3: float, sigma: float, influence: float
) -> float:
    """Eq. 3 for one robot and one obstacle: max(I3 (d0 - c) + sigma v_ik, 0), N.

    clearance c (m), approach v_ik the speed towards the obstacle (m/s, positive when
    approaching), I3 N/m, sigma N s/m, influence d0 (m). Zero at or beyond d0 (the
    paper's ``I3 ||L - d_ik||`` would repel everywhere) and never negative (a repulsion
    never attracts); zero for a NaN clearance.
    """
    if clearance < influence:
        return max(I3 * (influence - clearance) + sigma * approach, 0.0)
    return 0.0


@njit(cache=True, error_model="numpy", inline="always")
def barrier_magnitude(clearance: float, gain: float, distance: float) -> float:
    """Near-contact barrier for one clearance c (m): gain (1/max(c, 1 mm) - 1/distance)
    for c < distance, else 0; gain N m, distance m; N, positive (pushes apart)."""
    if clearance < distance:
        return gain * (1.0 / max(clearance, BARRIER_FLOOR) - 1.0 / distance)
    return 0.0


@njit(cache=True, error_model="numpy")
def obstacle_force(
    clearance: Array, normal: Array, vel: Array, I3: float, sigma: float, influence: float
) -> Array:
    """Eq. 3 for the fleet, ``numpy_ref.forces.obstacle_force``.

    clearance (N, K) m, normal (N, K, 2), vel (N, 2) m/s; I3 N/m, sigma N s/m,
    influence d0 m. v_ik = -vel_i . normal_ik; each robot's force is the sum over
    obstacles (in k order) of :func:`obstacle_magnitude` times the normal. Returns
    (N, 2), N; zeros for K = 0.
    """
    n, kk = clearance.shape[0], clearance.shape[1]
    out = np.zeros((n, 2))
    for r in range(n):
        fx = fy = 0.0
        for k in range(kk):
            nx, ny = normal[r, k, 0], normal[r, k, 1]
            approach = -(nx * vel[r, 0] + ny * vel[r, 1])
            mag = obstacle_magnitude(clearance[r, k], approach, I3, sigma, influence)
            fx += mag * nx
            fy += mag * ny
        out[r, 0], out[r, 1] = fx, fy
    return out


@njit(cache=True, error_model="numpy")
def obstacle_barrier(clearance: Array, normal: Array, gain: float, distance: float) -> Array:
    """The default's near-contact barrier from obstacles for the fleet,
    ``numpy_ref.forces.obstacle_barrier``.

    clearance (N, K) m, normal (N, K, 2); gain N m, distance m. Each robot's force is the
    sum over obstacles of :func:`barrier_magnitude` times the normal. Returns (N, 2), N;
    zeros for K = 0 or gain = 0.
    """
    n, kk = clearance.shape[0], clearance.shape[1]
    out = np.zeros((n, 2))
    if gain == 0.0:
        return out
    for r in range(n):
        fx = fy = 0.0
        for k in range(kk):
            mag = barrier_magnitude(clearance[r, k], gain, distance)
            fx += mag * normal[r, k, 0]
            fy += mag * normal[r, k, 1]
        out[r, 0], out[r, 1] = fx, fy
    return out
