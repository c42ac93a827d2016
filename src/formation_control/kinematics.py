"""Exact kinematics of a differential-drive robot over one tick (arcs, not Euler).

Used by the simulated plant, the odometry and the controller's pose estimator.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def integrate_unicycle(
    xy: Array, theta: Array, v: Array, omega: Array, dt: float
) -> tuple[Array, Array]:
    """Exact pose after dt with constant v (m/s) and omega (rad/s): arcs, not Euler.

    x' = x + v/omega (sin(theta + omega dt) - sin theta),
    y' = y - v/omega (cos(theta + omega dt) - cos theta); straight where |omega| < 1e-9.
    Shapes (N, 2), (N,), (N,), (N,). Returns (xy', theta').
    """
    th1 = theta + omega * dt
    straight = np.abs(omega) < 1e-9
    w = np.where(straight, 1.0, omega)
    dx = np.where(straight, v * dt * np.cos(theta), v / w * (np.sin(th1) - np.sin(theta)))
    dy = np.where(straight, v * dt * np.sin(theta), -v / w * (np.cos(th1) - np.cos(theta)))
    return xy + np.stack([dx, dy], axis=1), np.asarray(np.arctan2(np.sin(th1), np.cos(th1)))


def integrate_body(
    xy: Array, theta: Array, v: Array, omega: Array, dt: float, axle_offset: float
) -> tuple[Array, Array]:
    """Exact motion of the body centre, which sits ``axle_offset`` (m) ahead of the axle
    centre: the axle centre follows :func:`integrate_unicycle` and the body centre rides
    rigidly with it. xy (N, 2) body centres; returns the new (xy, theta)."""
    h0 = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    axle, th1 = integrate_unicycle(xy - axle_offset * h0, theta, v, omega, dt)
    h1 = np.stack([np.cos(th1), np.sin(th1)], axis=1)
    return axle + axle_offset * h1, th1
