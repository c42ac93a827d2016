"""The safety filter: exact 2-D QP, wheel box, corner contacts, and its guarantee."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from formation_control import geometry
from formation_control.control.fleet import FleetController
from formation_control.geometry.arcs import integrate_body
from formation_control.model import RobotParams, preset
from formation_control.model.state import FleetState, SlotTargets
from numpy_ref import corners, dynamics, safety

PROP = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def test_closest_feasible_is_the_closest_point_whatever_the_row_order() -> None:
    # u = (1, 0), rows v <= 0 and v + w <= 0: the closest feasible point is (0, 0). Plain
    # cyclic projection gave (0, -0.5) in one of the two orders.
    u = np.array([[1.0, 0.0]])
    for rows in ([0, 1], [1, 0]):
        a = np.array([[[1.0, 0.0], [1.0, 1.0]]])[:, rows]
        x, ok = safety.closest_feasible(
            u, a, np.zeros((1, 2)), np.ones((1, 2), bool), np.zeros(2, bool)
        )
        assert ok[0]
        assert_allclose(x[0], [0.0, 0.0], atol=1e-12)


def test_closest_feasible_hand_computed_corner() -> None:
    # u = (2, 2), rows x <= 1 and y <= 0.5: the optimum is the corner (1, 0.5)
    x, ok = safety.closest_feasible(
        np.array([[2.0, 2.0]]),
        np.array([[[1.0, 0.0], [0.0, 2.0]]]),  # 2 y <= 1 (unnormalised row)
        np.array([[1.0, 1.0]]),
        np.ones((1, 2), bool),
        np.zeros(2, bool),
    )
    assert ok[0]
    assert_allclose(x[0], [1.0, 0.5], atol=1e-12)


def test_closest_feasible_keeps_the_hard_rows_when_infeasible() -> None:
    # hard: |x| <= 1 (box); safety: x >= 3 cannot hold -> the hard-feasible point closest
    # to meeting it, x = 1
    a = np.array([[[1.0, 0.0], [-1.0, 0.0], [-1.0, 0.0]]])
    b = np.array([[1.0, 1.0, -3.0]])
    x, ok = safety.closest_feasible(
        np.array([[0.0, 0.3]]), a, b, np.ones((1, 3), bool), np.array([True, True, False])
    )
    assert not ok[0]
    assert_allclose(x[0], [1.0, 0.3], atol=1e-12)


@PROP
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(1, 7))
def test_closest_feasible_matches_a_fine_search(seed: int, k: int) -> None:
    """The exact QP is feasible and no feasible grid point is closer to u."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(1, k, 2))
    b = rng.uniform(0.0, 1.0, (1, k))  # the origin is always feasible
    u = rng.uniform(-2, 2, (1, 2))
    x, ok = safety.closest_feasible(u, a, b, np.ones((1, k), bool), np.zeros(k, bool))
    assert ok[0]
    assert np.all(a[0] @ x[0] <= b[0] + 1e-9)
    g = np.linspace(-3, 3, 301)
    gx, gy = np.meshgrid(g, g)
    pts = np.stack([gx.ravel(), gy.ravel()], 1)
    feas = np.all(pts @ a[0].T <= b[0], axis=1)
    best = np.min(np.sum((pts[feas] - u[0]) ** 2, axis=1))
    assert np.sum((x[0] - u[0]) ** 2) <= best + 1e-12


def test_wheel_box_holds_the_previous_command_and_is_what_the_limits_allow() -> None:
    rb = RobotParams()
    prev_l, prev_r = np.array([0.1, -0.5]), np.array([0.3, -0.4])
    a, b = safety.wheel_box(
        prev_l, prev_r, rb.speed_max, rb.wheel_speed_max, rb.accel_max, rb.wheel_base, 0.05
    )
    v0, w0 = dynamics.body_velocity(prev_l, prev_r, rb.wheel_base)
    assert np.all(np.einsum("nkd,nd->nk", a, np.stack([v0, w0], 1)) <= b + 1e-12)
    # a box vertex (both wheels + accel dt) passes limit_wheels unchanged
    left, right = prev_l + rb.accel_max * 0.05, prev_r + rb.accel_max * 0.05
    left[1], right[1] = -0.5 + 0.075, -0.4 + 0.075
    v, w = dynamics.body_velocity(left, right, rb.wheel_base)
    assert np.all(np.einsum("nkd,nd->nk", a, np.stack([v, w], 1)) <= b + 1e-12)
    cmd = dynamics.wheel_command(v, w, prev_l, prev_r, rb, 0.05)
    assert_allclose(cmd.left, left, atol=1e-12)
    assert_allclose(cmd.right, right, atol=1e-12)


