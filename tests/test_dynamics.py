"""Tests for formation_control.dynamics (eqs. 5-8), the wheel limits, the whole controller's
limits and the exact unicycle integration of the simulated plant."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from formation_control import geometry
from formation_control import model as params
from formation_control.control.fleet import FleetController
from formation_control.model.state import FleetState, SlotTargets
from formation_control.sim.plant import integrate_unicycle
from numpy_ref import dynamics

PROP = settings(max_examples=100, deadline=None)
SLOW = settings(max_examples=15, deadline=None)
SEEDS = st.integers(0, 2**32 - 1)

M, L_ARM, DT = 0.025, 0.10, 0.05
INERTIA = M * L_ARM**2  # 2.5e-4 kg m^2


def arr(*values: object) -> np.ndarray:
    return np.array(values, dtype=float)


def f2v(force, theta, v, omega, **kw):
    return dynamics.force_to_velocity(
        np.array(force, dtype=float).reshape(-1, 2),
        arr(theta),
        arr(v),
        arr(omega),
        M,
        INERTIA,
        L_ARM,
        DT,
        **kw,
    )


# ====================================================================== eqs. 5-6 hand values


def test_eq5_force_along_heading_accelerates() -> None:
    # heading 0, F = (0.1, 0): dv = F / M dt = 0.1 / 0.025 * 0.05 = 0.2 m/s; omega unchanged
    v, w = f2v([0.1, 0.0], 0.0, 0.0, 0.3)
    assert_allclose(v, [0.2], atol=1e-15)
    assert_allclose(w, [0.3], atol=1e-15)


def test_eq6_lateral_force_turns() -> None:
    # heading 0, F = (0, 0.1): v unchanged; domega = F l / I dt = 0.1 * 0.1 / 2.5e-4 * 0.05
    # = 40 * 0.05 = 2.0 rad/s (counter-clockwise: the force points to the left)
    v, w = f2v([0.0, 0.1], 0.0, 0.25, 0.0)
    assert_allclose(v, [0.25], atol=1e-15)
    assert_allclose(w, [2.0], atol=1e-12)
    # force to the right turns clockwise
    _, w = f2v([0.0, -0.1], 0.0, 0.25, 0.0)
    assert_allclose(w, [-2.0], atol=1e-12)


def test_eq6_uses_sin_not_cos_force_along_heading_produces_no_turn() -> None:
    # the paper prints cos(beta - theta) in eq. 6; with beta = theta that would give the
    # largest turn. The corrected sin(beta - theta) gives none.
    theta = 0.7
    force = 0.2 * np.array([math.cos(theta), math.sin(theta)])
    v, w = f2v(force, theta, 0.1, -0.4)
    assert_allclose(w, [-0.4], atol=1e-14)
    assert_allclose(v, [0.1 + 0.2 / M * DT], atol=1e-14)  # 0.1 + 0.4 = 0.5
    # and a force perpendicular to the heading does not change v (cos(90 deg) = 0) but turns
    perp = 0.2 * np.array([-math.sin(theta), math.cos(theta)])
    v, w = f2v(perp, theta, 0.1, -0.4)
    assert_allclose(v, [0.1], atol=1e-14)
    assert_allclose(w, [-0.4 + 0.2 * L_ARM / INERTIA * DT], atol=1e-12)  # -0.4 + 4.0


@pytest.mark.parametrize("beta", [0.0, 0.4, 1.3, 2.0, -2.9])
@pytest.mark.parametrize("theta", [0.0, -1.0, 2.5])
def test_eqs5_6_general_angles(beta: float, theta: float) -> None:
    f = 0.07
    v, w = f2v(f * np.array([math.cos(beta), math.sin(beta)]), theta, 0.05, 0.1)
    assert_allclose(v, [0.05 + f * math.cos(beta - theta) / M * DT], atol=1e-14)
    assert_allclose(w, [0.1 + f * math.sin(beta - theta) * L_ARM / INERTIA * DT], atol=1e-12)


def test_exact_linearisation_adds_centripetal_terms() -> None:
    # heading 0, v = 0.3, omega = 0.5, F = (0.1, 0):
    # v' = F/M + l omega^2 = 4 + 0.1 * 0.25 = 4.025 -> v = 0.3 + 4.025 * 0.05 = 0.50125
    # omega' = (F_lat / M - v omega) / l = (0 - 0.15) / 0.1 = -1.5 -> omega = 0.5 - 0.075 = 0.425
    v, w = f2v([0.1, 0.0], 0.0, 0.3, 0.5, exact=True)
    assert_allclose(v, [0.50125], atol=1e-14)
    assert_allclose(w, [0.425], atol=1e-14)
    # without exact: plain eqs. 5-6
    v, w = f2v([0.1, 0.0], 0.0, 0.3, 0.5)
    assert_allclose(v, [0.5], atol=1e-14)
    assert_allclose(w, [0.5], atol=1e-14)


def test_damping_term_values() -> None:
    # b = 0.01 N s/m, heading 0, v = 0.3, omega = 0.5, F = (0.1, 0):
    # F_long = 0.1 - 0.01 * 0.3 = 0.097 -> dv = 0.097 / 0.025 * 0.05 = 0.194
    # F_lat = 0 - 0.01 * 0.1 * 0.5 = -5e-4 -> domega = -5e-4 * 0.1 / 2.5e-4 * 0.05 = -0.01
    v, w = f2v([0.1, 0.0], 0.0, 0.3, 0.5, damping=0.01)
    assert_allclose(v, [0.494], atol=1e-14)
    assert_allclose(w, [0.49], atol=1e-14)


def test_inertia_m_l2_moves_the_force_point_like_a_point_mass() -> None:
    # with I = M l^2 the force point's lateral acceleration l domega/dt equals F_lat / M
    _, w = f2v([0.0, 0.03], 0.0, 0.0, 0.0)
    assert_allclose(L_ARM * w[0] / DT, 0.03 / M, rtol=1e-12)


def test_force_to_velocity_vectorised_over_robots() -> None:
    force = np.array([[0.1, 0.0], [0.0, 0.1], [0.0, 0.0]])
    v, w = dynamics.force_to_velocity(
        force, np.zeros(3), np.zeros(3), np.zeros(3), M, INERTIA, L_ARM, DT
    )
    assert_allclose(v, [0.2, 0.0, 0.0], atol=1e-15)
    assert_allclose(w, [0.0, 2.0, 0.0], atol=1e-12)


# ============================================================================== eqs. 7-8


def test_eqs7_8_hand_values() -> None:
    # v = 0.2, omega = 1, D = 0.25: v_L = 0.2 - 0.125 = 0.075, v_R = 0.2 + 0.125 = 0.325
    left, right = dynamics.wheel_speeds(arr(0.2), arr(1.0), 0.25)
    assert_allclose(left, [0.075], atol=1e-15)
    assert_allclose(right, [0.325], atol=1e-15)
    v, w = dynamics.body_velocity(arr(0.075), arr(0.325), 0.25)
    assert_allclose(v, [0.2], atol=1e-15)
    assert_allclose(w, [1.0], atol=1e-14)


@PROP
@given(
    v=st.lists(st.floats(-2, 2), min_size=1, max_size=6),
    data=st.data(),
    base=st.floats(0.05, 1.0),
)
def test_eqs7_8_round_trip(v: list[float], data: st.DataObject, base: float) -> None:
    w = data.draw(st.lists(st.floats(-10, 10), min_size=len(v), max_size=len(v)))
    left, right = dynamics.wheel_speeds(np.array(v), np.array(w), base)
    v2, w2 = dynamics.body_velocity(left, right, base)
    assert_allclose(v2, v, atol=1e-12)
    assert_allclose(w2, w, atol=1e-11)
    l2, r2 = dynamics.wheel_speeds(v2, w2, base)
    assert_allclose(l2, left, atol=1e-12)
    assert_allclose(r2, right, atol=1e-12)


# ============================================================================ limit_wheels

REQUEST = st.one_of(
    st.floats(-2.0, 2.0),
    st.floats(-1e300, 1e300),
    st.sampled_from([math.nan, math.inf, -math.inf, 0.0, 1e300, -1e300]),
)


@st.composite
def limits(draw: st.DrawFn) -> dict[str, float]:
    return {
        "speed_max": draw(st.floats(0.05, 1.0)),
        "wheel_speed_max": draw(st.floats(0.05, 1.0)),
        "accel_max": draw(st.floats(0.1, 5.0)),
        "wheel_base": draw(st.floats(0.1, 0.5)),
        "dt": draw(st.floats(0.01, 0.2)),
    }


def feasible_pair(draw: st.DrawFn, lim: dict[str, float]) -> tuple[float, float]:
    """A wheel pair inside the speed and wheel-speed limits."""
    w = lim["wheel_speed_max"]
    left = draw(st.floats(-w, w))
    right = draw(st.floats(-w, w))
    v = 0.5 * (left + right)
    if abs(v) > lim["speed_max"]:  # shrink into the body-speed limit, keep the curvature
        k = lim["speed_max"] / abs(v)
        left, right = left * k, right * k
    return left, right


def check_limits(left, right, prev_left, prev_right, lim) -> None:
    assert np.all(np.isfinite(left)) and np.all(np.isfinite(right))
    v, _ = dynamics.body_velocity(left, right, lim["wheel_base"])
    assert np.all(np.abs(v) <= lim["speed_max"] + 1e-12)
    assert np.all(np.abs(left) <= lim["wheel_speed_max"] + 1e-12)
    assert np.all(np.abs(right) <= lim["wheel_speed_max"] + 1e-12)
    room = lim["accel_max"] * lim["dt"] + 1e-12
    assert np.all(np.abs(left - prev_left) <= room)
    assert np.all(np.abs(right - prev_right) <= room)


@PROP
@given(lim=limits(), data=st.data(), n=st.integers(1, 5))
def test_limit_wheels_always_within_limits(lim: dict[str, float], data: st.DataObject, n: int):
    prev = np.array([feasible_pair(data.draw, lim) for _ in range(n)])
    req = np.array([[data.draw(REQUEST), data.draw(REQUEST)] for _ in range(n)])
    left, right = dynamics.limit_wheels(req[:, 0], req[:, 1], prev[:, 0], prev[:, 1], **lim)
    check_limits(left, right, prev[:, 0], prev[:, 1], lim)
    # a non-finite request holds the previous command (up to the round-off of the
    # wheels -> (v, omega) -> wheels round trip)
    bad = ~np.isfinite(req).all(axis=1)
    assert_allclose(left[bad], prev[bad, 0], rtol=0, atol=1e-15)
    assert_allclose(right[bad], prev[bad, 1], rtol=0, atol=1e-15)


@PROP
@given(lim=limits(), data=st.data())
def test_limit_wheels_keeps_a_feasible_request(lim: dict[str, float], data: st.DataObject):
    pl, pr = feasible_pair(data.draw, lim)
    room = lim["accel_max"] * lim["dt"]
    left = pl + data.draw(st.floats(-room, room))
    right = pr + data.draw(st.floats(-room, room))
    w = lim["wheel_speed_max"]
    assume(abs(left) <= w and abs(right) <= w and abs(0.5 * (left + right)) <= lim["speed_max"])
    out_l, out_r = dynamics.limit_wheels(arr(left), arr(right), arr(pl), arr(pr), **lim)
    assert_allclose(out_l, [left], atol=1e-12)
    assert_allclose(out_r, [right], atol=1e-12)


def test_limit_wheels_hand_values() -> None:
    lim = {"speed_max": 0.5, "wheel_speed_max": 0.6, "accel_max": 1.5, "wheel_base": 0.25}
    # 1. body speed: request (0.55, 0.55) -> v = 0.55 clipped to 0.5 (dt large: no accel cap)
    out = dynamics.limit_wheels(arr(0.55), arr(0.55), arr(0.5), arr(0.5), dt=1.0, **lim)
    assert_allclose(out, [[0.5], [0.5]], atol=1e-15)
    # 2. wheel speed: request (0.2, 0.8): v = 0.5 ok, peak 0.8 > 0.6 -> both * 0.75
    #    -> (0.15, 0.6); the curvature (ratio) is kept
    out = dynamics.limit_wheels(arr(0.2), arr(0.8), arr(0.15), arr(0.6), dt=1.0, **lim)
    assert_allclose(out, [[0.15], [0.6]], atol=1e-15)
    # 3. acceleration: from rest, request (0.3, 0.15), dt = 0.05: room 0.075, step 0.3
    #    -> change scaled by 0.25 -> (0.075, 0.0375)
    out = dynamics.limit_wheels(arr(0.3), arr(0.15), arr(0.0), arr(0.0), dt=0.05, **lim)
    assert_allclose(out, [[0.075], [0.0375]], atol=1e-15)


def test_limit_wheels_finite_for_float_max_requests() -> None:
    with np.errstate(all="ignore"):
        left, right = dynamics.limit_wheels(
            arr(-1e308), arr(1e308), arr(0.0), arr(0.0), 0.5, 0.6, 1.5, 0.25, 0.05
        )
    assert np.all(np.isfinite(left)) and np.all(np.isfinite(right))


# ================================================ whole controller: limits always respected


def random_world(rng: np.random.Generator, n: int, k: int):
    xy = rng.uniform(-1.5, 1.5, (n, 2))
    theta = rng.uniform(-np.pi, np.pi, n)
    # initial speeds inside the limits: |v| <= 0.3, |omega| <= 1 -> wheels <= 0.425 m/s
    state = FleetState(xy, theta, rng.uniform(-0.3, 0.3, n), rng.uniform(-1.0, 1.0, n))
    offsets = rng.uniform(-0.5, 0.5, (n, 2))
    heading = float(rng.uniform(-np.pi, np.pi))
    centre = rng.uniform(-3.0, 3.0, 2)
    slots = SlotTargets(
        xy=centre + offsets,
        vel=np.tile(0.3 * np.array([np.cos(heading), np.sin(heading)]), (n, 1)),
        acc=rng.uniform(-0.2, 0.2, (n, 2)),
        heading=np.full(n, heading),
        rate=np.zeros(n),
    )
    shapes = [geometry.circle(rng.uniform(-1.5, 1.5, 2), rng.uniform(0.05, 0.4)) for _ in range(k)]
    shapes += [geometry.rectangle(rng.uniform(-1.5, 1.5, 2), 0.4, 0.2, rng.uniform(-3, 3))]
    return state, slots, geometry.concat(*shapes), offsets


@SLOW
@given(
    seed=SEEDS,
    n=st.integers(1, 5),
    k=st.integers(0, 3),
    name=st.sampled_from(["paper", "default"]),
)
def test_controller_commands_always_within_limits(seed: int, n: int, k: int, name: str) -> None:
    rng = np.random.default_rng(seed)
    state, slots, obstacles, offsets = random_world(rng, n, k)
    robot = params.RobotParams()
    ctrl = FleetController(params.preset(name), robot, offsets)
    dt = ctrl.params.dt
    mem = ctrl.initial_memory(state)
    step_rng = np.random.default_rng(seed + 1)
    for tick in range(40):
        prev_l, prev_r = mem.left, mem.right
        cmd, mem, _ = ctrl.step(state, slots, obstacles, mem, step_rng)
        lim = {
            "speed_max": robot.speed_max,
            "wheel_speed_max": robot.wheel_speed_max,
            "accel_max": robot.accel_max,
            "wheel_base": robot.wheel_base,
            "dt": dt,
        }
        check_limits(cmd.left, cmd.right, prev_l, prev_r, lim)
        assert np.all(np.isfinite(cmd.v)) and np.all(np.isfinite(cmd.omega))
        assert np.array_equal(mem.left, cmd.left) and np.array_equal(mem.right, cmd.right)
        # the plant executes the command (with some slip noise) and the slot moves on
        slip = 1.0 + 0.05 * rng.standard_normal(n)
        xy, th = integrate_unicycle(state.xy, state.theta, cmd.v * slip, cmd.omega, dt)
        state = FleetState(xy, th, cmd.v * slip, cmd.omega)
        slots = SlotTargets(
            slots.xy + dt * slots.vel, slots.vel, slots.acc, slots.heading, slots.rate
        )
        if tick == 20:  # an abrupt jump of the slots must not break the limits either
            slots = SlotTargets(slots.xy + 2.0, slots.vel, slots.acc, slots.heading, slots.rate)


# ============================================================ plant: exact unicycle motion


def euler_reference(x, y, theta, v, omega, dt, steps):
    """Fine explicit Euler integration of x' = v cos th, y' = v sin th, th' = omega."""
    h = dt / steps
    th = theta + omega * h * np.arange(steps)  # heading at the start of each sub-step
    return x + v * h * np.sum(np.cos(th)), y + v * h * np.sum(np.sin(th)), theta + omega * dt


