"""Rows of the velocity safety filter, compiled: approach caps, contact rows, the wheel
box and the crowd and turning caps.

Each row is a half-plane ``a . (v, omega) <= b`` on one robot's command. The fleet-level
functions mirror, operation for operation and row for row, ``safety.approach_cap``,
``safety.constraints``, ``safety.wheel_box`` (``numpy_ref.safety``) and
the crowd rows of the numpy reference (tests/reference_controller.py): the filter keeps
each robot's tightest rows, so the order of equal rows must match the numpy reference
as well as their values. Inputs are float64 / intp arrays, lengths in m, speeds in m/s,
turn rates in rad/s; finite input is assumed (NaN is not screened, as in numpy).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]
Index = NDArray[np.intp]


# ------------------------------------------------------------------ per-element rules
@njit(cache=True, error_model="numpy", inline="always")
def cap_speed(clearance: float, margin: float, accel: float, reach: float) -> float:
    """Braking-curve cap of one contact (the rule of ``safety.approach_cap``).

    The largest closing speed (m/s) from which a robot braking at ``accel`` (m/s^2)
    still stops within ``clearance - margin - reach`` (m): sqrt(2 accel room), with the
    room clipped at 0 (never negative, no NaN for a contact inside the margin)."""
    room = clearance - margin - reach
    if room < 0.0:
        room = 0.0
    return math.sqrt(2.0 * accel * room)


@njit(cache=True, error_model="numpy", inline="always")
def lever_point(
    px: float, py: float, cx: float, cy: float, hx: float, hy: float, lever: float
) -> tuple[float, float]:
    """A point (px, py) of a body (m) measured from its axle centre, the centre of
    rotation, which lies ``lever`` (m) behind the body centre (cx, cy) along the unit
    heading (hx, hy): r = p - c + lever h."""
    return px - cx + lever * hx, py - cy + lever * hy


@njit(cache=True, error_model="numpy", inline="always")
def contact_row(
    hx: float, hy: float, rx: float, ry: float, nx: float, ny: float
) -> tuple[float, float]:
    """Row coefficients of one contact: the contact point r (from the axle centre, m)
    approaches the body along the unit normal n (from the body towards the robot) at
    -(v (h . n) + omega (r x n)), so a = (-(h . n), -(r x n)) (1, m)."""
    return -(hx * nx + hy * ny), -(rx * ny - ry * nx)


@njit(cache=True, error_model="numpy", inline="always")
def robot_contact_row(
    xy: Array,
    heading: Array,
    vel: Array,
    omega: Array,
    me: int,
    other: int,
    nx: float,
    ny: float,
    p: Array,
    q: Array,
    clear: float,
    accel: float,
    margin: float,
    dt: float,
    lever: float,
) -> tuple[float, float, float]:
    """The row of robot ``me`` against robot ``other`` (one side of a pair, the rule of
    ``safety.constraints``): unit normal (nx, ny) from the other's body towards ``me``'s,
    nearest points p on ``me``'s body and q on the other's (2,), clearance ``clear`` (m).

    The other's nearest point moves with its rotation too (v_o + omega_o J r_o); the
    closing speed (>= 0) is how fast the other approaches minus how fast ``me`` does, and
    each robot brakes at half ``accel`` for its half of the gap, with two ticks of
    closing reserved. Returns (a0, a1, b)."""
    rx, ry = lever_point(p[0], p[1], xy[me, 0], xy[me, 1], heading[me, 0], heading[me, 1], lever)
    ox, oy = lever_point(
        q[0], q[1], xy[other, 0], xy[other, 1], heading[other, 0], heading[other, 1], lever
    )
    w = omega[other]
    vox = vel[other, 0] + w * -oy
    voy = vel[other, 1] + w * ox
    other_in = vox * nx + voy * ny  # > 0: the other approaches
    closing = other_in - (vel[me, 0] * nx + vel[me, 1] * ny)
    if closing < 0.0:
        closing = 0.0
    b = cap_speed(clear, margin, 0.5 * accel, 2.0 * dt * closing)
    a0, a1 = contact_row(heading[me, 0], heading[me, 1], rx, ry, nx, ny)
    return a0, a1, b


@njit(cache=True, error_model="numpy", inline="always")
def obstacle_contact_row(
    xy: Array,
    heading: Array,
    vel: Array,
    me: int,
    clear: float,
    nx: float,
    ny: float,
    px: float,
    py: float,
    accel: float,
    margin: float,
    dt: float,
    lever: float,
) -> tuple[float, float, float]:
    """The row of robot ``me`` against an obstacle (the rule of ``safety.constraints``):
    clearance ``clear`` (m), unit normal (nx, ny) from the obstacle towards the robot,
    contact point (px, py) on the robot. The obstacle stands still, so the closing speed
    is the robot's own (>= 0), braking at the full ``accel``. Returns (a0, a1, b)."""
    rx, ry = lever_point(px, py, xy[me, 0], xy[me, 1], heading[me, 0], heading[me, 1], lever)
    closing = -(vel[me, 0] * nx + vel[me, 1] * ny)
    if closing < 0.0:
        closing = 0.0
    b = cap_speed(clear, margin, accel, 2.0 * dt * closing)
    a0, a1 = contact_row(heading[me, 0], heading[me, 1], rx, ry, nx, ny)
    return a0, a1, b


