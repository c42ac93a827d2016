"""What the upper computer receives each tick: measured poses and, with sonars, the
obstacles it estimates from the points they report over the last 3 s (pooled over
every robot, grouped into convex hulls; see :mod:`formation_control.sim.sensors`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from formation_control.geometry import Shapes
from formation_control.geometry.arcs import integrate_body
from formation_control.laws.dynamics import body_velocity, wheel_speeds
from formation_control.model.state import FleetState
from formation_control.sim.plant import DiffDrivePlant
from formation_control.sim.sensors import points_to_shapes, sonar_points, sonar_ranges
from formation_control.sim.setup import Setup

Array = NDArray[np.float64]


class Sensing:
    """Per-run sensing state: odometry estimate and the latest sonar readings.

    ``observe`` returns (measured state, obstacles as the controller sees them, sonar
    ranges (N, S) or None); ``after_step`` feeds the encoders the wheel speeds the robots
    actually executed, with the odometry's relative error per wheel.
    """

    def __init__(self, setup: Setup, plant: DiffDrivePlant, dt: float) -> None:
        self.setup = setup
        self.plant = plant
        self.dt = dt
        suite = setup.sensors
        self.ring = suite.sonar if suite.kind == "sonar" else None
        self.every = max(1, round(1.0 / (self.ring.rate_hz * dt))) if self.ring is not None else 1
        self.ranges: Array | None = (
            np.full((setup.n, self.ring.count), self.ring.max_range) if self.ring else None
        )
        self.seen: Shapes = setup.obstacles
        # the upper computer pools the points of the last ``memory`` seconds
        self.memory = 3.0
        self.recent: list[Array] = []
        self.odometry = suite.odometry
        self.odo_xy = setup.initial.xy.copy()
        self.odo_theta = setup.initial.theta.copy()

    def observe(
        self, k: int, state: FleetState, rng: np.random.Generator
    ) -> tuple[FleetState, Shapes, Array | None]:
        measured = self.plant.measure(state, rng)
        if self.odometry is not None:  # encoders replace the absolute pose measurement
            measured = FleetState(
                self.odo_xy.copy(), self.odo_theta.copy(), measured.v, measured.omega
            )
        if self.ring is not None and k % self.every == 0:
            self.ranges = sonar_ranges(state.xy, state.theta, self.setup.obstacles, self.ring, rng)
            pts = sonar_points(measured.xy, measured.theta, self.ranges, self.ring)
            self.recent.append(pts.vertices[:, 0, :])
            keep = max(1, round(self.memory / (self.every * self.dt)))
            self.recent = self.recent[-keep:]
            self.seen = points_to_shapes(np.concatenate(self.recent))
        return measured, self.seen, self.ranges

    def after_step(self, state: FleetState, rng: np.random.Generator) -> None:
        if self.odometry is None:
            return
        rb = self.setup.robot
        left, right = wheel_speeds(state.v, state.omega, rb.wheel_base)
        drift = self.odometry.drift
        left = left * (1.0 + drift * rng.standard_normal(left.shape))
        right = right * (1.0 + drift * rng.standard_normal(right.shape))
        v, w = body_velocity(left, right, rb.wheel_base)
        self.odo_xy, self.odo_theta = integrate_body(
            self.odo_xy, self.odo_theta, v, w, self.dt, rb.axle_offset
        )
