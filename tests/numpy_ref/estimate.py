"""Pose estimation in the controller: odometry prediction blended with the measurement.

The robots report a noisy absolute pose every tick (10 mm per axis on the platform
model) and the encoder speeds of the last tick. Dead reckoning from the previous
estimate with those speeds is nearly exact over one tick; blending it with the
measurement by a constant gain (a steady-state Kalman filter for a random-walk-free
model) keeps the estimate unbiased and divides the noise by sqrt(gain / (2 - gain)):
gain 0.1 (the default) leaves 23 % of it. The safety filter's margins are a few centimetres, so this
is what makes them hold under the platform noise.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from formation_control.geometry.arcs import integrate_body

Array = NDArray[np.float64]

RESET = 0.20
"""A measurement farther than this (m) from the prediction resets the estimate to it
(a robot moved by hand, a relocalisation)."""


def blend_pose(
    est_xy: Array,
    est_theta: Array,
    meas_xy: Array,
    meas_theta: Array,
    v: Array,
    omega: Array,
    dt: float,
    axle_offset: float,
    gain: float,
) -> tuple[Array, Array]:
    """New pose estimate (N, 2) m, (N,) rad.

    prediction = the previous estimate moved by the last tick's encoder speeds v (m/s),
    omega (rad/s) over dt (s), exactly (body centre ``axle_offset`` m ahead of the axle);
    estimate = prediction + gain (measurement - prediction), heading difference wrapped
    to (-pi, pi]. gain 1 returns the measurement.
    """
    pred_xy, pred_th = integrate_body(est_xy, est_theta, v, omega, dt, axle_offset)
    d_xy = meas_xy - pred_xy
    d_th = np.arctan2(np.sin(meas_theta - pred_th), np.cos(meas_theta - pred_th))
    far = np.linalg.norm(d_xy, axis=1) > RESET
    g = np.where(far, 1.0, gain)
    xy = pred_xy + g[:, None] * d_xy
    th = pred_th + g * d_th
    return xy, np.asarray(np.arctan2(np.sin(th), np.cos(th)))