@njit(cache=True, error_model="numpy", inline="always")
def wheel_bounds(prev: float, room: float, wheel_speed_max: float) -> tuple[float, float]:
    """Bounds of one wheel's next command (m/s) within ``room`` of its previous one and
    within +-wheel_speed_max: (upper, -lower), as the rows v_w <= upper, -v_w <= -lower."""
    up = prev + room
    if wheel_speed_max < up:
        up = wheel_speed_max
    lo = prev - room
    if lo < -wheel_speed_max:
        lo = -wheel_speed_max
    return up, -lo


@njit(cache=True, error_model="numpy", inline="always")
def crowd_level(count: int, crowd_count: int) -> int:
    """The crowd rule of one robot with ``count`` bodies of other formations within the
    crowd reach: 0 none, 1 one such body (turning cap only; needs count < crowd_count),
    2 a crowd (count >= crowd_count: speed and turning caps)."""
    if count >= crowd_count:
        return 2
    if count >= 1:
        return 1
    return 0


# ------------------------------------------------------------------ fleet level
@njit(cache=True, error_model="numpy")
def approach_cap(clearance: Array, margin: float, accel: float, reach: Array) -> Array:
    """``safety.approach_cap`` over R contacts: clearance (R,) m, reach (R,) m, margin m,
    accel m/s^2. Returns the caps (R,) m/s, never negative (:func:`cap_speed`)."""
    out = np.empty(clearance.shape[0])
    for k in range(clearance.shape[0]):
        out[k] = cap_speed(clearance[k], margin, accel, reach[k])
    return out