def test_point_polygon_hand_values() -> None:
    square = np.array([[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]])
    pts = np.array([[[2.0, 0.5], [0.5, 0.25], [2.0, 2.0]]])
    d, n, q = corners.point_polygon(pts, square, np.array([0.1]))
    assert_allclose(d[0], [0.9, -0.35, np.sqrt(2) - 0.1], atol=1e-12)
    assert_allclose(n[0, 0], [1.0, 0.0], atol=1e-12)
    assert_allclose(n[0, 1], [0.0, -1.0], atol=1e-12)  # inside: towards the nearest edge
    assert_allclose(q[0, 0], [1.1, 0.5], atol=1e-12)


def test_point_polygon_matches_shapely() -> None:
    shapely = pytest.importorskip("shapely")
    rng = np.random.default_rng(3)
    poly = geometry.rect_vertices(rng.uniform(-1, 1, (50, 2)), rng.uniform(-3, 3, 50), 0.6, 0.3)
    pts = rng.uniform(-2, 2, (50, 5, 2))
    d, _, _ = corners.point_polygon(pts, poly, np.zeros(50))
    for k in range(50):
        shape = shapely.Polygon(poly[k])
        for m in range(5):
            point = shapely.Point(pts[k, m])
            want = (
                -shape.exterior.distance(point) if shape.contains(point) else shape.distance(point)
            )
            assert d[k, m] == pytest.approx(want, abs=1e-12)


# ------------------------------------------------ property: no overlap after filtered steps


def _scene(data: st.DataObject, rb: RobotParams) -> tuple[FleetState, np.ndarray] | None:
    n = data.draw(st.integers(2, 4))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    xy = rng.uniform(-0.4, 0.4, (n, 2)) * n
    theta = rng.uniform(-np.pi, np.pi, n)
    speed = data.draw(st.floats(0.0, 0.3))
    v = rng.uniform(-speed, speed, n)
    body = geometry.rect_vertices(xy, theta, rb.length, rb.width)
    i, j = np.triu_indices(n, 1)
    c = geometry.clearance(body[i], np.zeros(len(i)), body[j], np.zeros(len(i)))[0]
    # feasible: every pair can still stop (each robot braking at a quarter of the
    # acceleration limit over its half of the gap, after two ticks of latency reserve)
    a = 0.25 * rb.accel_max
    need = 0.02 + v[i] ** 2 / (2 * a) + v[j] ** 2 / (2 * a) + 0.1 * (np.abs(v[i]) + np.abs(v[j]))
    if np.any(c < need):
        return None
    return FleetState(xy, theta, v, np.zeros(n)), rng.uniform(-3, 3, (n, 2))


@PROP
@given(data=st.data())
def test_filtered_steps_never_overlap_footprints(data: st.DataObject) -> None:
    """Random feasible configurations (separated, able to stop) and random requests
    (slots anywhere, so eq. 1 asks for anything): 40 ticks of the default controller with
    exact measurements never make two footprints overlap."""
    rb = RobotParams()
    drawn = _scene(data, rb)
    assume(drawn is not None)
    assert drawn is not None
    state, goal = drawn
    n = state.n
    p = preset("default").replace(**{"conflict.tau": 0.0})
    ctrl = FleetController(p, rb, np.zeros((n, 2)), np.arange(n))
    mem = ctrl.initial_memory(state)
    slots = SlotTargets(goal, np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(n), np.zeros(n))
    i, j = np.triu_indices(n, 1)
    empty = geometry.empty_shapes()
    for _ in range(40):
        cmd, mem, _ = ctrl.step(state, slots, empty, mem, np.random.default_rng(0))
        assert np.all(np.isfinite(cmd.left)) and np.all(np.isfinite(cmd.right))
        xy, th = integrate_body(state.xy, state.theta, cmd.v, cmd.omega, p.dt, rb.axle_offset)
        state = FleetState(xy, th, cmd.v, cmd.omega)
        body = geometry.rect_vertices(xy, th, rb.length, rb.width)
        c = geometry.clearance(body[i], np.zeros(len(i)), body[j], np.zeros(len(i)))[0]
        assert np.all(c > 0.0), f"overlap {c.min():.4f} m"


