"""Eq. 2 compiled: the signed spring-damper between neighbouring robots, and the rest
lengths of those springs.

Per element: :func:`neighbour_magnitude` (eq. 2's signed magnitude for one pair),
:func:`pair_magnitude` (its direction and magnitude), :func:`repulsive` (the pushing
part), :func:`pair_force` (the force on robot i of one pair, along u_ij) and
:func:`formation_rest_length` (one pair's rest length). Fleet level:
:func:`neighbour_force` mirrors ``numpy_ref.forces.neighbour_force``
(including its scatter of each pair force onto both robots, +f on i and -f on j, summed
in pair order into two accumulators and subtracted, as ``np.bincount`` does),
:func:`neighbour_forces` gives it and its pushing part (eq. 10's F^ip) in one pass, and
:func:`rest_lengths` mirrors ``FleetController._rest_lengths``.

Units: positions m, velocities m/s, I2 N/m, rho N s/m; forces N. Pairs (i, j) (K,) int
index arrays, each pair once (``numpy_ref.neighbours``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.laws.attraction import unit

Array = NDArray[np.float64]
Index = NDArray[np.intp]


@njit(cache=True, error_model="numpy")
def neighbour_magnitude(
    d: float, closing: float, rest: float, I2: float, rho: float, repulsive_only: bool
) -> float:
    """Eq. 2's signed magnitude for one pair: I2 (d - rest) - rho closing, N.

    d the centre distance (m), closing = (v_i - v_j) . u_ij the closing speed (m/s),
    rest the spring's rest length (m). Positive attracts, negative repels. With
    ``repulsive_only`` the spring only pushes (clipped at zero from above) and the damper
    acts only while the pair closes (closing > 0) and the spring pushes (spring < 0).
    """
    spring = I2 * (d - rest)
    damper = -rho * closing
    if repulsive_only:
        spring = min(spring, 0.0)
        if not closing > 0.0:
            damper = 0.0
        if not spring < 0.0:
            damper = 0.0
    return spring + damper


@njit(cache=True, error_model="numpy", inline="always")
def pair_magnitude(
    dx: float,
    dy: float,
    dvx: float,
    dvy: float,
    rest: float,
    I2: float,
    rho: float,
    repulsive_only: bool,
) -> tuple[float, float, float]:
    """Eq. 2 for one pair as (u_x, u_y, magnitude): the force on robot i is magnitude
    times u_ij, N (robot j receives its opposite).

    (dx, dy) = xy_j - xy_i (m); (dvx, dvy) = v_i - v_j (m/s); rest (m). The direction is
    u_ij = d / |d|, or (1, 0) when |d| <= 1e-12 (coincident robots still separate, as in
    ``numpy_ref.forces.pair_directions``); closing = (v_i - v_j) . u_ij
    (:func:`neighbour_magnitude`).
    """
    ux, uy, d = unit(dx, dy, 1.0, 0.0)
    closing = dvx * ux + dvy * uy
    return ux, uy, neighbour_magnitude(d, closing, rest, I2, rho, repulsive_only)


@njit(cache=True, error_model="numpy", inline="always")
def repulsive(mag: float) -> float:
    """The pushing part of a pair's magnitude (numpy's ``part="repulsive"``, the F^ip of
    eq. 10): min(mag, 0), a NaN magnitude staying NaN as in ``np.minimum``."""
    return 0.0 if mag > 0.0 else mag


@njit(cache=True, error_model="numpy", inline="always")
def pair_force(
    dx: float,
    dy: float,
    dvx: float,
    dvy: float,
    rest: float,
    I2: float,
    rho: float,
    repulsive_only: bool,
    repulsive_part: bool,
) -> tuple[float, float]:
    """Eq. 2 for one pair: the force on robot i, N (robot j receives its opposite), from
    :func:`pair_magnitude`; with ``repulsive_part`` only its pushing part
    (:func:`repulsive`)."""
    ux, uy, mag = pair_magnitude(dx, dy, dvx, dvy, rest, I2, rho, repulsive_only)
    if repulsive_part:
        mag = repulsive(mag)
    return mag * ux, mag * uy


@njit(cache=True, error_model="numpy")
def neighbour_force(
    xy: Array,
    vel: Array,
    i: Index,
    j: Index,
    rest: Array,
    I2: float,
    rho: float,
    repulsive_only: bool = False,
    repulsive_part: bool = False,
) -> Array:
    """Eq. 2 for the fleet, ``numpy_ref.forces.neighbour_force``.

    xy, vel (N, 2) m and m/s; i, j (K,) the neighbour pairs; rest (K,) each pair's rest
    length (m); I2 N/m, rho N s/m. ``repulsive_only`` as in numpy; ``repulsive_part``
    True stands for numpy's ``part="repulsive"`` (False for ``part="all"``; a string
    cannot enter the compiled code). Each pair force f (:func:`pair_force`) acts +f on i
    and -f on j: Newton's third law holds exactly, and the (N, 2) result sums to zero up
    to rounding. K = 0 gives zeros; coincident robots get direction (1, 0), never NaN.
    """
    n = xy.shape[0]
    plus = np.zeros((n, 2))
    minus = np.zeros((n, 2))
    for k in range(i.shape[0]):
        a, b = i[k], j[k]
        fx, fy = pair_force(
            xy[b, 0] - xy[a, 0],
            xy[b, 1] - xy[a, 1],
            vel[a, 0] - vel[b, 0],
            vel[a, 1] - vel[b, 1],
            rest[k],
            I2,
            rho,
            repulsive_only,
            repulsive_part,
        )
        plus[a, 0] += fx
        plus[a, 1] += fy
        minus[b, 0] += fx
        minus[b, 1] += fy
    return plus - minus


@njit(cache=True, error_model="numpy")
def neighbour_forces(
    xy: Array,
    vel: Array,
    i: Index,
    j: Index,
    rest: Array,
    I2: float,
    rho: float,
    repulsive_only: bool = False,
) -> tuple[Array, Array]:
    """Eq. 2 and its pushing part in one pass over the pairs: (:func:`neighbour_force`
    with ``repulsive_part`` False, the same with True), each (N, 2) N and equal to those
    two calls to the last bit (the same terms summed in the same order)."""
    n = xy.shape[0]
    plus = np.zeros((n, 2))
    minus = np.zeros((n, 2))
    r_plus = np.zeros((n, 2))
    r_minus = np.zeros((n, 2))
    # A spring that only pushes gives a pair no force at or beyond its rest length (its
    # magnitude is exactly 0); such pairs are skipped, which changes no bit of the sums
    # (they start at +0 and so are never -0, where adding a zero would matter).
    skip_slack = repulsive_only and 0.0 <= I2 < np.inf
    for k in range(i.shape[0]):
        a, b = i[k], j[k]
        dx = xy[b, 0] - xy[a, 0]
        dy = xy[b, 1] - xy[a, 1]
        if skip_slack and math.sqrt(dx * dx + dy * dy) >= rest[k]:
            continue
        ux, uy, mag = pair_magnitude(
            dx,
            dy,
            vel[a, 0] - vel[b, 0],
            vel[a, 1] - vel[b, 1],
            rest[k],
            I2,
            rho,
            repulsive_only,
        )
        fx, fy = mag * ux, mag * uy
        plus[a, 0] += fx
        plus[a, 1] += fy
        minus[b, 0] += fx
        minus[b, 1] += fy
        push = repulsive(mag)
        fx, fy = push * ux, push * uy
        r_plus[a, 0] += fx
        r_plus[a, 1] += fy
        r_minus[b, 0] += fx
        r_minus[b, 1] += fy
    return plus - minus, r_plus - r_minus


@njit(cache=True, error_model="numpy", inline="always")
def formation_rest_length(
    same: bool, ex: float, ey: float, gx: float, gy: float, L: float
) -> float:
    """The default controller's rest length of one pair, m.

    For two robots of one formation (``same``): the smaller of their slot distance in the
    formation shape |e| (e = offset_i - offset_j) and their current slot distance |g|
    (g = slot_i - slot_j; shorter while slot relaxation squeezes the formation, so the
    springs never push against it). Robots of different formations: the optimal spacing
    L.
    """
    if same:
        return min(math.sqrt(ex * ex + ey * ey), math.sqrt(gx * gx + gy * gy))
    return L


@njit(cache=True, error_model="numpy")
def rest_lengths(
    i: Index,
    j: Index,
    group: Index,
    offsets_assigned: Array,
    slot_xy: Array,
    L: float,
    formation_rest_lengths: bool,
) -> Array:
    """Rest length of each neighbour pair (K,), m: ``FleetController._rest_lengths``.

    i, j (K,) pairs; group (N,) each robot's formation (pass zeros for a controller
    without groups, as numpy does); offsets_assigned (N, 2) = offsets[assign], each
    robot's offset in its formation shape (m); slot_xy (N, 2) the current slots (m);
    L the paper's spacing (m). Without ``formation_rest_lengths`` (the paper) every pair
    gets L; otherwise :func:`formation_rest_length`.
    """
    m = i.shape[0]
    out = np.empty(m)
    for k in range(m):
        if not formation_rest_lengths:
            out[k] = L
            continue
        a, b = i[k], j[k]
        out[k] = formation_rest_length(
            group[a] == group[b],
            offsets_assigned[a, 0] - offsets_assigned[b, 0],
            offsets_assigned[a, 1] - offsets_assigned[b, 1],
            slot_xy[a, 0] - slot_xy[b, 0],
            slot_xy[a, 1] - slot_xy[b, 1],
            L,
        )
    return out
