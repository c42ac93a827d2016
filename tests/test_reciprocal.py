"""ORCA rows between formations, soft rows in the safety filter, and slot reassignment."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from formation_control.control.fleet import FleetController
from formation_control.geometry import empty_shapes
from formation_control.model import DEFAULT, RobotParams, preset
from formation_control.model.state import FleetState, SlotTargets
from numpy_ref import assign, reciprocal, safety

PROP = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# ------------------------------------------------------------------ ORCA half-planes
def test_orca_head_on_hand_value() -> None:
    # i at the origin moving +x at 0.2 m/s, j at (1, 0) still; R = 0.5 m, tau = 2 s.
    # The cut-off circle has centre p / tau = (0.5, 0) and radius R / tau = 0.25; the
    # relative velocity (0.2, 0) is 0.3 from its centre, 0.05 outside, so u = (+0.05, 0)
    # and i may speed up by half of it: v_x <= 0.225.
    point, normal = reciprocal.orca_half_planes(
        np.array([[1.0, 0.0]]), np.array([[0.2, 0.0]]), np.array([[0.2, 0.0]]), 0.5, 2.0
    )
    assert_allclose(normal[0], [-1.0, 0.0], atol=1e-12)
    assert_allclose(point[0], [0.225, 0.0], atol=1e-12)


def test_orca_cutoff_and_leg_hand_values() -> None:
    # j at (1, 0), R = 0.6, both still, tau = 2: w = -p / tau = (-0.5, 0), w . p = -0.5 < 0
    # and (w . p)^2 = 0.25 > R^2 |w|^2 = 0.09, so the cut-off circle is nearest: u =
    # (0.3 - 0.5) (-1, 0) = (0.2, 0) -> point (0.1, 0), normal (-1, 0): each robot may
    # close at 0.1 m/s (the 0.4 m gap over 2 s, shared).
    point, normal = reciprocal.orca_half_planes(
        np.array([[1.0, 0.0]]), np.zeros((1, 2)), np.zeros((1, 2)), 0.6, 2.0
    )
    assert_allclose(point[0], [0.1, 0.0], atol=1e-12)
    assert_allclose(normal[0], [-1.0, 0.0], atol=1e-12)
    # sideways relative velocity: the leg. p = (1, 0), R = 0.6, relative velocity
    # (0.5, 0.3): the left leg's direction is (0.8, 0.6) (leg length 0.8); the projection
    # of (0.5, 0.3) on it is 0.58 (0.8, 0.6) = (0.464, 0.348), so u = (-0.036, 0.048) and
    # the normal is the leg's left normal (-0.6, 0.8).
    point, normal = reciprocal.orca_half_planes(
        np.array([[1.0, 0.0]]), np.array([[0.5, 0.3]]), np.array([[0.5, 0.3]]), 0.6, 2.0
    )
    assert_allclose(normal[0], [-0.6, 0.8], atol=1e-12)
    assert_allclose(point[0], [0.5 - 0.018, 0.3 + 0.024], atol=1e-12)


@PROP
@given(
    px=st.floats(-3, 3),
    py=st.floats(-3, 3),
    vel=st.lists(st.floats(-0.5, 0.5), min_size=4, max_size=4),
    picks=st.lists(st.floats(-0.6, 0.6), min_size=4, max_size=4),
)
def test_orca_reciprocal_guarantee(
    px: float, py: float, vel: list[float], picks: list[float]
) -> None:
    """ORCA's theorem: if each robot picks a velocity in its own half-plane, the discs do
    not meet within the horizon."""
    radius, tau = 0.46, 2.0
    p = np.array([px, py])
    assume(np.hypot(px, py) > radius + 1e-3)
    vi, vj = np.array(vel[:2]), np.array(vel[2:])
    pt_i, n_i = reciprocal.orca_half_planes(p[None], (vi - vj)[None], vi[None], radius, tau)
    pt_j, n_j = reciprocal.orca_half_planes(-p[None], (vj - vi)[None], vj[None], radius, tau)
    ui, uj = np.array(picks[:2]), np.array(picks[2:])
    assume(n_i[0] @ (ui - pt_i[0]) >= 0 and n_j[0] @ (uj - pt_j[0]) >= 0)
    rel = uj - ui  # j relative to i
    t = np.clip(-(p @ rel) / max(rel @ rel, 1e-18), 0.0, tau)
    assert np.linalg.norm(p + t * rel) >= radius - 1e-9


def test_velocity_rows_are_the_body_centre_velocity() -> None:
    rng = np.random.default_rng(3)
    heading = rng.normal(size=(20, 2))
    heading /= np.linalg.norm(heading, axis=1)[:, None]
    normal = rng.normal(size=(20, 2))
    point = rng.normal(size=(20, 2))
    v, w, lever = rng.normal(size=20), rng.normal(size=20), 0.1
    a, b = reciprocal.velocity_rows(point, normal, heading, lever)
    jh = np.stack([-heading[:, 1], heading[:, 0]], axis=1)
    body = v[:, None] * heading + (lever * w)[:, None] * jh
    inside = np.einsum("kd,kd->k", normal, body - point) >= 0
    assert np.array_equal(a[:, 0] * v + a[:, 1] * w <= b, inside)


# ------------------------------------------------------------ soft rows in the filter
def _box(n: int) -> tuple[np.ndarray, np.ndarray]:
    rb = RobotParams()
    z = np.zeros(n)
    return safety.wheel_box(z, z, rb.speed_max, rb.wheel_speed_max, rb.accel_max, 0.25, 0.05)


EMPTY = (np.zeros(0, np.intp), np.zeros((0, 2)), np.zeros(0))


def _filter_one(
    v: float, w: float, rows: tuple, soft: tuple, box: tuple | None = None
) -> tuple[float, float, bool]:
    """The filter's (v, omega, governed) for one robot requesting (v, w) (inside the box)."""
    box_a, box_b = _box(1) if box is None else box
    vv, ww, gov = safety.filter_command(
        np.array([v]),
        np.array([w]),
        np.array([v]),
        np.array([w]),
        *rows,
        box_a,
        box_b,
        0.21,
        soft=soft,
        max_rows=DEFAULT.safety.max_rows,
        max_soft=DEFAULT.reciprocal.max_rows,
        soft_turn_max=DEFAULT.reciprocal.turn_max,
    )
    return float(vv[0]), float(ww[0]), bool(gov[0])


