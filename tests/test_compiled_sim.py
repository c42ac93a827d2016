"""The compiled simulator hot path: arc kinematics, the motor drivers and the plant
(geometry/arcs.py, sim/plant.py), the leaders' speed profile and path, and the slot
targets (formation/leader.py): hand values, and agreement with the numpy formulas they
replaced (kept below as test-only references, the code as it stood before the port)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from formation_control.formation.leader import (
    LeaderSet,
    PolylineLeader,
    leader_at,
    rigid_slot,
    sample_leaders,
    slot_arrays,
    slot_targets,
    trapezoid,
)
from formation_control.geometry.arcs import (
    arc_motion,
    integrate_arcs,
    integrate_body,
    integrate_unicycle,
    wrap_angle,
)
from formation_control.laws.dynamics import body_velocity_robot
from formation_control.model import RobotParams
from formation_control.model.state import FleetState
from formation_control.sim.noise import PLATFORM
from formation_control.sim.plant import (
    DiffDrivePlant,
    drive,
    plant_step,
    step_plant,
    wheel_limit,
)

PI = math.pi
EXACT = {"rtol": 0, "atol": 1e-12}


# ==================================================== numpy references (pre-port code)
def np_integrate_unicycle(xy, theta, v, omega, dt):
    th1 = theta + omega * dt
    straight = np.abs(omega) < 1e-9
    w = np.where(straight, 1.0, omega)
    dx = np.where(straight, v * dt * np.cos(theta), v / w * (np.sin(th1) - np.sin(theta)))
    dy = np.where(straight, v * dt * np.sin(theta), -v / w * (np.cos(th1) - np.cos(theta)))
    return xy + np.stack([dx, dy], axis=1), np.arctan2(np.sin(th1), np.cos(th1))


def np_integrate_body(xy, theta, v, omega, dt, off):
    h0 = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    axle, th1 = np_integrate_unicycle(xy - off * h0, theta, v, omega, dt)
    return axle + off * np.stack([np.cos(th1), np.sin(th1)], axis=1), th1


def np_plant_step(robot, noise, state, lc, rc, pl, pr, dt, rng):
    room = robot.accel_max * dt
    m = robot.wheel_speed_max
    left = np.clip(np.clip(lc, pl - room, pl + room), -m, m)
    right = np.clip(np.clip(rc, pr - room, pr + room), -m, m)
    el, er = left, right
    if noise.wheel_sigma > 0:
        el = left * (1.0 + noise.wheel_sigma * rng.standard_normal(left.shape))
        er = right * (1.0 + noise.wheel_sigma * rng.standard_normal(right.shape))
    v, w = 0.5 * (el + er), (er - el) / robot.wheel_base
    xy, theta = np_integrate_body(state.xy, state.theta, v, w, dt, robot.axle_offset)
    return FleetState(xy, theta, v, w), left, right


def np_trapezoid(t, start, a, vmax, t1, cruise_t, t2, t3, total):
    tau = np.maximum(t - start, 0.0)
    s = np.where(
        tau < t1,
        0.5 * a * tau**2,
        np.where(
            tau < t2,
            0.5 * a * t1**2 + vmax * (tau - t1),
            0.5 * a * t1**2 + vmax * cruise_t + vmax * (tau - t2) - 0.5 * a * (tau - t2) ** 2,
        ),
    )
    speed = np.where(tau < t1, a * tau, np.where(tau < t2, vmax, vmax - a * (tau - t2)))
    acc = np.where(tau < t1, a, np.where(tau < t2, 0.0, -a))
    done = tau >= t3
    s = np.where(done, total, np.minimum(s, total))
    speed = np.where(done, 0.0, np.maximum(speed, 0.0))
    acc = np.where(done | (tau <= 0) & (t <= start), 0.0, acc)
    acc = np.where(np.greater(start, 0) & (t < start), 0.0, acc)
    return s, speed, acc


def np_sample(ld, t):
    """PolylineLeader.sample as numpy computed it (searchsorted over the segments)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    s, speed, acc = np_trapezoid(t, ld.start_time, *ld._constants(), ld.length)
    s = np.clip(s, 0.0, ld.length)
    k = np.clip(np.searchsorted(ld._s0, s, side="right") - 1, 0, len(ld._len) - 1)
    u = s - ld._s0[k]
    kap, h0 = ld._kappa[k], ld._h0[k]
    h = h0 + kap * u
    straight = np.abs(kap) < 1e-12
    safe = np.where(straight, 1.0, kap)
    dx = np.where(straight, u * np.cos(h0), (np.sin(h) - np.sin(h0)) / safe)
    dy = np.where(straight, u * np.sin(h0), -(np.cos(h) - np.cos(h0)) / safe)
    return ld._p0[k] + np.stack([dx, dy], axis=1), h, speed, acc, kap