@njit(cache=True, error_model="numpy")
def constraints(
    xy: Array,
    heading: Array,
    vel: Array,
    omega: Array,
    pair_i: Index,
    pair_j: Index,
    pair_clear: Array,
    pair_normal: Array,
    pair_pa: Array,
    pair_pb: Array,
    obs_clear: Array,
    obs_normal: Array,
    obs_pa: Array,
    accel: float,
    margin_robot: float,
    margin_obstacle: float,
    dt: float,
    lever: float,
    reach_robot: float,
    reach_obstacle: float,
    extra_who: Index,
    extra_clear: Array,
    extra_normal: Array,
    extra_pa: Array,
) -> tuple[Index, Array, Array]:
    """Safety rows a . (v, omega) <= b, one per (robot, nearby body): ``safety.constraints``.

    xy, heading, vel (N, 2): body centres (m), unit headings, body-centre velocities
    (m/s); omega (N,) rad/s. pair_i, pair_j (K,) robot pairs with clearances pair_clear
    (K,) m, normals pair_normal (K, 2) from j's body towards i's and the nearest points
    pair_pa on i's and pair_pb on j's bodies (K, 2). obs_clear (N, M), obs_normal and
    obs_pa (N, M, 2): robot-obstacle clearances, normals from the obstacle towards the
    robot, nearest points on the robot. extra_* (E,), (E,), (E, 2), (E, 2): further
    robot-obstacle contacts (numpy's ``obs_extra``; pass E = 0 arrays for None). accel
    m/s^2, margins and reaches m, dt s, lever m (as numpy's keyword arguments, all
    required here). Only contacts closer than their reach give a row.

    Rows in numpy's order: the near pairs for i, the near pairs for j (normal reversed,
    pa and pb swapped), then the obstacle contacts robot-major over (N, M), then the
    extra contacts. Returns (who (R,) intp, a (R, 2), b (R,) m/s)."""
    n_rob = obs_clear.shape[0]
    m = obs_clear.shape[1]
    n_pairs = pair_i.shape[0]
    n_near = 0
    for k in range(n_pairs):
        if pair_clear[k] < reach_robot:
            n_near += 1
    n_obs = 0
    for r in range(n_rob):
        for k in range(m):
            if obs_clear[r, k] < reach_obstacle:
                n_obs += 1
    for e in range(extra_who.shape[0]):
        if extra_clear[e] < reach_obstacle:
            n_obs += 1
    total = 2 * n_near + n_obs
    who = np.empty(total, np.intp)
    a = np.empty((total, 2))
    b = np.empty(total)
    row = 0
    for side in range(2):
        for k in range(n_pairs):
            if not pair_clear[k] < reach_robot:
                continue
            if side == 0:
                me, other = pair_i[k], pair_j[k]
                nx, ny = pair_normal[k, 0], pair_normal[k, 1]
                p, q = pair_pa[k], pair_pb[k]
            else:
                me, other = pair_j[k], pair_i[k]
                nx, ny = -pair_normal[k, 0], -pair_normal[k, 1]
                p, q = pair_pb[k], pair_pa[k]
            a0, a1, cap = robot_contact_row(
                xy,
                heading,
                vel,
                omega,
                me,
                other,
                nx,
                ny,
                p,
                q,
                pair_clear[k],
                accel,
                margin_robot,
                dt,
                lever,
            )
            who[row] = me
            a[row, 0], a[row, 1], b[row] = a0, a1, cap
            row += 1
    for r in range(n_rob):
        for k in range(m):
            if not obs_clear[r, k] < reach_obstacle:
                continue
            a0, a1, cap = obstacle_contact_row(
                xy,
                heading,
                vel,
                r,
                obs_clear[r, k],
                obs_normal[r, k, 0],
                obs_normal[r, k, 1],
                obs_pa[r, k, 0],
                obs_pa[r, k, 1],
                accel,
                margin_obstacle,
                dt,
                lever,
            )
            who[row] = r
            a[row, 0], a[row, 1], b[row] = a0, a1, cap
            row += 1
    for e in range(extra_who.shape[0]):
        if not extra_clear[e] < reach_obstacle:
            continue
        r = extra_who[e]
        a0, a1, cap = obstacle_contact_row(
            xy,
            heading,
            vel,
            r,
            extra_clear[e],
            extra_normal[e, 0],
            extra_normal[e, 1],
            extra_pa[e, 0],
            extra_pa[e, 1],
            accel,
            margin_obstacle,
            dt,
            lever,
        )
        who[row] = r
        a[row, 0], a[row, 1], b[row] = a0, a1, cap
        row += 1
    return who, a, b


@njit(cache=True, error_model="numpy")
def wheel_box(
    prev_left: Array,
    prev_right: Array,
    speed_max: float,
    wheel_speed_max: float,
    accel_max: float,
    wheel_base: float,
    dt: float,
) -> tuple[Array, Array]:
    """The commands each robot's wheels can reach this tick, 6 rows a . (v, omega) <= b:
    ``safety.wheel_box`` (eqs. 7-8: v_L = v - omega D/2, v_R = v + omega D/2).

    prev_left, prev_right (N,) previous wheel commands, m/s; speed_max and
    wheel_speed_max m/s, accel_max m/s^2, wheel_base D m, dt s. Rows: v_L <= , -v_L <= ,
    v_R <= , -v_R <= (:func:`wheel_bounds` with room accel_max dt), v <= speed_max,
    -v <= speed_max. Returns a (N, 6, 2), b (N, 6)."""
    n = prev_left.shape[0]
    half = 0.5 * wheel_base
    room = accel_max * dt
    a = np.empty((n, 6, 2))
    b = np.empty((n, 6))
    for r in range(n):
        a[r, 0, 0], a[r, 0, 1] = 1.0, -half
        a[r, 1, 0], a[r, 1, 1] = -1.0, half
        a[r, 2, 0], a[r, 2, 1] = 1.0, half
        a[r, 3, 0], a[r, 3, 1] = -1.0, -half
        a[r, 4, 0], a[r, 4, 1] = 1.0, 0.0
        a[r, 5, 0], a[r, 5, 1] = -1.0, 0.0
        b[r, 0], b[r, 1] = wheel_bounds(prev_left[r], room, wheel_speed_max)
        b[r, 2], b[r, 3] = wheel_bounds(prev_right[r], room, wheel_speed_max)
        b[r, 4] = speed_max
        b[r, 5] = speed_max
    return a, b


