"""The controller's pose estimator (default controller), compiled.

Mirrors ``numpy_ref.estimate.blend_pose``: odometry over one tick from the
previous estimate (exact arcs, :func:`formation_control.geometry.arcs.arc_motion`),
blended with the measurement by a constant gain; a measurement farther than RESET from
the prediction resets the estimate to it. Lengths in m, angles in rad, speeds in m/s
and rad/s, times in s.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.geometry.arcs import arc_motion, wrap_angle

Array = NDArray[np.float64]

RESET = 0.20
"""m: a measurement farther than this from the prediction resets the estimate to it
(``estimate.RESET``)."""


@njit(cache=True, error_model="numpy", inline="always")
def blend_one(
    ex: float,
    ey: float,
    eth: float,
    mx: float,
    my: float,
    mth: float,
    v: float,
    omega: float,
    dt: float,
    axle_offset: float,
    gain: float,
) -> tuple[float, float, float]:
    """New pose estimate of one robot (default's estimator rule).

    prediction = the previous estimate (ex, ey, eth) moved along the exact arc
    (:func:`formation_control.geometry.arcs.arc_motion`) by the last tick's encoder speeds
    v (m/s), omega (rad/s) over dt (s); estimate = prediction + g (measurement
    (mx, my, mth) - prediction), heading difference wrapped,
    g = ``gain`` or 1 where the measurement lies farther than RESET (m) from the
    prediction. Returns (x, y, theta wrapped to (-pi, pi]).
    """
    px, py, pth, _, _ = arc_motion(
        ex, ey, math.cos(eth), math.sin(eth), eth, v, omega, dt, axle_offset
    )
    dx = mx - px
    dy = my - py
    dth = wrap_angle(mth - pth)
    g = 1.0 if math.sqrt(dx * dx + dy * dy) > RESET else gain
    return px + g * dx, py + g * dy, wrap_angle(pth + g * dth)


@njit(cache=True, error_model="numpy")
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
    """New pose estimates (default's estimator rule): (xy (N, 2) m, theta (N,) rad).

    Mirrors ``numpy_ref.estimate.blend_pose`` (:func:`blend_one` per
    robot). est_xy (N, 2), est_theta (N,) the previous estimate; meas_xy (N, 2),
    meas_theta (N,) the measurement; v (N,) m/s, omega (N,) rad/s the last tick's
    encoder speeds; dt s; axle_offset m; gain in [0, 1] (1 returns the measurement, up
    to round-off). The first tick (no estimate yet) and gain >= 1 are the caller's:
    numpy's controller takes the measurement then.
    """
    n = est_xy.shape[0]
    xy = np.empty((n, 2))
    th = np.empty(n)
    for r in range(n):
        xy[r, 0], xy[r, 1], th[r] = blend_one(
            est_xy[r, 0],
            est_xy[r, 1],
            est_theta[r],
            meas_xy[r, 0],
            meas_xy[r, 1],
            meas_theta[r],
            v[r],
            omega[r],
            dt,
            axle_offset,
            gain,
        )
    return xy, th