def np_slots(leaders, group, offsets, t):
    parts = [np_sample(ld, t) for ld in leaders]
    p, psi, spd, acc_t, kap = (np.concatenate([x[j] for x in parts])[group] for j in range(5))
    c, s_ = np.cos(psi), np.sin(psi)
    tan, nor = np.stack([c, s_], 1), np.stack([-s_, c], 1)
    ro = np.stack(
        [c * offsets[:, 0] - s_ * offsets[:, 1], s_ * offsets[:, 0] + c * offsets[:, 1]], 1
    )
    jro = np.stack([-ro[:, 1], ro[:, 0]], axis=1)
    wdot, wddot = kap * spd, kap * acc_t
    vel = spd[:, None] * tan + wdot[:, None] * jro
    acc = (
        acc_t[:, None] * tan
        + (spd**2 * kap)[:, None] * nor
        + wddot[:, None] * jro
        - (wdot**2)[:, None] * ro
    )
    return p + ro, vel, acc, psi, wdot


LEADERS = [
    PolylineLeader([[0, 0], [3, 0], [3, 5]], 0.12, turn_radius=1.0),
    PolylineLeader([[0, 0], [0.5, 0.2]], 0.5, accel=0.2),  # triangular profile
    PolylineLeader(
        [[1, 1], [4, 2], [2, 6], [-3, 4], [-3, -1]],
        0.3,
        0.2,
        0.7,
        start_time=2.0,
        stop_at_end=False,
    ),
    PolylineLeader([[0, 0], [1, 0], [1, 0.3], [2, 0.3]], 0.2, turn_radius=2.0, start_time=0.5),
]


# ================================================================ kinematics: hand values
def test_wrap_angle_hand_values() -> None:
    assert wrap_angle(0.5) == pytest.approx(0.5, abs=1e-15)
    assert wrap_angle(1.5 * PI + 0.25) == pytest.approx(-0.5 * PI + 0.25, abs=1e-15)
    assert wrap_angle(-7.0) == pytest.approx(-7.0 + 2 * PI, abs=1e-15)
    assert wrap_angle(PI) == pytest.approx(PI, abs=1e-15)


def test_arc_motion_hand_values() -> None:
    # quarter circle, v 0.5, w 1 (radius 0.5), dt pi/2, body 0.1 ahead of the axle: the
    # axle starts at (-0.1, 0), turns about (-0.1, 0.5) to (0.4, 0.5) heading +y; the body
    # is 0.1 further along +y: (0.4, 0.6)
    x, y, th, c, s = arc_motion(0.0, 0.0, 1.0, 0.0, 0.0, 0.5, 1.0, PI / 2, 0.1)
    assert_allclose([x, y, th, c, s], [0.4, 0.6, PI / 2, 0.0, 1.0], atol=1e-15)
    # straight (|w| < 1e-9): the body moves v dt = 0.2 along theta = 0.3
    x, y, th, c, s = arc_motion(1.0, 2.0, math.cos(0.3), math.sin(0.3), 0.3, 0.4, 1e-10, 0.5, 0.1)
    assert_allclose([x, y], [1 + 0.2 * math.cos(0.3), 2 + 0.2 * math.sin(0.3)], atol=1e-15)
    assert th == pytest.approx(0.3 + 5e-11, abs=1e-15)


def test_integrate_arcs_hand_values_and_wrapper_broadcasts() -> None:
    # robot 0: the quarter circle above without offset -> (0.5, 0.5), pi/2; robot 1 at
    # still at (1, 1) heading pi - 0.1 turns at 0.2 rad/s for pi/2 s -> past pi, wrapped
    xy = np.array([[0.0, 0.0], [1.0, 1.0]])
    th = np.array([0.0, PI - 0.1])
    out_xy, out_th = integrate_arcs(xy, th, np.array([0.5, 0.0]), np.array([1.0, 0.2]), PI / 2, 0.0)
    assert_allclose(out_xy, [[0.5, 0.5], [1.0, 1.0]], atol=1e-15)
    assert_allclose(out_th, [PI / 2, -PI + 0.1 + 0.2 * (PI / 2 - 1)], atol=1e-14)
    # the public wrapper broadcasts theta, v, omega and accepts lists
    got = integrate_unicycle([[0.0, 0.0], [0.0, 0.0]], 0.0, [0.5, 0.5], 1.0, PI / 2)
    assert_allclose(got[0], [[0.5, 0.5], [0.5, 0.5]], atol=1e-15)