# ------------------------------------------------------------ keep-right rule, estimator


def test_passing_force_hand_values() -> None:
    from numpy_ref import forces

    # i at the origin pulled along +x at 0.03 N, j 0.5 m ahead pulled along -x: with
    # gain 1 and distance 1, each gets 0.03 * (1 - 0.5) = 0.015 N to its own right
    xy = np.array([[0.0, 0.0], [0.5, 0.0]])
    att = np.array([[0.03, 0.0], [-0.03, 0.0]])
    i, j = np.array([0]), np.array([1])
    f = forces.passing_force(xy, att, i, j, 1.0, 1.0)
    assert_allclose(f, [[0.0, -0.015], [0.0, 0.015]], atol=1e-15)
    # pulled apart: no force; beyond the distance: no force
    assert_allclose(forces.passing_force(xy, -att, i, j, 1.0, 1.0), 0.0, atol=1e-15)
    assert_allclose(forces.passing_force(xy * 3, att, i, j, 1.0, 1.0), 0.0, atol=1e-15)


def test_blend_pose_gain_and_reset() -> None:
    from numpy_ref import estimate

    est_xy, est_th = np.array([[0.0, 0.0], [0.0, 0.0]]), np.zeros(2)
    meas_xy = np.array([[0.1, 0.0], [1.0, 0.0]])  # 1.0 m off: reset to the measurement
    xy, th = estimate.blend_pose(
        est_xy, est_th, meas_xy, np.array([0.2, 0.0]), np.zeros(2), np.zeros(2), 0.05, 0.1, 0.1
    )
    assert_allclose(xy, [[0.01, 0.0], [1.0, 0.0]], atol=1e-15)
    assert_allclose(th, [0.02, 0.0], atol=1e-15)
    # moving at 0.2 m/s along +x, measured exactly where the odometry puts it: no change
    xy, _ = estimate.blend_pose(
        est_xy[:1],
        est_th[:1],
        np.array([[0.01, 0.0]]),
        np.zeros(1),
        np.array([0.2]),
        np.zeros(1),
        0.05,
        0.1,
        0.1,
    )
    assert_allclose(xy, [[0.01, 0.0]], atol=1e-15)


def test_estimator_reduces_the_measurement_noise_by_the_stated_factor() -> None:
    from numpy_ref import estimate

    rng = np.random.default_rng(0)
    n = 20000
    true = np.zeros((n, 2))
    est = true.copy()
    errs = []
    for _ in range(200):
        meas = true + 0.01 * rng.standard_normal((n, 2))
        est, _ = estimate.blend_pose(
            est, np.zeros(n), meas, np.zeros(n), np.zeros(n), np.zeros(n), 0.05, 0.1, 0.1
        )
        errs.append(est[:, 0].copy())
    sigma = float(np.std(np.array(errs[100:])))
    assert sigma == pytest.approx(0.01 * np.sqrt(0.1 / 1.9), rel=0.03)


@PROP
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 6), k=st.integers(1, 9))
def test_compiled_qp_equals_the_numpy_reference(seed: int, m: int, k: int) -> None:
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(m, k, 2))
    b = rng.uniform(-0.5, 1.0, (m, k))  # some problems infeasible
    valid = rng.uniform(size=(m, k)) < 0.8
    hard = np.arange(k) < rng.integers(0, k + 1)
    b[:, hard] = np.abs(b[:, hard])  # the hard rows alone always hold at the origin
    u = rng.uniform(-2, 2, (m, 2))
    x0, ok0 = safety.closest_feasible_numpy(u, a, b, valid, hard)
    x1, ok1 = safety.closest_feasible(u, a, b, valid, hard)
    assert_allclose(x1, x0, atol=1e-12)
    assert ok1.tolist() == ok0.tolist()
    # without the fallback: the same choice where feasible, the request where not
    x2, ok2 = safety.closest_feasible(u, a, b, valid, hard, fallback=False)
    assert ok2.tolist() == ok0.tolist()
    assert_allclose(x2[ok0], x0[ok0], atol=1e-12)
    assert_allclose(x2[~ok0], u[~ok0], atol=0)
