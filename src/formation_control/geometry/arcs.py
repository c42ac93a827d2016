"""Exact kinematics of a differential-drive robot over one tick (arcs, not Euler),
compiled: the one implementation of the arc motion.

Used by the simulated plant (:mod:`formation_control.sim.plant`), the odometry, the
controller's pose estimator (:mod:`formation_control.rules.estimator`) and the compiled
simulation loop (:mod:`formation_control.sim.batch`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]

STRAIGHT = 1e-9
"""rad/s: below this |omega| a tick is a straight line."""


@njit(cache=True, error_model="numpy", inline="always")
def wrap_angle(a: float) -> float:
    """a (rad) wrapped as arctan2(sin a, cos a): to [-pi, pi] (-pi only where sin a
    rounds to a negative zero or less at a = -pi, as numpy's arctan2 does)."""
    return math.atan2(math.sin(a), math.cos(a))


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
    """Exact motion over dt (s) of one body centre (x, y) (m), ``axle_offset`` (m) ahead
    of an axle moving with constant v (m/s), w (rad/s); (c0, s0) = (cos, sin) theta.

    The axle a = (x, y) - axle_offset (c0, s0) follows the arc
    a' = a + v/w (sin(theta + w dt) - sin theta, -(cos(theta + w dt) - cos theta)),
    straight (a + v dt (c0, s0)) where |w| < STRAIGHT; the new heading theta' is
    theta + w dt wrapped (:func:`wrap_angle`) and the body rides rigidly with the axle:
    (x', y') = a' + axle_offset (cos theta', sin theta'). axle_offset = 0 is the
    unicycle's motion. Returns (x', y', theta', cos theta', sin theta')."""
    ax, ay = x - axle_offset * c0, y - axle_offset * s0
    th1 = theta + w * dt
    if abs(w) < STRAIGHT:
        dx, dy = v * dt * c0, v * dt * s0
    else:
        dx = v / w * (math.sin(th1) - s0)
        dy = -v / w * (math.cos(th1) - c0)
    th1 = wrap_angle(th1)
    c1, s1 = math.cos(th1), math.sin(th1)
    return ax + dx + axle_offset * c1, ay + dy + axle_offset * s1, th1, c1, s1


@njit(cache=True, error_model="numpy")
def integrate_arcs(
    xy: Array, theta: Array, v: Array, omega: Array, dt: float, axle_offset: float
) -> tuple[Array, Array]:
    """:func:`arc_motion` for N robots: xy (N, 2) m, theta (N,) rad, v (N,) m/s,
    omega (N,) rad/s, dt s, axle_offset m. Returns the new (xy (N, 2), theta (N,))."""
    n = xy.shape[0]
    out_xy = np.empty((n, 2))
    out_th = np.empty(n)
    for i in range(n):
        th = theta[i]
        x1, y1, th1, _, _ = arc_motion(
            xy[i, 0], xy[i, 1], math.cos(th), math.sin(th), th, v[i], omega[i], dt, axle_offset
        )
        out_xy[i, 0], out_xy[i, 1], out_th[i] = x1, y1, th1
    return out_xy, out_th


def _fleet(xy: object, theta: object, v: object, omega: object) -> tuple[Array, ...]:
    """The arguments as contiguous float64 arrays of shapes (N, 2), (N,), (N,), (N,)
    (theta, v and omega broadcast to N)."""
    p = np.ascontiguousarray(xy, dtype=np.float64).reshape(-1, 2)
    n = p.shape[0]

    def vec(a: object) -> Array:
        return np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=np.float64), (n,)))

    return p, vec(theta), vec(v), vec(omega)


def integrate_unicycle(
    xy: Array, theta: Array, v: Array, omega: Array, dt: float
) -> tuple[Array, Array]:
    """Exact pose after dt with constant v (m/s) and omega (rad/s): arcs, not Euler.

    x' = x + v/omega (sin(theta + omega dt) - sin theta),
    y' = y - v/omega (cos(theta + omega dt) - cos theta); straight where |omega| < 1e-9.
    Shapes (N, 2), (N,), (N,), (N,) (theta, v, omega broadcast). Returns (xy', theta'
    wrapped by :func:`wrap_angle`).
    """
    return integrate_body(xy, theta, v, omega, dt, 0.0)


def integrate_body(
    xy: Array, theta: Array, v: Array, omega: Array, dt: float, axle_offset: float
) -> tuple[Array, Array]:
    """Exact motion of the body centre, which sits ``axle_offset`` (m) ahead of the axle
    centre: the axle centre follows :func:`integrate_unicycle` and the body centre rides
    rigidly with it. xy (N, 2) body centres; returns the new (xy, theta)."""
    p, th, vv, w = _fleet(xy, theta, v, omega)
    return integrate_arcs(p, th, vv, w, float(dt), float(axle_offset))