def test_kinematics_equal_numpy() -> None:
    rng = np.random.default_rng(3)
    n = 3000
    xy = rng.normal(size=(n, 2))
    th = rng.uniform(-7, 7, n)  # headings outside (-pi, pi] too
    v, w = rng.normal(0, 0.3, n), rng.normal(0, 2, n)
    w[:300], w[300:400] = 0.0, 1e-10  # straight ticks
    for dt, off in ((0.05, 0.1), (0.3, 0.0), (1.0, -0.05)):
        want = np_integrate_body(xy, th, v, w, dt, off)
        got = integrate_body(xy, th, v, w, dt, off)
        assert_allclose(got[0], want[0], **EXACT)
        assert_allclose(got[1], want[1], **EXACT)
    got = integrate_unicycle(xy, th, v, w, 0.05)
    want = np_integrate_unicycle(xy, th, v, w, 0.05)
    assert_allclose(got[0], want[0], **EXACT)
    assert_allclose(got[1], want[1], **EXACT)
    assert integrate_body(np.zeros((0, 2)), [], [], [], 0.05, 0.1)[0].shape == (0, 2)


# ================================================================ drivers and plant
def test_wheel_limit_body_velocity_drive_hand_values() -> None:
    # room 0.05 around prev 0.1 -> [0.05, 0.15]: 0.5 -> 0.15; prev -0.29 -> [-0.34, -0.24]:
    # -1 -> -0.34 -> -0.3 (wheel max); 0.12 stays
    assert wheel_limit(0.5, 0.1, 0.05, 0.3) == pytest.approx(0.15)
    assert wheel_limit(-1.0, -0.29, 0.05, 0.3) == -0.3
    assert wheel_limit(0.12, 0.1, 0.05, 0.3) == 0.12
    # v = (0.1 + 0.3)/2 = 0.2, w = (0.3 - 0.1)/0.25 = 0.8
    assert_allclose(body_velocity_robot(0.1, 0.3, 0.25), (0.2, 0.8), atol=1e-15)
    # left 0.5 -> 0.15, right -0.5 -> 0.05; v = 0.1, w = (0.05 - 0.15)/0.25 = -0.4
    assert_allclose(
        drive(0.5, -0.5, 0.1, 0.1, 0.05, 0.3, 0.25), (0.15, 0.05, 0.1, -0.4), atol=1e-15
    )


def _plant_out(n: int) -> list[np.ndarray]:
    return [np.empty((n, 2))] + [np.empty(n) for _ in range(5)]


def test_step_plant_hand_values() -> None:
    one = np.array([0.2])
    xy, th, z = np.zeros((1, 2)), np.zeros(1), np.zeros(0)
    out = _plant_out(1)
    # no noise: both wheels 0.2 -> straight 0.2 * 0.5 s = 0.1 m along +x
    step_plant(xy, th, one, one, one, one, z, z, 0.0, 0.5, 1.0, 0.5, 0.25, 0.0, *out)
    assert_allclose(out[0], [[0.1, 0.0]], atol=1e-15)
    assert_allclose([out[2][0], out[3][0], out[4][0], out[5][0]], [0.2, 0.0, 0.2, 0.2])
    # noise sigma 0.1, draws +1 (left) and -1 (right): executed 0.22 and 0.18, so
    # v = 0.2, w = -0.04/0.25 = -0.16; over 0.5 s (w dt = -0.08) the arc ends at
    # x = v/w sin(w dt) = 1.25 sin 0.08, y = -v/w (cos(w dt) - 1) = 1.25 (cos 0.08 - 1)
    step_plant(
        xy,
        th,
        one,
        one,
        one,
        one,
        np.array([1.0]),
        np.array([-1.0]),
        0.1,
        0.5,
        1.0,
        0.5,
        0.25,
        0.0,
        *out,
    )
    assert_allclose(out[0], [[1.25 * math.sin(0.08), 1.25 * (math.cos(0.08) - 1)]], atol=1e-15)
    assert_allclose([out[1][0], out[2][0], out[3][0]], [-0.08, 0.2, -0.16], atol=1e-15)
    assert_allclose([out[4][0], out[5][0]], [0.2, 0.2])  # the clipped commands, noise-free
    with pytest.raises(ValueError, match="differ in N"):
        step_plant(xy, th, np.zeros(2), one, one, one, z, z, 0.0, 0.5, 1.0, 0.5, 0.25, 0.0, *out)