@njit(cache=True, error_model="numpy")
def crowd_rows(
    pair_i: Index,
    pair_j: Index,
    pair_clear: Array,
    group: Index,
    n: int,
    who: Index,
    rows: Array,
    bounds: Array,
    crowd_reach: float,
    crowd_count: int,
    crowd_turn: float,
    crowd_speed: float,
    half_diagonal: float,
    lever: float,
) -> tuple[Index, Array, Array]:
    """Crowd and turning caps appended to the safety rows: ``FleetController._crowd_rows``.

    pair_i, pair_j, pair_clear (K,): the body pairs and their clearances (m; the
    controller's ``bodies``, before corner contacts); group (N,) formation index of each
    of the n robots; who (R,), rows (R, 2), bounds (R,) the rows so far. A robot counts
    the bodies of other formations closer than ``crowd_reach`` (m): with at least
    ``crowd_count`` of them it gets |v| <= crowd_speed and |omega| r <= crowd_speed,
    with fewer but at least one |omega| r <= crowd_turn (m/s), r = half_diagonal + lever
    (m, the corners' distance from the axle centre). The caller applies this only when
    crowd_speed > 0, as the controller does.

    Appended in numpy's order: the one-body robots in increasing index, 2 rows each
    ((0, r), (0, -r)), then the crowded robots, 4 rows each ((1, 0), (-1, 0), (0, r),
    (0, -r)). Returns (who (R',) intp, rows (R', 2), bounds (R',))."""
    count = np.zeros(n, np.intp)
    for k in range(pair_i.shape[0]):
        if pair_clear[k] < crowd_reach and group[pair_i[k]] != group[pair_j[k]]:
            count[pair_i[k]] += 1
            count[pair_j[k]] += 1
    r = half_diagonal + lever
    n_one = 0
    n_crowd = 0
    for q in range(n):
        level = crowd_level(count[q], crowd_count)
        if level == 1:
            n_one += 1
        elif level == 2:
            n_crowd += 1
    n_old = who.shape[0]
    total = n_old + 2 * n_one + 4 * n_crowd
    who_out = np.empty(total, np.intp)
    rows_out = np.empty((total, 2))
    bounds_out = np.empty(total)
    for k in range(n_old):
        who_out[k] = who[k]
        rows_out[k, 0], rows_out[k, 1] = rows[k, 0], rows[k, 1]
        bounds_out[k] = bounds[k]
    row = n_old
    for q in range(n):
        if crowd_level(count[q], crowd_count) == 1:
            for s in range(2):
                who_out[row + s] = q
                rows_out[row + s, 0] = 0.0
                bounds_out[row + s] = crowd_turn
            rows_out[row, 1], rows_out[row + 1, 1] = r, -r
            row += 2
    for q in range(n):
        if crowd_level(count[q], crowd_count) == 2:
            for s in range(4):
                who_out[row + s] = q
                bounds_out[row + s] = crowd_speed
            rows_out[row, 0], rows_out[row, 1] = 1.0, 0.0
            rows_out[row + 1, 0], rows_out[row + 1, 1] = -1.0, 0.0
            rows_out[row + 2, 0], rows_out[row + 2, 1] = 0.0, r
            rows_out[row + 3, 0], rows_out[row + 3, 1] = 0.0, -r
            row += 4
    return who_out, rows_out, bounds_out