def wrap(a):
    return np.arctan2(np.sin(a), np.cos(a))


@settings(max_examples=12, deadline=None)
@given(
    x=st.floats(-5, 5),
    y=st.floats(-5, 5),
    theta=st.floats(-np.pi, np.pi),
    v=st.floats(-0.5, 0.5),
    omega=st.floats(-3, 3),
    dt=st.floats(0.01, 1.0),
)
def test_integrate_unicycle_matches_fine_euler(x, y, theta, v, omega, dt) -> None:
    # Euler's global error here is about |v| h = 0.5 * 1e-6 m at most
    xy, th = integrate_unicycle(arr([x, y]), arr(theta), arr(v), arr(omega), dt)
    ex, ey, eth = euler_reference(x, y, theta, v, omega, dt, 1_000_000)
    assert_allclose(xy, [[ex, ey]], atol=1e-6)
    assert abs(wrap(th[0] - eth)) < 1e-12
    assert -np.pi <= th[0] <= np.pi


def test_integrate_unicycle_straight_line() -> None:
    # omega = 0 (and |omega| < 1e-9): x += v dt cos theta, y += v dt sin theta
    theta = arr(0.3, -2.0, 1.0)
    xy, th = integrate_unicycle(
        arr([1, 2], [0, 0], [-1, 5]), theta, arr(0.4, 0.2, -0.5), arr(0.0, 1e-10, 0.0), 0.5
    )
    expected = [
        [1 + 0.2 * math.cos(0.3), 2 + 0.2 * math.sin(0.3)],
        [0.1 * math.cos(-2.0), 0.1 * math.sin(-2.0)],
        [-1 - 0.25 * math.cos(1.0), 5 - 0.25 * math.sin(1.0)],
    ]
    assert_allclose(xy, expected, atol=1e-15)
    assert_allclose(th, [0.3, -2.0 + 5e-11, 1.0], atol=1e-15)


def test_integrate_unicycle_quarter_and_full_circle() -> None:
    # v = 0.5, omega = 1 (radius 0.5) from the origin heading +x: after pi/2 s the robot is
    # at (0.5, 0.5) heading +y; after 2 pi s it is back at the start, heading +x
    xy, th = integrate_unicycle(arr([0, 0]), arr(0.0), arr(0.5), arr(1.0), math.pi / 2)
    assert_allclose(xy, [[0.5, 0.5]], atol=1e-15)
    assert_allclose(th, [math.pi / 2], atol=1e-15)
    xy, th = integrate_unicycle(arr([1.5, -2]), arr(0.8), arr(0.5), arr(-1.0), 2 * math.pi)
    assert_allclose(xy, [[1.5, -2.0]], atol=1e-14)
    assert abs(wrap(th[0] - 0.8)) < 1e-14
    # a circle run in ten steps ends at the start too (the arcs are exact, not Euler)
    xy, th = arr([0.0, 0.0]), arr(0.0)
    for _ in range(10):
        xy, th = integrate_unicycle(xy, th, arr(0.3), arr(2.0), math.pi / 10)
    assert_allclose(xy, [[0.0, 0.0]], atol=1e-14)
    assert abs(wrap(th[0])) < 1e-13