def test_plant_equals_numpy_and_draws_the_same_noise() -> None:
    robot = RobotParams()
    rs = np.random.default_rng(4)
    n = 40
    state = FleetState(rs.normal(0, 3, (n, 2)), rs.uniform(-3, 3, n), np.zeros(n), np.zeros(n))
    ref = state
    left = right = ref_l = ref_r = np.zeros(n)
    plant = DiffDrivePlant(robot, PLATFORM)
    rng_a, rng_b = np.random.default_rng(9), np.random.default_rng(9)
    for k in range(30):
        lc, rc = rs.normal(0, 0.5, n), rs.normal(0, 0.5, n)
        if k == 3:
            rc = lc.copy()  # straight motion
        state, left, right = plant.step(state, lc, rc, left, right, 0.05, rng_a)
        ref, ref_l, ref_r = np_plant_step(robot, PLATFORM, ref, lc, rc, ref_l, ref_r, 0.05, rng_b)
        for name in ("xy", "theta", "v", "omega"):
            assert_allclose(getattr(state, name), getattr(ref, name), **EXACT)
        assert_allclose(left, ref_l, **EXACT)
        assert_allclose(right, ref_r, **EXACT)
        assert rng_a.bit_generator.state == rng_b.bit_generator.state
    # the ideal plant (no draws) is the same formula without noise
    got = plant_step(robot, state, lc, rc, left, right, 0.05)
    want = np_plant_step(robot, PLATFORM.__class__(), state, lc, rc, left, right, 0.05, None)
    assert_allclose(got[0].xy, want[0].xy, **EXACT)


# ================================================================ leaders and slots
# entity-like profile: start 0, a 0.1, vmax 0.1, ramp t1 1 s, cruise 79 s (t2 80), stop
# at t3 81 on total 8 m
PROF = (0.0, 0.1, 0.1, 1.0, 79.0, 80.0, 81.0, 8.0)


def test_trapezoid_hand_values() -> None:
    # ramp t 0.5: s = 0.1 * 0.25 / 2 = 0.0125, speed 0.05, acc 0.1
    assert_allclose(trapezoid(0.5, *PROF), (0.0125, 0.05, 0.1), atol=1e-15)
    # cruise t 10: s = 0.05 + 0.1 * 9 = 0.95
    assert_allclose(trapezoid(10.0, *PROF), (0.95, 0.1, 0.0), atol=1e-15)
    # ramp down t 80.5: s = 0.05 + 7.9 + 0.05 - 0.1 * 0.25 / 2 = 7.9875, speed 0.05
    assert_allclose(trapezoid(80.5, *PROF), (7.9875, 0.05, -0.1), atol=1e-12)
    assert_allclose(trapezoid(90.0, *PROF), (8.0, 0.0, 0.0))  # at rest on the end
    # waiting for a start at 2 s: at rest, no acceleration
    assert_allclose(trapezoid(1.0, 2.0, *PROF[1:]), (0.0, 0.0, 0.0))


def _tables() -> tuple[np.ndarray, ...]:
    """One leader: a 1 m straight along +x from the origin, then a left arc of radius 1
    (curvature 1) from (1, 0); profile a 1, vmax 1, t1 1, long cruise, total 1 + pi/2."""
    p0 = np.array([[[0.0, 0.0], [1.0, 0.0]]])
    h0, kappa = np.zeros((1, 2)), np.array([[0.0, 1.0]])
    s0 = np.array([[0.0, 1.0]])
    prof = np.array([[0.0, 1.0, 1.0, 1.0, 10.0, 11.0, 12.0, 1.0 + PI / 2]])
    return p0, h0, kappa, s0, prof, np.array([2], dtype=np.intp)


def test_leader_at_and_sample_leaders_hand_values() -> None:
    tables = _tables()
    # t 1 (cruise begins): s = 0.5 on the straight -> (0.5, 0), heading 0, speed 1
    assert_allclose(leader_at(1.0, 0, *tables), (0.5, 0.0, 0.0, 1.0, 0.0, 0.0), atol=1e-15)
    # t 2: s = 0.5 + 1 = 1.5, u = 0.5 along the arc: h = 0.5,
    # p = (1 + sin 0.5, -(cos 0.5 - 1))
    want = (1 + math.sin(0.5), 1 - math.cos(0.5), 0.5, 1.0, 0.0, 1.0)
    assert_allclose(leader_at(2.0, 0, *tables), want, atol=1e-15)
    xy, h, spd, acc, kap = sample_leaders(np.array([1.0, 2.0]), np.zeros(2, dtype=np.intp), *tables)
    assert_allclose(xy, [[0.5, 0.0], want[:2]], atol=1e-15)
    assert_allclose(np.stack([h, spd, acc, kap]), [[0, 0.5], [1, 1], [0, 0], [0, 1]], atol=1e-15)