def row(a0: float, a1: float, b: float) -> tuple:
    """One row a . (v, omega) <= b of robot 0."""
    return np.array([0]), np.array([[a0, a1]]), np.array([b])


def test_soft_rows_are_met_when_they_can_be() -> None:
    # request v = 0.02, omega = 0 (inside the wheel box); soft row v <= 0.01
    v, w, gov = _filter_one(0.02, 0.0, EMPTY, row(1.0, 0.0, 0.01))
    assert gov
    assert_allclose([v, w], [0.01, 0.0], atol=1e-12)


def test_soft_rows_are_loosened_by_the_first_slack_that_leaves_a_command() -> None:
    reach = RobotParams().accel_max * 0.05  # from rest the wheels reach |v| <= accel dt
    # soft row v >= reach + 0.01 is out of reach; loosened by the first slack (0.02 m/s)
    # it reads v >= reach - 0.01, which the wheels reach: the closest such command
    v, w, gov = _filter_one(0.0, 0.0, EMPTY, row(-1.0, 0.0, -(reach + 0.01)))
    assert safety.SOFT_SLACK[0] == 0.02
    assert gov
    assert_allclose([v, w], [reach - 0.01, 0.0], atol=1e-12)


def test_soft_rows_never_override_the_safety_rows() -> None:
    # safety row v <= 0.01; soft row v >= 0.45, beyond the largest slack (0.4 m/s): the
    # soft row goes and the answer is the safety-only QP's, v = 0.01
    v, w, gov = _filter_one(0.03, 0.0, row(1.0, 0.0, 0.01), row(-1.0, 0.0, -0.45))
    assert gov
    assert_allclose([v, w], [0.01, 0.0], atol=1e-12)


def test_soft_rows_never_ask_for_fast_turning() -> None:
    rb = RobotParams()
    # turning at 0.8 rad/s (wheels -0.1, +0.1): this tick omega can reach 0.32-1.28 rad/s
    prev = np.array([-0.1]), np.array([0.1])
    box = safety.wheel_box(*prev, rb.speed_max, rb.wheel_speed_max, 1.2, 0.25, 0.05)
    v, w, gov = _filter_one(0.0, 1.28, EMPTY, row(1.0, 0.0, -0.005), box)  # v <= -0.005
    assert gov
    assert_allclose([v, w], [-0.005, DEFAULT.reciprocal.turn_max], atol=1e-12)


