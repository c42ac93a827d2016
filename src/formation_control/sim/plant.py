"""Simulated differential-drive robots: exact kinematics over each tick, the
hardware's wheel limits, execution noise and the measurements they report."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from formation_control.dynamics import body_velocity
from formation_control.kinematics import integrate_body, integrate_unicycle
from formation_control.params import RobotParams
from formation_control.sim.noise import NoiseModel
from formation_control.state import FleetState

Array = NDArray[np.float64]

__all__ = ["DiffDrivePlant", "integrate_body", "integrate_unicycle"]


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
        the clipped commands (the drivers' new 'previous' command)."""
        r = self.robot
        room = r.accel_max * dt
        left = np.clip(
            np.clip(left_cmd, prev_left - room, prev_left + room),
            -r.wheel_speed_max,
            r.wheel_speed_max,
        )
        right = np.clip(
            np.clip(right_cmd, prev_right - room, prev_right + room),
            -r.wheel_speed_max,
            r.wheel_speed_max,
        )
        el, er = left, right
        if self.noise.wheel_sigma > 0:
            el = left * (1.0 + self.noise.wheel_sigma * rng.standard_normal(left.shape))
            er = right * (1.0 + self.noise.wheel_sigma * rng.standard_normal(right.shape))
        v, w = body_velocity(el, er, r.wheel_base)
        xy, theta = integrate_body(state.xy, state.theta, v, w, dt, r.axle_offset)
        return FleetState(xy, theta, v, w), left, right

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
