"""The simulated robots of :class:`formation_control.sim.plant.DiffDrivePlant` without
noise, compiled: wheel drivers' limits, eqs. 7-8 and the exact arc motion of the body
centre, per robot in one call (the same formulas, equal to round-off)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.params import RobotParams
from formation_control.state import FleetState

Array = NDArray[np.float64]


@njit(cache=True, error_model="numpy")
def arc_motion(
    x: float,
    y: float,
    c0: float,
    s0: float,
    theta: float,
    v: float,
    w: float,
    dt: float,
    axle_offset: float,
) -> tuple[float, float, float, float, float]:
    """Exact motion over dt of a body centre ``axle_offset`` (m) ahead of an axle moving
    with constant (v, w): the axle follows an arc (straight where |w| < 1e-9)
    (:func:`formation_control.sim.plant.integrate_body`). (c0, s0) = (cos, sin) theta.
    Returns (x', y', theta', cos, sin) with cos, sin those of theta + w dt (equal to
    the cosine and sine of theta' wherever theta' == theta + w dt)."""
    ax, ay = x - axle_offset * c0, y - axle_offset * s0
    th1 = theta + w * dt
    c1, s1 = math.cos(th1), math.sin(th1)
    if abs(w) < 1e-9:
        dx, dy = v * dt * c0, v * dt * s0
    else:
        dx = v / w * (s1 - s0)
        dy = -v / w * (c1 - c0)
    # the new heading wrapped to (-pi, pi] (numpy's arctan2(sin, cos) of it, to an ulp,
    # without the cost of an arctan2); its cosine and sine are c1, s1
    return ax + dx + axle_offset * c1, ay + dy + axle_offset * s1, wrap_angle(th1), c1, s1


@njit(cache=True, error_model="numpy")
def wrap_angle(a: float) -> float:
    """a (rad) wrapped to (-pi, pi]; non-finite values pass through."""
    if not np.isfinite(a):
        return a
    two_pi = 2.0 * math.pi
    if a > math.pi or a <= -math.pi:
        a = a - two_pi * math.floor((a + math.pi) / two_pi)
        if a <= -math.pi:
            a += two_pi
        elif a > math.pi:
            a -= two_pi
    return a


@njit(cache=True, error_model="numpy")
def drive(
    left_cmd: float,
    right_cmd: float,
    prev_left: float,
    prev_right: float,
    room: float,
    wheel_max: float,
    wheel_base: float,
) -> tuple[float, float, float, float]:
    """The motor drivers of one robot: each wheel within ``room`` (m/s) of its previous
    executed speed and within +-wheel_max, then eqs. 7-8. Returns (left, right, v, w)."""
    left = min(max(min(max(left_cmd, prev_left - room), prev_left + room), -wheel_max), wheel_max)
    right = min(
        max(min(max(right_cmd, prev_right - room), prev_right + room), -wheel_max), wheel_max
    )
    return left, right, 0.5 * (left + right), (right - left) / wheel_base


@njit(cache=True, error_model="numpy")
def _plant(
    xy: Array,
    theta: Array,
    left_cmd: Array,
    right_cmd: Array,
    prev_left: Array,
    prev_right: Array,
    dt: float,
    accel_max: float,
    wheel_max: float,
    wheel_base: float,
    axle_offset: float,
) -> tuple[Array, Array, Array, Array, Array, Array]:
    n = xy.shape[0]
    out_xy = np.empty((n, 2))
    out_th = np.empty(n)
    out_v = np.empty(n)
    out_w = np.empty(n)
    out_l = np.empty(n)
    out_r = np.empty(n)
    room = accel_max * dt
    for i in range(n):
        left, right, v, w = drive(
            left_cmd[i], right_cmd[i], prev_left[i], prev_right[i], room, wheel_max, wheel_base
        )
        th = theta[i]
        c0, s0 = math.cos(th), math.sin(th)
        x1, y1, th1, _, _ = arc_motion(xy[i, 0], xy[i, 1], c0, s0, th, v, w, dt, axle_offset)
        out_xy[i, 0], out_xy[i, 1], out_th[i] = x1, y1, th1
        out_v[i], out_w[i], out_l[i], out_r[i] = v, w, left, right
    return out_xy, out_th, out_v, out_w, out_l, out_r


def plant_step(
    robot: RobotParams,
    state: FleetState,
    left_cmd: Array,
    right_cmd: Array,
    prev_left: Array,
    prev_right: Array,
    dt: float,
) -> tuple[FleetState, Array, Array]:
    """:meth:`DiffDrivePlant.step` with the ideal noise model: the new true state and the
    drivers' clipped commands (N,) each."""
    c = np.ascontiguousarray
    xy, th, v, w, left, right = _plant(
        c(state.xy),
        c(state.theta),
        c(left_cmd),
        c(right_cmd),
        c(prev_left),
        c(prev_right),
        float(dt),
        robot.accel_max,
        robot.wheel_speed_max,
        robot.wheel_base,
        robot.axle_offset,
    )
    return FleetState(xy, th, v, w), left, right
