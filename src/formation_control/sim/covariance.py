"""The covariance of the pose the controller sees, from the noise and sensor models.

With an absolute pose measurement (the noise model's ``position_sigma`` per axis and
``heading_sigma``, independent draws every tick) the covariance of (x, y, yaw) is the
constant ``diag(position_sigma^2, position_sigma^2, heading_sigma^2)``.

With odometry (dead reckoning from wheel encoders whose every reading has the relative
error ``drift``, :class:`formation_control.sim.sensing.Sensing`) the error accumulates: the
covariance starts at zero at the known start pose and is propagated tick by tick through
the linearised motion, ``P' = F P F^T + G Q G^T``, with ``F`` and ``G`` the Jacobians of
:func:`formation_control.geometry.arcs.integrate_body` with respect to the pose and to
(v, omega) (central differences), and ``Q`` the covariance of the (v, omega) the encoders
report: with wheel speeds l, r and wheel base D, var(v) = drift^2 (l^2 + r^2) / 4,
var(omega) = drift^2 (l^2 + r^2) / D^2, cov(v, omega) = drift^2 (r^2 - l^2) / (2 D).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from formation_control.geometry.arcs import integrate_body
from formation_control.laws.dynamics import wheel_speeds
from formation_control.sim.setup import Setup

__all__ = ["pose_covariance"]

Array = NDArray[np.float64]

_EPS = 1e-6


def pose_covariance(
    setup: Setup, xy: Array, theta: Array, v: Array, omega: Array, dt: float
) -> Array:
    """(T+1, N, 3, 3) covariance of the measured (x, y, yaw) at every sample, m^2, m rad,
    rad^2.

    ``xy`` (T+1, N, 2) and ``theta`` (T+1, N) are the measured poses (the linearisation
    points of odometry), ``v`` and ``omega`` (T+1, N) the executed body velocities (sample
    k + 1 holds the velocity over the step from k to k + 1), ``dt`` the tick, s.
    """
    nt, n = np.shape(theta)
    odo = setup.sensors.odometry
    if odo is None:
        nz = setup.noise
        diag = np.array([nz.position_sigma**2, nz.position_sigma**2, nz.heading_sigma**2])
        return np.broadcast_to(np.diag(diag), (nt, n, 3, 3)).copy()
    rb = setup.robot
    out = np.zeros((nt, n, 3, 3))
    d2 = odo.drift**2
    for k in range(nt - 1):  # a loop over time; every robot at once
        f, g = _jacobians(xy[k], theta[k], v[k + 1], omega[k + 1], dt, rb.axle_offset)
        left, right = wheel_speeds(v[k + 1], omega[k + 1], rb.wheel_base)
        q = np.empty((n, 2, 2))
        q[:, 0, 0] = d2 * (left**2 + right**2) / 4.0
        q[:, 1, 1] = d2 * (left**2 + right**2) / rb.wheel_base**2
        q[:, 0, 1] = q[:, 1, 0] = d2 * (right**2 - left**2) / (2.0 * rb.wheel_base)
        p = out[k]
        out[k + 1] = f @ p @ f.transpose(0, 2, 1) + g @ q @ g.transpose(0, 2, 1)
    return out


def _jacobians(
    xy: Array, theta: Array, v: Array, omega: Array, dt: float, axle_offset: float
) -> tuple[Array, Array]:
    """(N, 3, 3) d(x, y, yaw)'/d(x, y, yaw) and (N, 3, 2) d(x, y, yaw)'/d(v, omega) of
    one step of :func:`integrate_body`, by central differences."""
    n = theta.shape[0]
    base = np.concatenate([xy, theta[:, None], v[:, None], omega[:, None]], axis=1)  # (N, 5)
    jac = np.empty((n, 3, 5))
    for j in range(5):
        step = np.zeros(5)
        step[j] = _EPS
        hi, lo = _move(base + step, dt, axle_offset), _move(base - step, dt, axle_offset)
        jac[:, :, j] = (hi - lo) / (2 * _EPS)
    return jac[:, :, :3], jac[:, :, 3:]


def _move(s: Array, dt: float, axle_offset: float) -> Array:
    xy, th = integrate_body(s[:, :2], s[:, 2], s[:, 3], s[:, 4], dt, axle_offset)
    return np.concatenate([xy, th[:, None]], axis=1)
