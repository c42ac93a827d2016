"""The robot: footprint and the limits its lower computer enforces."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from formation_control.model.declare import (
    MAX_ROBOT_ACCEL,
    MAX_ROBOT_SPEED,
    MAX_SIZE,
    MIN_LIMIT,
    MIN_SIZE,
    check_bounds,
    param,
)


@dataclass(frozen=True)
class RobotParams:
    """Physical robot: footprint and the limits the lower computer enforces."""

    length: float = param(0.30, "m", "footprint length along the heading", ge=0, le=MAX_SIZE)
    width: float = param(0.30, "m", "footprint width across the heading", ge=0, le=MAX_SIZE)
    radius: float = param(
        0.0,
        "m",
        "footprint rounding: a circle robot has length = width = 0 and this radius",
        ge=0,
        le=MAX_SIZE,
    )
    wheel_base: float = param(
        0.25, "m", "distance D between the two wheels (eq. 8)", ge=MIN_SIZE, le=MAX_SIZE
    )
    axle_offset: float = param(
        0.10, "m", "the wheel axle's centre lies this far behind the body centre", ge=0, le=MAX_SIZE
    )
    speed_max: float = param(
        0.5, "m/s", "body linear speed limit (paper: 0.5 m/s)", ge=MIN_LIMIT, le=MAX_ROBOT_SPEED
    )
    accel_max: float = param(
        1.5,
        "m/s^2",
        "acceleration limit of each wheel (paper: 1.5 m/s^2)",
        ge=MIN_LIMIT,
        le=MAX_ROBOT_ACCEL,
    )
    wheel_speed_max: float = param(
        0.6, "m/s", "speed limit of each wheel", ge=MIN_LIMIT, le=MAX_ROBOT_SPEED
    )

    def __post_init__(self) -> None:
        check_bounds(self)
        if self.radius == 0 and (self.length == 0 or self.width == 0):
            raise ValueError("RobotParams: a footprint needs length and width > 0, or a radius > 0")

    @classmethod
    def circle(cls, radius: float, **kw: Any) -> RobotParams:
        """A round robot of the given radius, m."""
        return cls(length=0.0, width=0.0, radius=radius, **kw)

    @property
    def half_diagonal(self) -> float:
        """Radius of the circle enclosing the footprint, m."""
        return 0.5 * math.hypot(self.length, self.width) + self.radius

    @property
    def half_width(self) -> float:
        """Half the footprint's extent across the heading, m."""
        return 0.5 * self.width + self.radius

    @property
    def omega_max(self) -> float:
        """Turn rate with the wheels at +-wheel_speed_max, rad/s."""
        return 2.0 * self.wheel_speed_max / self.wheel_base
