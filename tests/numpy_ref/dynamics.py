"""Eqs. 5-8: from the resultant force to linear/angular velocity and wheel speeds.

The force acts on the body centre (the centre of mass), which lies l
(``lever_arm``) ahead of the axle centre. With heading h = (cos theta, sin theta):

* eq. 5:  v(t+dt) = v(t) + F cos(beta - theta) / M dt = v + (F . h) / M dt
* eq. 6:  omega(t+dt) = omega(t) + F sin(beta - theta) l / I dt
  The paper prints cos(beta - theta) in eq. 6; a torque comes from the force's
  *lateral* component, so it must be sin(beta - theta) = (h x F) / |F|. This is
  the one correction the ``paper`` controller makes.
* eqs. 7-8: v = (v_R + v_L)/2, omega = (v_R - v_L)/D, so v_R = v + omega D/2,
  v_L = v - omega D/2.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from formation_control.model import RobotParams
from formation_control.model.state import WheelCommand

Array = NDArray[np.float64]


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
    """Eqs. 5 and 6 (eq. 6 corrected to sin(beta - theta)).

    Parameters
    ----------
    force : (N, 2) resultant force, N.  theta : (N,) heading, rad.
    v, omega : (N,) linear (m/s) and angular (rad/s) velocity at t.
    mass : M, kg.  inertia : I, kg m^2.  lever_arm : l, m.  dt : s.
    exact : add the terms the paper drops for the body centre q = axle + l h:
        q'' = R(theta) [v' - l omega^2, l omega' + v omega], so v' = F_long/M + l omega^2
        and omega' = (F_lat/M - v omega)/l (with I = M l^2 this is eq. 6 plus the
        centripetal term), making q an exact double integrator.
    damping : virtual viscous friction b, N s/m, on the body centre's velocity.

    Returns (v, omega) at t + dt, (N,) each; limits are applied separately.
    """
    c, s = np.cos(theta), np.sin(theta)
    f_long = force[:, 0] * c + force[:, 1] * s  # F cos(beta - theta)
    f_lat = -force[:, 0] * s + force[:, 1] * c  # F sin(beta - theta)
    if damping:
        f_long = f_long - damping * v
        f_lat = f_lat - damping * lever_arm * omega
    dv = f_long / mass
    dw = f_lat * lever_arm / inertia
    if exact:
        dv = dv + lever_arm * omega**2
        dw = dw - v * omega / lever_arm
    return v + dv * dt, omega + dw * dt


def wheel_speeds(v: Array, omega: Array, wheel_base: float) -> tuple[Array, Array]:
    """Eqs. 7-8 inverted: (v_L, v_R) = (v - omega D/2, v + omega D/2), m/s, (N,) each."""
    half = 0.5 * wheel_base * omega
    return v - half, v + half


def body_velocity(left: Array, right: Array, wheel_base: float) -> tuple[Array, Array]:
    """Eqs. 7-8: v = (v_R + v_L)/2, omega = (v_R - v_L)/D."""
    return 0.5 * (left + right), (right - left) / wheel_base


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
    """Enforce the speed and acceleration limits on wheel commands, (N,) each.

    1. the body speed |v| <= speed_max (v scaled, omega kept);
    2. each wheel |v_L|, |v_R| <= wheel_speed_max, both scaled by one factor so the
       curvature is kept;
    3. each wheel changes by at most accel_max * dt from its previous command, the
       change of both wheels scaled by one factor.
    The set of wheel pairs meeting 1-2 is convex and the previous command is in it,
    so step 3's blend of the two still meets 1-2. Non-finite inputs become the
    previous command (hold), so no NaN can pass.
    """
    ok = np.isfinite(left) & np.isfinite(right)
    big = 1e3 * wheel_speed_max  # keeps (right - left) / D finite for any finite request
    left = np.clip(np.where(ok, left, prev_left), -big, big)
    right = np.clip(np.where(ok, right, prev_right), -big, big)
    v, w = body_velocity(left, right, wheel_base)
    v = np.clip(v, -speed_max, speed_max)
    left, right = wheel_speeds(v, w, wheel_base)
    peak = np.maximum(np.abs(left), np.abs(right))
    k = np.where(peak > wheel_speed_max, wheel_speed_max / np.maximum(peak, 1e-12), 1.0)
    left, right = left * k, right * k
    dl, dr = left - prev_left, right - prev_right
    step = np.maximum(np.abs(dl), np.abs(dr))
    room = accel_max * dt
    k = np.where(step > room, room / np.maximum(step, 1e-12), 1.0)
    return prev_left + dl * k, prev_right + dr * k


def wheel_command(
    v: Array, omega: Array, prev_left: Array, prev_right: Array, robot: RobotParams, dt: float
) -> WheelCommand:
    """The last stage of every controller: eqs. 7-8 to wheel speeds, then
    :func:`limit_wheels` against ``robot``'s limits from the previous command (N,) each,
    and the (v, omega) the limited wheels really give."""
    left, right = wheel_speeds(v, omega, robot.wheel_base)
    left, right = limit_wheels(
        left,
        right,
        prev_left,
        prev_right,
        robot.speed_max,
        robot.wheel_speed_max,
        robot.accel_max,
        robot.wheel_base,
        dt,
    )
    v_cmd, w_cmd = body_velocity(left, right, robot.wheel_base)
    return WheelCommand(left=left, right=right, v=v_cmd, omega=w_cmd)