def test_rigid_slot_hand_values() -> None:
    # leader at (1, 2) heading +y, speed 0.5, acc 0.1, curvature 2 (radius 0.5, turning
    # left): psi_dot = 1, psi_ddot = 0.2. The slot 0.5 to its left is the turn's centre:
    # R o = (-0.5, 0), slot (0.5, 2), velocity and acceleration 0
    got = rigid_slot(1.0, 2.0, PI / 2, 0.5, 0.1, 2.0, 0.0, 0.5)
    assert_allclose(got, (0.5, 2.0, 0.0, 0.0, 0.0, 0.0, 1.0), atol=1e-15)
    # 0.5 ahead: R o = (0, 0.5), J R o = (-0.5, 0); vel = 0.5 (0, 1) + (-0.5, 0);
    # acc = 0.1 (0, 1) + 0.25 * 2 (-1, 0) + 0.2 (-0.5, 0) - (0, 0.5) = (-0.6, -0.4)
    got = rigid_slot(1.0, 2.0, PI / 2, 0.5, 0.1, 2.0, 0.5, 0.0)
    assert_allclose(got, (1.0, 2.5, -0.5, 0.5, -0.6, -0.4, 1.0), atol=1e-15)


def test_slot_arrays_hand_values_and_errors() -> None:
    tables = _tables()
    group = np.zeros(2, dtype=np.intp)
    offsets = np.array([[0.0, 0.0], [0.0, 1.0]])  # the leader itself; 1 m to its left
    out = [np.empty((2, 2)), np.empty((2, 2)), np.empty((2, 2)), np.empty(2), np.empty(2)]
    rigid = np.zeros(2, dtype=np.bool_)
    slot_arrays(2.0, *tables, group, offsets, rigid, *out)
    # robot 1 sits on the arc's centre (1, 1): still
    px, py = 1 + math.sin(0.5), 1 - math.cos(0.5)
    assert_allclose(out[0], [[px, py], [1.0, 1.0]], atol=1e-15)
    assert_allclose(out[1], [[math.cos(0.5), math.sin(0.5)], [0.0, 0.0]], atol=1e-15)
    assert_allclose(out[2][1], [0.0, 0.0], atol=1e-15)
    assert_allclose(np.stack([out[3], out[4]]), [[0.5, 0.5], [1.0, 1.0]], atol=1e-15)
    with pytest.raises(IndexError, match="group index"):
        slot_arrays(2.0, *tables, np.array([0, 1], dtype=np.intp), offsets, rigid, *out)
    with pytest.raises(ValueError, match="differ in N"):
        slot_arrays(2.0, *tables, group, offsets[:1], rigid, *out)
    with pytest.raises(ValueError, match="differ in N"):
        slot_arrays(2.0, *tables, group, offsets, rigid[:1], *out)


def test_leaders_and_slots_equal_numpy() -> None:
    t = np.concatenate([np.linspace(-1.0, 80.0, 2001), [0.0, 0.5, 2.0]])
    for ld in LEADERS:
        got, want = ld.sample(t), np_sample(ld, t)
        for j, name in enumerate(("xy", "heading", "speed", "accel", "curvature")):
            assert_allclose(getattr(got, name), want[j], **EXACT)
        assert ld.sample(7.3).xy.shape == (1, 2)
    rng = np.random.default_rng(5)
    group = rng.integers(0, len(LEADERS), 40).astype(np.intp)
    offsets = rng.normal(size=(40, 2))
    ls = LeaderSet(LEADERS)
    for tt in t[::40]:
        want = np_slots(LEADERS, group, offsets, tt)
        for leaders in (LEADERS, ls):
            got = slot_targets(leaders, group, offsets, float(tt))
            for j, name in enumerate(("xy", "vel", "acc", "heading", "rate")):
                assert_allclose(getattr(got, name), want[j], **EXACT)
    empty = slot_targets(ls, np.zeros(0, dtype=np.intp), np.zeros((0, 2)), 1.0)
    assert empty.xy.shape == (0, 2) and empty.rate.shape == (0,)