# ------------------------------------------------------------------ slot reassignment
def test_swap_gain_hand_value() -> None:
    # robots at (0, 0) and (1, 0) with slots (1, 0) and (0, 0): each is 1 m from its slot
    # and 0 m from the other's, so exchanging saves 2 m^2
    xy = np.array([[0.0, 0.0], [1.0, 0.0]])
    gain = assign.swap_gain(xy, xy[::-1], np.array([0]), np.array([1]))
    assert_allclose(gain, [2.0])
    # in place: exchanging costs 2 m^2
    assert_allclose(assign.swap_gain(xy, xy, np.array([0]), np.array([1])), [-2.0])


def test_greedy_swaps_is_a_permutation_and_each_robot_swaps_once() -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        n = 8
        i, j = np.triu_indices(n, 1)
        gain = rng.normal(size=len(i))
        out = assign.greedy_swaps(np.arange(n), i, j, gain, 0.5)
        assert sorted(out) == list(range(n))
        moved = np.flatnonzero(out != np.arange(n))
        # every moved robot took the slot of a partner that took its own
        assert np.array_equal(out[out[moved]], moved)
        for r in moved:
            k = np.flatnonzero(((i == r) & (j == out[r])) | ((j == r) & (i == out[r])))
            assert gain[k[0]] > 0.5
    # nothing above the threshold: unchanged
    same = assign.greedy_swaps(np.arange(3), i[:3], j[:3], -np.ones(3), 0.0)
    assert np.array_equal(same, [0, 1, 2])


def _fleet(xy: np.ndarray, slot_xy: np.ndarray, group: np.ndarray) -> tuple:
    n = len(xy)
    ctrl = FleetController(preset("default"), RobotParams(), slot_xy - slot_xy.mean(0), group)
    state = FleetState(xy, np.zeros(n), np.zeros(n), np.zeros(n))
    slots = SlotTargets(slot_xy, np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(n), np.zeros(n))
    return ctrl, state, slots


def test_controller_exchanges_the_slots_of_swapped_members_only_within_a_formation() -> None:
    slot_xy = np.array([[0.0, 0.0], [0.8, 0.0], [0.4, 0.6]])
    xy = slot_xy[[1, 0, 2]] + 0.01  # robots 0 and 1 sit on each other's slots
    ctrl, state, slots = _fleet(xy, slot_xy, np.zeros(3, np.intp))
    mem = ctrl.initial_memory(state)
    _, mem, diag = ctrl.step(state, slots, empty_shapes(), mem, np.random.default_rng(0))
    assert diag.slot_index is not None
    assert list(diag.slot_index) == [1, 0, 2]
    # the next tick keeps the exchange (no swapping back)
    _, mem, diag = ctrl.step(state, slots, empty_shapes(), mem, np.random.default_rng(0))
    assert diag.slot_index is not None and list(diag.slot_index) == [1, 0, 2]
    # robots of two formations never exchange
    ctrl, state, slots = _fleet(xy, slot_xy, np.array([0, 1, 1]))
    _, _, diag = ctrl.step(
        state, slots, empty_shapes(), ctrl.initial_memory(state), np.random.default_rng(0)
    )
    assert diag.slot_index is not None and list(diag.slot_index) == [0, 1, 2]


def test_controller_keeps_slots_of_a_formation_in_place() -> None:
    slot_xy = np.array([[0.0, 0.0], [0.8, 0.0], [0.4, 0.6], [0.4, -0.6]])
    rng = np.random.default_rng(1)
    xy = slot_xy + rng.uniform(-0.15, 0.15, slot_xy.shape)
    ctrl, state, slots = _fleet(xy, slot_xy, np.zeros(4, np.intp))
    _, _, diag = ctrl.step(
        state, slots, empty_shapes(), ctrl.initial_memory(state), np.random.default_rng(0)
    )
    assert diag.slot_index is not None and list(diag.slot_index) == [0, 1, 2, 3]
