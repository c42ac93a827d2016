"""Eqs. 5-8 compiled: from the resultant force to (v, omega), wheel speeds and limits.

Per element (one robot, scalars in, scalars out): :func:`force_to_velocity_robot`
(eqs. 5-6, eq. 6 corrected from the printed cos(beta - theta) to sin(beta - theta): a
torque comes from the force's lateral component), :func:`wheel_speeds_robot` and
:func:`body_velocity_robot` (eqs. 7-8 and their inverse), :func:`limit_wheels_robot`
(speed, wheel-speed and acceleration limits) and :func:`wheel_command_robot` (the last
three composed). Fleet level: :func:`force_to_velocity` (:func:`force_to_velocity_along`
with the headings given), :func:`wheel_speeds`,
:func:`body_velocity`, :func:`limit_wheels` and :func:`wheel_command`, mirroring the
functions of the same names in ``numpy_ref.dynamics``.

Differences of form from numpy: no ``RobotParams`` object (its fields are passed as
scalars) and :func:`wheel_command` returns the tuple (left, right, v, omega), the field
order of :class:`formation_control.model.state.WheelCommand`, instead of the dataclass.

Units: force N, heading rad, v m/s, omega rad/s, mass kg, inertia kg m^2, lever arm and
wheel base m, damping N s/m, dt s, accelerations m/s^2.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]


@njit(cache=True, error_model="numpy", inline="always")
def clip(a: float, lo: float, hi: float) -> float:
    """min(max(a, lo), hi), the scalar ``np.clip`` for lo <= hi."""
    return min(max(a, lo), hi)


@njit(cache=True, error_model="numpy", inline="always")
def force_to_velocity_robot(
    fx: float,
    fy: float,
    c: float,
    s: float,
    v: float,
    w: float,
    mass: float,
    inertia: float,
    lever_arm: float,
    dt: float,
    exact: bool,
    damping: float,
) -> tuple[float, float]:
    """Eqs. 5-6 for one robot: (v, omega) at t + dt.

    (fx, fy) the resultant (N); (c, s) = (cos theta, sin theta) of the heading; (v, w)
    at t (m/s, rad/s). F_long = F . h = F cos(beta - theta) drives eq. 5; the lateral
    F_lat = h x F = F sin(beta - theta) drives eq. 6 (the paper prints cos here: the
    one correction). ``damping`` b (N s/m, 0: none) subtracts b v and b l omega;
    ``exact`` adds the body-centre terms l omega^2 and -v omega / l (see
    ``numpy_ref.dynamics.force_to_velocity``). No limits here.
    """
    f_long = fx * c + fy * s
    f_lat = -fx * s + fy * c
    if damping != 0.0:
        f_long = f_long - damping * v
        f_lat = f_lat - damping * lever_arm * w
    dv = f_long / mass
    dw = f_lat * lever_arm / inertia
    if exact:
        dv = dv + lever_arm * w**2
        dw = dw - v * w / lever_arm
    return v + dv * dt, w + dw * dt


@njit(cache=True, error_model="numpy", inline="always")
def wheel_speeds_robot(v: float, w: float, wheel_base: float) -> tuple[float, float]:
    """Eqs. 7-8 inverted for one robot: (v_L, v_R) = (v - omega D/2, v + omega D/2), m/s."""
    half = 0.5 * wheel_base * w
    return v - half, v + half


@njit(cache=True, error_model="numpy", inline="always")
def body_velocity_robot(left: float, right: float, wheel_base: float) -> tuple[float, float]:
    """Eqs. 7-8 for one robot: v = (v_R + v_L)/2 (m/s), omega = (v_R - v_L)/D (rad/s)."""
    return 0.5 * (left + right), (right - left) / wheel_base


@njit(cache=True, error_model="numpy", inline="always")
def limit_wheels_robot(
    left: float,
    right: float,
    prev_left: float,
    prev_right: float,
    speed_max: float,
    wheel_speed_max: float,
    accel_max: float,
    wheel_base: float,
    dt: float,
) -> tuple[float, float]:
    """The wheel limits for one robot (``numpy_ref.dynamics.limit_wheels``).

    A non-finite request becomes the previous command (both wheels); then each wheel is
    clipped to +-1e3 wheel_speed_max, (1) |v| <= speed_max (omega kept), (2) both wheels
    scaled by one factor to |wheel| <= wheel_speed_max, (3) the change from the previous
    command scaled by one factor to at most accel_max dt per wheel. Returns the limited
    (left, right), m/s.
    """
    if not (np.isfinite(left) and np.isfinite(right)):
        left, right = prev_left, prev_right
    big = 1e3 * wheel_speed_max
    left = clip(left, -big, big)
    right = clip(right, -big, big)
    vb, wb = body_velocity_robot(left, right, wheel_base)
    vb = clip(vb, -speed_max, speed_max)
    left, right = wheel_speeds_robot(vb, wb, wheel_base)
    peak = max(abs(left), abs(right))
    if peak > wheel_speed_max:
        k = wheel_speed_max / max(peak, 1e-12)
        left, right = left * k, right * k
    dl, dr = left - prev_left, right - prev_right
    step = max(abs(dl), abs(dr))
    room = accel_max * dt
    k = room / max(step, 1e-12) if step > room else 1.0
    return prev_left + dl * k, prev_right + dr * k


@njit(cache=True, error_model="numpy", inline="always")
def wheel_command_robot(
    v: float,
    w: float,
    prev_left: float,
    prev_right: float,
    speed_max: float,
    wheel_speed_max: float,
    accel_max: float,
    wheel_base: float,
    dt: float,
) -> tuple[float, float, float, float]:
    """The last stage for one robot (``numpy_ref.dynamics.wheel_command``):
    eqs. 7-8 to wheel speeds, :func:`limit_wheels_robot` from the previous command, and
    the body velocity the limited wheels give. Returns (left, right, v, omega), m/s and
    rad/s."""
    left, right = wheel_speeds_robot(v, w, wheel_base)
    left, right = limit_wheels_robot(
        left, right, prev_left, prev_right, speed_max, wheel_speed_max, accel_max, wheel_base, dt
    )
    vc, wc = body_velocity_robot(left, right, wheel_base)
    return left, right, vc, wc


@njit(cache=True, error_model="numpy")
def force_to_velocity(
    force: Array,
    theta: Array,
    v: Array,
    omega: Array,
    mass: float,
    inertia: float,
    lever_arm: float,
    dt: float,
    exact: bool = False,
    damping: float = 0.0,
) -> tuple[Array, Array]:
    """Eqs. 5-6 for the fleet (``numpy_ref.dynamics.force_to_velocity``).

    force (N, 2) N; theta, v, omega (N,) rad, m/s, rad/s; mass kg, inertia kg m^2,
    lever_arm m, dt s, damping N s/m. Returns (v, omega) at t + dt, (N,) each.
    """
    n = theta.shape[0]
    heading = np.empty((n, 2))
    for r in range(n):
        heading[r, 0] = math.cos(theta[r])
        heading[r, 1] = math.sin(theta[r])
    return force_to_velocity_along(
        force, heading, v, omega, mass, inertia, lever_arm, dt, exact, damping
    )


@njit(cache=True, error_model="numpy")
def force_to_velocity_along(
    force: Array,
    heading: Array,
    v: Array,
    omega: Array,
    mass: float,
    inertia: float,
    lever_arm: float,
    dt: float,
    exact: bool = False,
    damping: float = 0.0,
) -> tuple[Array, Array]:
    """:func:`force_to_velocity` with the unit headings (cos theta, sin theta) (N, 2)
    given, as the fleet step has them (no second cos and sin a robot)."""
    n = heading.shape[0]
    v_out = np.empty(n)
    w_out = np.empty(n)
    for r in range(n):
        v_out[r], w_out[r] = force_to_velocity_robot(
            force[r, 0],
            force[r, 1],
            heading[r, 0],
            heading[r, 1],
            v[r],
            omega[r],
            mass,
            inertia,
            lever_arm,
            dt,
            exact,
            damping,
        )
    return v_out, w_out


@njit(cache=True, error_model="numpy")
def wheel_speeds(v: Array, omega: Array, wheel_base: float) -> tuple[Array, Array]:
    """Eqs. 7-8 inverted for the fleet: (left, right) (N,) each, m/s
    (``numpy_ref.dynamics.wheel_speeds``)."""
    n = v.shape[0]
    left = np.empty(n)
    right = np.empty(n)
    for r in range(n):
        left[r], right[r] = wheel_speeds_robot(v[r], omega[r], wheel_base)
    return left, right


@njit(cache=True, error_model="numpy")
def body_velocity(left: Array, right: Array, wheel_base: float) -> tuple[Array, Array]:
    """Eqs. 7-8 for the fleet: (v, omega) (N,) each, m/s and rad/s
    (``numpy_ref.dynamics.body_velocity``)."""
    n = left.shape[0]
    v = np.empty(n)
    w = np.empty(n)
    for r in range(n):
        v[r], w[r] = body_velocity_robot(left[r], right[r], wheel_base)
    return v, w


@njit(cache=True, error_model="numpy")
def limit_wheels(
    left: Array,
    right: Array,
    prev_left: Array,
    prev_right: Array,
    speed_max: float,
    wheel_speed_max: float,
    accel_max: float,
    wheel_base: float,
    dt: float,
) -> tuple[Array, Array]:
    """The wheel limits for the fleet (``numpy_ref.dynamics.limit_wheels``):
    all arrays (N,) m/s; speed_max and wheel_speed_max m/s, accel_max m/s^2, wheel_base
    m, dt s. Returns the limited (left, right), (N,) each."""
    n = left.shape[0]
    lo = np.empty(n)
    ro = np.empty(n)
    for r in range(n):
        lo[r], ro[r] = limit_wheels_robot(
            left[r],
            right[r],
            prev_left[r],
            prev_right[r],
            speed_max,
            wheel_speed_max,
            accel_max,
            wheel_base,
            dt,
        )
    return lo, ro


@njit(cache=True, error_model="numpy")
def wheel_command(
    v: Array,
    omega: Array,
    prev_left: Array,
    prev_right: Array,
    speed_max: float,
    wheel_speed_max: float,
    accel_max: float,
    wheel_base: float,
    dt: float,
) -> tuple[Array, Array, Array, Array]:
    """The last stage of every controller for the fleet
    (``numpy_ref.dynamics.wheel_command`` with ``robot``'s fields passed as
    scalars): v, omega, prev_left, prev_right (N,). Returns (left, right, v, omega),
    (N,) each, in the field order of :class:`formation_control.model.state.WheelCommand`."""
    n = v.shape[0]
    lo = np.empty(n)
    ro = np.empty(n)
    vo = np.empty(n)
    wo = np.empty(n)
    for r in range(n):
        lo[r], ro[r], vo[r], wo[r] = wheel_command_robot(
            v[r],
            omega[r],
            prev_left[r],
            prev_right[r],
            speed_max,
            wheel_speed_max,
            accel_max,
            wheel_base,
            dt,
        )
    return lo, ro, vo, wo
