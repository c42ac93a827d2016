"""Simulated differential-drive robots: exact kinematics over each tick, the
hardware's wheel limits, execution noise and the measurements they report.

The motion is compiled (the one implementation of the arc motion,
:mod:`formation_control.geometry.arcs`); the noise is drawn here, from the caller's Generator,
in a fixed order."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.geometry.arcs import arc_motion, integrate_body, integrate_unicycle
from formation_control.laws.dynamics import body_velocity_robot
from formation_control.model import RobotParams
from formation_control.model.state import FleetState
from formation_control.sim.noise import NoiseModel

Array = NDArray[np.float64]

__all__ = [
    "DiffDrivePlant",
    "drive",
    "integrate_body",
    "integrate_unicycle",
    "plant_step",
    "step_plant",
]

_NO_NOISE = np.zeros(0)


@njit(cache=True, error_model="numpy", inline="always")
def wheel_limit(cmd: float, prev: float, room: float, wheel_max: float) -> float:
    """One motor driver: the commanded wheel speed ``cmd`` (m/s) clipped to within
    ``room`` (m/s, accel_max dt) of the previous executed ``prev``, then to +-wheel_max:
    clip(clip(cmd, prev - room, prev + room), -wheel_max, wheel_max)."""
    return min(max(min(max(cmd, prev - room), prev + room), -wheel_max), wheel_max)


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
    """The motor drivers of one robot: each wheel through :func:`wheel_limit`, then
    eqs. 7-8 (:func:`formation_control.laws.dynamics.body_velocity_robot`). Returns
    (left, right, v, w)."""
    left = wheel_limit(left_cmd, prev_left, room, wheel_max)
    right = wheel_limit(right_cmd, prev_right, room, wheel_max)
    v, w = body_velocity_robot(left, right, wheel_base)
    return left, right, v, w


@njit(cache=True, error_model="numpy")
def step_plant(
    xy: Array,
    theta: Array,
    left_cmd: Array,
    right_cmd: Array,
    prev_left: Array,
    prev_right: Array,
    noise_left: Array,
    noise_right: Array,
    wheel_sigma: float,
    dt: float,
    accel_max: float,
    wheel_max: float,
    wheel_base: float,
    axle_offset: float,
    out_xy: Array,
    out_th: Array,
    out_v: Array,
    out_w: Array,
    out_l: Array,
    out_r: Array,
) -> None:
    """One tick of N simulated robots (:meth:`DiffDrivePlant.step`).

    xy (N, 2) m body centres, theta (N,) rad; wheel commands and the drivers' previous
    executed commands (N,) m/s each. Each wheel goes through :func:`wheel_limit`
    (room accel_max dt); the executed speed is the clipped one times
    (1 + wheel_sigma z) with z the standard normal draws ``noise_left`` /
    ``noise_right`` (N,) — empty arrays (0,): no noise; then eqs. 7-8 and
    :func:`formation_control.geometry.arcs.arc_motion` over dt (s).
    Writes the new xy (N, 2) and theta (N,), the executed v (N,) m/s and omega (N,)
    rad/s, and the clipped commands left, right (N,) (before the noise) into the out_
    arrays (allocated by the caller: cheaper than returning new arrays to Python).
    """
    n = xy.shape[0]
    for a in (theta, left_cmd, right_cmd, prev_left, prev_right):
        if a.shape[0] != n:
            raise ValueError("plant: state and wheel arrays differ in N")
    noisy = noise_left.shape[0] > 0
    if noisy and (noise_left.shape[0] != n or noise_right.shape[0] != n):
        raise ValueError("plant: noise draws differ in N")
    room = accel_max * dt
    for i in range(n):
        left = wheel_limit(left_cmd[i], prev_left[i], room, wheel_max)
        right = wheel_limit(right_cmd[i], prev_right[i], room, wheel_max)
        el, er = left, right
        if noisy:
            el = left * (1.0 + wheel_sigma * noise_left[i])
            er = right * (1.0 + wheel_sigma * noise_right[i])
        v, w = body_velocity_robot(el, er, wheel_base)
        th = theta[i]
        x1, y1, th1, _, _ = arc_motion(
            xy[i, 0], xy[i, 1], math.cos(th), math.sin(th), th, v, w, dt, axle_offset
        )
        out_xy[i, 0], out_xy[i, 1], out_th[i] = x1, y1, th1
        out_v[i], out_w[i], out_l[i], out_r[i] = v, w, left, right


def _f64(a: Array) -> Array:
    """a as a C-contiguous float64 array (itself when it already is one)."""
    if isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous:
        return a
    return np.ascontiguousarray(a, dtype=np.float64)


def plant_step(
    robot: RobotParams,
    state: FleetState,
    left_cmd: Array,
    right_cmd: Array,
    prev_left: Array,
    prev_right: Array,
    dt: float,
    noise_left: Array = _NO_NOISE,
    noise_right: Array = _NO_NOISE,
    wheel_sigma: float = 0.0,
) -> tuple[FleetState, Array, Array]:
    """:func:`step_plant` on a FleetState: the new true state and the drivers' clipped
    commands (N,) each. Without noise draws (the default) it is the ideal plant."""
    n = state.xy.shape[0]
    xy, th, v, w = np.empty((n, 2)), np.empty(n), np.empty(n), np.empty(n)
    left, right = np.empty(n), np.empty(n)
    step_plant(
        _f64(state.xy),
        _f64(state.theta),
        _f64(left_cmd),
        _f64(right_cmd),
        _f64(prev_left),
        _f64(prev_right),
        noise_left,
        noise_right,
        wheel_sigma,
        float(dt),
        robot.accel_max,
        robot.wheel_speed_max,
        robot.wheel_base,
        robot.axle_offset,
        xy,
        th,
        v,
        w,
        left,
        right,
    )
    return FleetState(xy, th, v, w), left, right


@dataclass(frozen=True)
class DiffDrivePlant:
    """N simulated robots (state xy = body centres, ``axle_offset`` ahead of the axles).
    The motor drivers clip each wheel to +-wheel_speed_max and to
    an acceleration of accel_max from the previous executed command; the executed speed
    then carries the noise model's multiplicative error."""

    robot: RobotParams
    noise: NoiseModel

    def step(
        self,
        state: FleetState,
        left_cmd: Array,
        right_cmd: Array,
        prev_left: Array,
        prev_right: Array,
        dt: float,
        rng: np.random.Generator,
    ) -> tuple[FleetState, Array, Array]:
        """Advance by dt executing wheel commands (N,) each; returns the new true state and
        the clipped commands (the drivers' new 'previous' command). With noise, draws N
        standard normals for the left wheels, then N for the right ones."""
        sigma = self.noise.wheel_sigma
        if sigma > 0:
            n = state.xy.shape[0]
            nl: Array = rng.standard_normal((n,))
            nr: Array = rng.standard_normal((n,))
            return plant_step(
                self.robot, state, left_cmd, right_cmd, prev_left, prev_right, dt, nl, nr, sigma
            )
        return plant_step(self.robot, state, left_cmd, right_cmd, prev_left, prev_right, dt)

    def measure(self, state: FleetState, rng: np.random.Generator) -> FleetState:
        """What the robots report: noisy pose (ultrasonic/encoder localisation) and the
        encoder-measured v, omega of the last tick."""
        nz = self.noise
        xy, theta = state.xy, state.theta
        if nz.position_sigma > 0:
            xy = xy + nz.position_sigma * rng.standard_normal(xy.shape)
        if nz.heading_sigma > 0:
            theta = theta + nz.heading_sigma * rng.standard_normal(theta.shape)
        return FleetState(xy, theta, state.v.copy(), state.omega.copy())
