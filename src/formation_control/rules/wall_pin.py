"""The wall-pin escape (default controller), compiled.

A robot stopped beside a wall inside the safety filter's obstacle reserve, turned a few
degrees towards it, cannot drive on (the nose closes on the wall) nor turn (a rear
corner swings into it): inside the reserve the filter lets no point of the body
approach an obstacle, so only moving along its heading away from the wall is free, and
no force asks for that. The rule: a robot *pinned by an obstacle* — stuck (eq. 9), its
last command still (the knot rule's :func:`~formation_control.rules.knot.is_pinned`),
no back-off running and an obstacle closer than the reserve plus ``reach`` — escapes
when it draws a fresh eq. 9 disturbance:

1. for ``back`` seconds it drives straight along its heading the way that leaves its
   nearest obstacle (reverse when the nose points at it) at ``speed``;
2. then for ``turn`` seconds it turns in place, nose away from that obstacle, at
   ``turn_rate`` until its heading points ``angle`` away from the obstacle's face;
3. then it tries again under the ordinary forces (the filter now lets it drive on: its
   nose points away from the wall).

While it escapes, the filter keeps only ``floor`` of clearance in reserve from
obstacles for that robot (:func:`filter_clearance`), so the turn may swing a corner a
few millimetres closer. Lengths in m, times in s, speeds in m/s and rad/s, angles in
rad; normals are unit vectors from the obstacle towards the robot.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.rules.knot import is_pinned, time_left

Array = NDArray[np.float64]
Bool = NDArray[np.bool_]
Index = NDArray[np.intp]


@njit(cache=True, error_model="numpy", inline="always")
def escape_command(
    left: float,
    turn: float,
    hx: float,
    hy: float,
    nx: float,
    ny: float,
    speed: float,
    turn_rate: float,
    angle: float,
) -> tuple[float, float]:
    """Command (v m/s, omega rad/s) of one robot with ``left`` s of its escape to run.

    Unit heading (hx, hy), unit normal (nx, ny) from the nearest obstacle towards the
    robot. While left > ``turn`` s, the back-off: (d speed, 0) with d = +1 when
    h . n >= 0 (the nose points away from the obstacle) else -1. Then the turn:
    (0, s turn_rate) with s the sign of (J h) . n (J = +90 degrees, +1 when 0: the nose
    turns away from the obstacle) while h . n < sin(angle), else (0, 0)."""
    away = hx * nx + hy * ny
    if left > turn:
        return (speed if away >= 0.0 else -speed), 0.0
    if away >= math.sin(angle):
        return 0.0, 0.0
    side = 1.0 if -hy * nx + hx * ny >= 0.0 else -1.0
    return 0.0, side * turn_rate


@njit(cache=True, error_model="numpy")
def escape_time(
    stuck: Bool,
    draw: Bool,
    v_prev: Array,
    omega_prev: Array,
    knot_left: Array,
    escape_prev: Array,
    clearance: Array,
    heading: Array,
    normal: Array,
    dt: float,
    reserve: float,
    reach: float,
    back: float,
    turn: float,
    pinned_speed: float,
    pinned_turn: float,
    into: float,
) -> Array:
    """Seconds each robot has left of its wall-pin escape (default), (N,) s.

    stuck, draw (N,) bool: eq. 9 deadlock and fresh disturbance draw of this tick;
    v_prev (N,) m/s, omega_prev (N,) rad/s the last commands; knot_left (N,) s the knot
    back-off of this tick; escape_prev (N,) s the previous timers; clearance (N, K) m the
    body clearances to the K obstacles; heading (N, 2) unit headings; normal (N, K, 2)
    unit normals from each obstacle towards the robot; dt s; reserve m
    (``safety.obstacle_reserve``), reach m (``pin.reach``); back, turn s (``pin.back``,
    ``pin.turn``); pinned_speed m/s, pinned_turn rad/s (``knot.pinned_speed``,
    ``knot.pinned_turn``); into rad (``pin.heading``).

    left = :func:`~formation_control.rules.knot.time_left` of the previous timer; a robot
    that draws, is pinned (:func:`~formation_control.rules.knot.is_pinned`, with the
    larger of its knot and escape time left: neither may run), has an obstacle closer
    than reserve + reach and its nose turned into that nearest obstacle's face by at
    most ``into`` (-sin(into) <= h . n <= 0) gets back + turn; every other robot
    ``left``.
    """
    n = stuck.shape[0]
    out = np.empty(n)
    for r in range(n):
        left = time_left(escape_prev[r], dt)
        out[r] = left
        if not draw[r] or clearance.shape[1] == 0:
            continue
        running = max(left, knot_left[r])
        if not is_pinned(stuck[r], v_prev[r], omega_prev[r], running, pinned_speed, pinned_turn):
            continue
        k = np.argmin(clearance[r])
        if not clearance[r, k] < reserve + reach:
            continue
        face = heading[r, 0] * normal[r, k, 0] + heading[r, 1] * normal[r, k, 1]
        if -math.sin(into) <= face <= 0.0:
            out[r] = back + turn
    return out


@njit(cache=True, error_model="numpy")
def filter_clearance(
    clearance: Array,
    extra_who: Index,
    extra_clear: Array,
    escape_left: Array,
    reserve: float,
    floor: float,
) -> tuple[Array, Array]:
    """The obstacle clearances the safety filter sees (default's wall-pin rule), m.

    clearance (N, K) robot-obstacle clearances, extra_who (E,) and extra_clear (E,) the
    obstacle corner contacts, escape_left (N,) s. A robot escaping (escape_left > 0)
    has its clearances raised by reserve - floor (> 0, else unchanged), so a filter
    keeping ``reserve`` m keeps ``floor`` m for it. Returns new arrays (clearance,
    extra_clear); copies of the input when nobody escapes."""
    shift = reserve - floor
    out = clearance.copy()
    extra = extra_clear.copy()
    if not shift > 0.0:
        return out, extra
    for r in range(clearance.shape[0]):
        if escape_left[r] > 0.0:
            for k in range(clearance.shape[1]):
                out[r, k] += shift
    for e in range(extra_who.shape[0]):
        if escape_left[extra_who[e]] > 0.0:
            extra[e] += shift
    return out, extra
