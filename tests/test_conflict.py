"""Tests for formation_control.conflict (eqs. 9-10, side choice) and a symmetric deadlock
trap run through the whole paper controller."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from formation_control import geometry
from formation_control import model as params
from formation_control.control.fleet import FleetController
from formation_control.model.state import FleetState, SlotTargets
from formation_control.sim.plant import integrate_unicycle
from numpy_ref import conflict

PROP = settings(max_examples=60, deadline=None)

AWAY, FORCE_EPS, PROGRESS_EPS = 0.10, 0.003, 0.05


# ============================================================== eq. 9: deadlock detection


@pytest.mark.parametrize(
    ("far", "weak", "window_full", "slow"), list(itertools.product([False, True], repeat=4))
)
def test_deadlock_mask_truth_table(far: bool, weak: bool, window_full: bool, slow: bool) -> None:
    error = 0.5 if far else 0.05
    force = 0.001 if weak else 0.1
    progress = 0.01 if slow else 0.2
    got = conflict.deadlock_mask(
        np.array([force]),
        np.array([error]),
        np.array([progress]),
        window_full,
        AWAY,
        FORCE_EPS,
        PROGRESS_EPS,
    )
    # stuck = far from the slot AND (no force OR (window full AND no progress))
    expected = far and (weak or (window_full and slow))
    assert got.dtype == np.bool_ and got.shape == (1,)
    assert bool(got[0]) is expected


def test_deadlock_mask_thresholds_and_vectorisation() -> None:
    # exactly at the thresholds: error >= away counts as far, force < eps and progress < eps
    # are strict
    force = np.array([0.003, 0.0029, 0.1, 0.1, 0.0])
    error = np.array([0.10, 0.10, 0.10, 0.10, 0.0999])
    progress = np.array([1.0, 1.0, 0.05, 0.0499, 0.0])
    got = conflict.deadlock_mask(force, error, progress, True, AWAY, FORCE_EPS, PROGRESS_EPS)
    assert got.tolist() == [False, True, False, True, False]


# ============================================================ eq. 9: random disturbance


@PROP
@given(
    n=st.integers(1, 50),
    tau=st.one_of(st.just(0.0), st.floats(1e-6, 5.0)),  # (norm() of 1e-200 underflows)
    seed=st.integers(0, 2**32 - 1),
)
def test_random_disturbance_has_norm_tau(n: int, tau: float, seed: int) -> None:
    f = conflict.random_disturbance(n, tau, np.random.default_rng(seed))
    assert f.shape == (n, 2)
    assert_allclose(np.linalg.norm(f, axis=1), tau, rtol=1e-12, atol=0)


def test_random_disturbance_reproducible_and_seed_dependent() -> None:
    a = conflict.random_disturbance(8, 0.02, np.random.default_rng(42))
    b = conflict.random_disturbance(8, 0.02, np.random.default_rng(42))
    c = conflict.random_disturbance(8, 0.02, np.random.default_rng(43))
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)
    # successive draws from one generator differ too
    rng = np.random.default_rng(42)
    d1 = conflict.random_disturbance(8, 0.02, rng)
    d2 = conflict.random_disturbance(8, 0.02, rng)
    assert np.array_equal(d1, a) and not np.allclose(d1, d2)


def test_random_disturbance_directions_are_uniform() -> None:
    n = 200_000
    f = conflict.random_disturbance(n, 1.0, np.random.default_rng(7))
    # the mean of n uniform unit vectors has standard deviation 1/sqrt(2n) ~ 0.0016 per axis
    assert np.linalg.norm(f.mean(axis=0)) < 0.01
    # and every quadrant gets about a quarter of the draws
    ang = np.arctan2(f[:, 1], f[:, 0])
    counts = np.histogram(ang, bins=4, range=(-np.pi, np.pi))[0]
    assert np.all(np.abs(counts / n - 0.25) < 0.01)


# ========================================================= eq. 10: repulsion feedback


def test_repulsion_feedback_active_only_when_growing() -> None:
    prev = np.array([[0.1, 0.0], [0.1, 0.0], [0.0, 0.3], [0.0, 0.0]])
    now = np.array([[0.2, 0.0], [0.05, 0.0], [0.3, 0.0], [0.0, 0.0]])
    term, active = conflict.repulsion_feedback(now, prev, 2.0)
    # robot 0 grows 0.1 -> 0.2: term = 2 * (0.2 - 0.1, 0) = (0.2, 0)
    # robot 1 shrinks: off; robot 2: same magnitude 0.3, direction turned: not growing, off
    # robot 3: zero stays zero: off
    assert active.tolist() == [True, False, False, False]
    assert_allclose(term, [[0.2, 0.0], [0, 0], [0, 0], [0, 0]], atol=1e-15)


@PROP
@given(seed=st.integers(0, 2**32 - 1), kp=st.floats(0.0, 10.0), n=st.integers(1, 10))
def test_repulsion_feedback_term_is_kp_times_change(seed: int, kp: float, n: int) -> None:
    rng = np.random.default_rng(seed)
    now, prev = rng.normal(size=(n, 2)), rng.normal(size=(n, 2))
    term, active = conflict.repulsion_feedback(now, prev, kp)
    grow = np.linalg.norm(now, axis=1) > np.linalg.norm(prev, axis=1)
    assert np.array_equal(active, grow & (kp > 0))
    assert np.array_equal(term[active], kp * (now[active] - prev[active]))
    assert np.array_equal(term[~active], np.zeros((int((~active).sum()), 2)))


def test_repulsion_feedback_not_triggered_by_round_off() -> None:
    # two consecutive F^ip of the default controller for robots whose bodies overlap (the
    # barrier magnitude is 2e-4 (1/1e-3 - 1/0.03) = 0.19333 N both times; only the normal
    # turned). |now|^2 - |prev|^2 = +6.9e-18: pure round-off, yet the term switches on.
    prev = np.array([[-0.025886950850196346, -0.19159238908019624]])
    now = np.array([[-0.03298809372777522, -0.19049819802293486]])
    assert_allclose(np.linalg.norm(now), np.linalg.norm(prev), rtol=1e-15)
    term, active = conflict.repulsion_feedback(now, prev, 2.0)
    assert not active[0]
    assert np.array_equal(term, np.zeros((1, 2)))


def test_repulsion_feedback_off_when_kp_zero() -> None:
    term, active = conflict.repulsion_feedback(np.array([[1.0, 1.0]]), np.zeros((1, 2)), 0.0)
    assert not active.any()
    assert np.array_equal(term, np.zeros((1, 2)))


# ============================================================================ choose_side


def side_of(xy, goal, centroid, near=True, prev=0):
    """choose_side for one robot whose obstacle is a circle around ``centroid``."""
    xy, centroid = np.array([xy], float), np.array([centroid], float)
    normal = (xy - centroid) / np.linalg.norm(xy - centroid)
    return int(
        conflict.choose_side(
            xy,
            np.array([goal], float),
            centroid,
            normal,
            np.array([near]),
            np.array([prev], np.int8),
        )[0]
    )


def tangent(xy, centroid, side):
    n = (np.array(xy, float) - centroid) / np.linalg.norm(np.array(xy, float) - centroid)
    return side * np.array([-n[1], n[0]])


def test_choose_side_left_robot_circulates_on_the_left() -> None:
    # going +x, the obstacle at the origin, the robot behind it and to the left (y > 0)
    xy, centroid = (-1.0, 0.5), np.zeros(2)
    side = side_of(xy, (1.0, 0.0), centroid)
    # normal n = (-0.894, 0.447), J n = (-0.447, -0.894): points right, so side = -1
    assert side == -1
    assert tangent(xy, centroid, side)[1] > 0  # the tangent points left (+y)


def test_choose_side_right_robot_mirrored() -> None:
    xy, centroid = (-1.0, -0.5), np.zeros(2)
    side = side_of(xy, (1.0, 0.0), centroid)
    assert side == 1
    assert tangent(xy, centroid, side)[1] < 0  # the tangent points right (-y)


@pytest.mark.parametrize("goal_angle", [0.0, 0.8, 2.0, -2.5])
def test_choose_side_rotated_goal(goal_angle: float) -> None:
    # the same two robots in a frame rotated with the goal direction
    c, s = np.cos(goal_angle), np.sin(goal_angle)
    rot = np.array([[c, -s], [s, c]])
    goal = rot @ [1.0, 0.0]
    left = rot @ [-1.0, 0.3]
    right = rot @ [-1.0, -0.3]
    jg = np.array([-goal[1], goal[0]])  # the left direction
    for xy, sign in ((left, 1), (right, -1)):
        side = side_of(xy, goal, np.zeros(2))
        assert side in (-1, 1)
        assert sign * tangent(xy, np.zeros(2), side) @ jg > 0


def test_choose_side_dead_centre_takes_plus_one() -> None:
    assert side_of((-1.0, 0.0), (1.0, 0.0), np.zeros(2)) == 1
    assert side_of((-1.0, 0.019), (1.0, 0.0), np.zeros(2)) == 1  # |lateral| < tie = 0.02
    assert side_of((-1.0, -0.019), (1.0, 0.0), np.zeros(2)) == 1
    assert side_of((-1.0, 0.021), (1.0, 0.0), np.zeros(2)) == -1  # outside the tie band


def test_choose_side_memory_kept_while_near_and_reset_when_not() -> None:
    # the robot is now on the right (fresh choice +1) but chose -1 earlier: kept while near
    assert side_of((-1.0, -0.5), (1.0, 0.0), np.zeros(2), near=True, prev=-1) == -1
    assert side_of((-1.0, 0.5), (1.0, 0.0), np.zeros(2), near=True, prev=1) == 1
    # not near: reset to 0, whatever was kept
    assert side_of((-1.0, -0.5), (1.0, 0.0), np.zeros(2), near=False, prev=-1) == 0
    assert side_of((-1.0, -0.5), (1.0, 0.0), np.zeros(2), near=False, prev=0) == 0
    # near again without memory: a fresh choice
    assert side_of((-1.0, -0.5), (1.0, 0.0), np.zeros(2), near=True, prev=0) == 1


def test_choose_side_vectorised() -> None:
    xy = np.array([[-1.0, 0.5], [-1.0, -0.5], [-1.0, 0.0], [-1.0, 0.5]])
    normal = xy / np.linalg.norm(xy, axis=1)[:, None]
    out = conflict.choose_side(
        xy,
        np.tile([1.0, 0.0], (4, 1)),
        np.zeros((4, 2)),
        normal,
        np.array([True, True, True, False]),
        np.zeros(4, np.int8),
    )
    assert out.dtype == np.int8
    assert out.tolist() == [-1, 1, 1, 0]


# =========================================== integration: a symmetric trap (paper preset)
#
# One robot at the origin heading +x, its slot fixed at (0.8, 0) with zero velocity, and a
# disc of radius 0.1 centred at (0.45, 0) between them. The robot's front face is at
# x = 0.15, so its body clearance to the disc is c = 0.45 - 0.1 - 0.15 = 0.2 m. With the
# paper's gains and influence d0 = 1.0 m:
#   eq. 1: F_ir = I1 * 0.8 = 0.15 * 0.8 = 0.12 N along +x
#   eq. 3: F_ik = I3 * (d0 - c) = 0.15 * (1.0 - 0.2) = 0.12 N along -x
# The resultant is zero: the local minimum of the potential field, a deadlock by eq. 9.


def trap(tau: float, kp: float):
    p = params.PAPER.replace(obstacles={"influence": 1.0}, conflict={"tau": tau, "kp": kp})
    ctrl = FleetController(p, params.RobotParams(), np.zeros((1, 2)))
    obstacle = geometry.circle([0.45, 0.0], 0.1)
    slot = SlotTargets(
        np.array([[0.8, 0.0]]), np.zeros((1, 2)), np.zeros((1, 2)), np.zeros(1), np.zeros(1)
    )
    state = FleetState.at_rest(np.zeros((1, 2)), np.zeros(1))
    return ctrl, obstacle, slot, state


def run_trap(tau: float, kp: float, ticks: int, seed: int = 0):
    ctrl, obstacle, slot, state = trap(tau, kp)
    # the paper preset: eq. 1 as printed, no default-controller extras
    p = ctrl.params
    assert not p.attraction.vector_pd and not p.relaxation.enabled
    assert p.escape.gain == 0 and p.contact.gain == 0
    assert not p.safety.enabled
    mem = ctrl.initial_memory(state)
    rng = np.random.default_rng(seed)
    states, diags = [], []
    for _ in range(ticks):
        cmd, mem, diag = ctrl.step(state, slot, obstacle, mem, rng)
        xy, th = integrate_unicycle(state.xy, state.theta, cmd.v, cmd.omega, ctrl.params.dt)
        state = FleetState(xy, th, cmd.v, cmd.omega)
        states.append(state)
        diags.append(diag)
    return ctrl, states, diags


def test_trap_forces_balance_by_hand() -> None:
    _, states, diags = run_trap(tau=0.0, kp=0.0, ticks=1)
    d = diags[0]
    assert_allclose(d.attraction, [[0.12, 0.0]], atol=1e-12)
    assert_allclose(d.obstacle, [[-0.12, 0.0]], atol=1e-12)
    assert_allclose(d.total, [[0.0, 0.0]], atol=1e-12)
    assert d.deadlocked[0] and d.new_deadlocks[0]


def test_trap_without_disturbance_stays_deadlocked() -> None:
    ctrl, states, diags = run_trap(tau=0.0, kp=0.0, ticks=120)
    xy = np.array([s.xy[0] for s in states])
    # the robot does not move (a few 1e-17 m of round-off) and never gets to its slot
    assert np.max(np.linalg.norm(xy, axis=1)) < 1e-9
    assert all(d.deadlocked[0] for d in diags)
    # one deadlock event (the first tick), no disturbance ever
    assert sum(int(d.new_deadlocks[0]) for d in diags) == 1
    assert all(np.array_equal(d.disturbance, np.zeros((1, 2))) for d in diags)


def test_trap_with_feedback_detected_by_the_progress_window() -> None:
    # with the paper's kp = 2 the first tick sees the repulsion jump from 0 to 0.12 N: eq. 10
    # adds kp * (0.12 - 0) = 0.24 N backwards, the resultant is not zero and the force rule
    # does not fire. The robot rocks back and settles into the same trap; once the 2 s window
    # is full, the progress rule (moved < 0.05 m over the window) flags it for good.
    ctrl, states, diags = run_trap(tau=0.0, kp=2.0, ticks=200)
    window = ctrl.params.window_steps
    assert window == 40
    assert_allclose(diags[0].feedback, [[-0.24, 0.0]], atol=1e-12)
    assert not diags[0].deadlocked[0]
    assert all(d.deadlocked[0] for d in diags[window:])
    xy = np.array([s.xy[0] for s in states])
    assert np.max(np.abs(xy[:, 0])) < 0.05  # it never gets past the trap
    assert np.max(np.linalg.norm(xy - [0.8, 0.0], axis=1)) > 0.75


def test_trap_with_disturbance_applies_tau() -> None:
    tau = 0.02
    ctrl, states, diags = run_trap(tau=tau, kp=0.0, ticks=120, seed=5)
    d0 = diags[0]
    assert d0.deadlocked[0] and d0.new_deadlocks[0]
    # the first draw is exactly eq. 9 on the controller's generator: tau * g(i)
    expected = conflict.random_disturbance(1, tau, np.random.default_rng(5))
    assert_allclose(d0.disturbance, expected, atol=0)
    assert_allclose(np.linalg.norm(d0.disturbance), tau, rtol=1e-12)
    assert_allclose(d0.total, d0.disturbance, atol=1e-12)  # the rest balances to zero
    # the draw is held for conflict.hold = 1 s (20 ticks)
    hold = round(ctrl.params.conflict.hold / ctrl.params.dt)
    for d in diags[1 : hold - 1]:
        assert np.array_equal(d.disturbance, d0.disturbance)
    # every non-zero disturbance has magnitude tau, and a later draw differs from the first
    applied = [d.disturbance[0] for d in diags if np.any(d.disturbance)]
    assert_allclose(np.linalg.norm(applied, axis=1), tau, rtol=1e-12)
    assert any(not np.allclose(a, d0.disturbance[0]) for a in applied)
    # the robot is pushed out of the balance point (without tau it stays within 1e-9 m)
    xy = np.array([s.xy[0] for s in states])
    assert np.max(np.linalg.norm(xy, axis=1)) > 1e-3


def test_trap_run_is_reproducible_with_the_same_seed() -> None:
    _, s1, _ = run_trap(tau=0.02, kp=0.0, ticks=60, seed=11)
    _, s2, _ = run_trap(tau=0.02, kp=0.0, ticks=60, seed=11)
    _, s3, _ = run_trap(tau=0.02, kp=0.0, ticks=60, seed=12)
    assert np.array_equal(s1[-1].xy, s2[-1].xy)
    assert not np.allclose(s1[-1].xy, s3[-1].xy)
