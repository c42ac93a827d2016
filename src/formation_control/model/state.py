"""Fleet state as a struct of arrays (robots on the leading axis)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class FleetState:
    """State of N differential-drive robots.

    Attributes
    ----------
    xy : (N, 2) centre of each robot (the midpoint of its wheel axle), m.
    theta : (N,) heading, rad, counter-clockwise from +x.
    v : (N,) linear speed along the heading, m/s.
    omega : (N,) turn rate, rad/s.
    """

    xy: Array
    theta: Array
    v: Array
    omega: Array

    @property
    def n(self) -> int:
        return int(self.xy.shape[0])

    @property
    def heading(self) -> Array:
        """(N, 2) unit heading vectors."""
        return np.stack([np.cos(self.theta), np.sin(self.theta)], axis=1)

    @property
    def velocity(self) -> Array:
        """(N, 2) world-frame velocity of the robot centres, m/s."""
        return self.v[:, None] * self.heading

    @staticmethod
    def at_rest(xy: Array, theta: Array) -> FleetState:
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        theta = np.asarray(theta, dtype=float).reshape(-1)
        n = xy.shape[0]
        return FleetState(xy.copy(), theta.copy(), np.zeros(n), np.zeros(n))


@dataclass(frozen=True)
class SlotTargets:
    """Where each robot's virtual robot (formation slot) is at one instant.

    Attributes
    ----------
    xy : (N, 2) slot positions, m.
    vel : (N, 2) slot velocities, m/s.
    acc : (N, 2) slot accelerations, m/s^2.
    heading : (N,) heading of the formation (its leader) at each slot, rad.
    rate : (N,) turn rate of that heading, rad/s.
    """

    xy: Array
    vel: Array
    acc: Array
    heading: Array
    rate: Array


@dataclass(frozen=True)
class WheelCommand:
    """Left and right wheel speeds (eqs. 7-8), m/s, shape (N,) each, plus v and omega."""

    left: Array
    right: Array
    v: Array
    omega: Array
