"""The separation rule (rules.separation): hand values, the numpy reference, and two
robots left 5 mm apart moving apart under the default controller."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal

from formation_control.control.fleet import FleetController
from formation_control.geometry import clearance, empty_shapes, rect_vertices
from formation_control.model import DEFAULT, ControllerParams, RobotParams
from formation_control.model.state import FleetState, SlotTargets
from formation_control.rules.separation import separation_rows
from formation_control.sim.noise import IDEAL
from formation_control.sim.plant import DiffDrivePlant
from numpy_ref import safety

EI = np.zeros(0, np.intp)
E2 = np.zeros((0, 2))

# robot 0 at the origin heading +x, robot 1 at (0.31, 0) heading +y; the pair (0, 1) is
# 10 mm apart along x, the pair (0, 2) 20 mm apart
XY = np.array([[0.0, 0.0], [0.31, 0.0], [0.0, 0.32]])
HEADING = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
PAIR = (
    np.array([0, 0], np.intp),
    np.array([1, 2], np.intp),
    np.array([0.01, 0.02]),
    np.array([[-1.0, 0.0], [0.0, -1.0]]),  # from j's body towards i's
    np.array([[0.15, 0.0], [0.0, 0.15]]),  # nearest points on i
    np.array([[0.16, 0.0], [0.0, 0.17]]),  # nearest points on j
)


def test_hand_values() -> None:
    soft = (np.array([2], np.intp), np.array([[0.5, -0.5]]), np.array([0.3]))
    who, a, b = separation_rows(XY, HEADING, *PAIR, 0.1, 0.015, 2.0, *soft)
    # the soft rows so far come first; then the one near pair (10 mm < 15 mm), for i
    # then for j; the 20 mm pair gives none
    assert_array_equal(who, [2, 0, 1])
    # robot 0: r = (0.15 + 0.1, 0) from the axle, n = (-1, 0): a = (-(h.n), -(r x n))
    # = (1, 0), so v <= -2 (0.015 - 0.01) = -0.01 m/s: it backs away at 1 cm/s
    # robot 1: r = (0.16 - 0.31, 0) + 0.1 (0, 1) = (-0.15, 0.1), n = (1, 0):
    # a = (0, -(-0.15 * 0 - 0.1 * 1)) = (0, 0.1), so omega <= -0.1 rad/s, which moves
    # its contact point at omega (-0.1, -0.15) = (0.01, 0.015) m/s, away from robot 0
    assert_allclose(a, [[0.5, -0.5], [1.0, 0.0], [0.0, 0.1]], rtol=0, atol=1e-15)
    assert_allclose(b, [0.3, -0.01, -0.01], rtol=0, atol=1e-15)


def test_no_near_pair_returns_the_soft_rows_unchanged() -> None:
    soft = (np.array([1], np.intp), np.array([[1.0, 2.0]]), np.array([0.1]))
    got = separation_rows(XY, HEADING, *PAIR, 0.1, 0.01, 2.0, *soft)
    assert all(g is s for g, s in zip(got, soft, strict=True))
    assert safety.separation_rows(XY, HEADING, *PAIR, 0.1, 0.01, 2.0, None) is None


def test_matches_numpy_on_random_pairs() -> None:
    rng = np.random.default_rng(3)
    n, k = 12, 40
    xy = rng.uniform(-1, 1, (n, 2))
    ang = rng.uniform(-np.pi, np.pi, n)
    heading = np.stack([np.cos(ang), np.sin(ang)], 1)
    i = rng.integers(0, n, k).astype(np.intp)
    j = ((i + 1 + rng.integers(0, n - 1, k)) % n).astype(np.intp)
    nang = rng.uniform(-np.pi, np.pi, k)
    normal = np.stack([np.cos(nang), np.sin(nang)], 1)
    pair = (
        i,
        j,
        rng.uniform(-0.01, 0.05, k),
        normal,
        rng.normal(size=(k, 2)),
        rng.normal(size=(k, 2)),
    )
    for soft in ((EI, E2, np.zeros(0)), (np.array([3], np.intp), np.ones((1, 2)), np.ones(1))):
        got = separation_rows(xy, heading, *pair, 0.07, 0.015, 3.0, *soft)
        want = safety.separation_rows(xy, heading, *pair, 0.07, 0.015, 3.0, soft)
        assert want is not None
        assert_array_equal(got[0], want[0])
        assert_allclose(got[1], want[1], rtol=0, atol=1e-12)
        assert_allclose(got[2], want[2], rtol=0, atol=1e-12)
        assert got[0].shape[0] == soft[0].shape[0] + 2 * int((pair[2] < 0.015).sum())


def _standing_pair(params: ControllerParams, gap: float, ticks: int) -> list[float]:
    """Robot 0 behind robot 1, ``gap`` (m) apart, both heading +x; robot 1 keeps its slot
    where it stands, robot 0's slot lies 0.3 m ahead of robot 1 (its attraction pushes
    it into robot 1). The controller and an ideal plant run ``ticks`` ticks. Returns the
    clearance after each."""
    robot = RobotParams()
    xy = np.array([[0.0, 0.0], [robot.length + gap, 0.0]])
    ctrl = FleetController(params, robot, xy - xy.mean(0), np.zeros(2, np.intp), (0, 1))
    plant = DiffDrivePlant(robot, IDEAL)
    state = FleetState(xy, np.zeros(2), np.zeros(2), np.zeros(2))
    slot_xy = np.array([xy[1] + (0.3, 0.0), xy[1]])
    slots = SlotTargets(slot_xy, np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2), np.zeros(2))
    mem, rng = ctrl.initial_memory(state), np.random.default_rng(0)
    left, right = np.zeros(2), np.zeros(2)
    gaps = []
    for _ in range(ticks):
        cmd, mem, _ = ctrl.step(state, slots, empty_shapes(), mem, rng)
        assert np.isfinite(cmd.left).all() and np.isfinite(cmd.right).all()
        state, left, right = plant.step(state, cmd.left, cmd.right, left, right, 0.05, rng)
        body = rect_vertices(state.xy, state.theta, robot.length, robot.width)
        gaps.append(float(clearance(body[:1], 0.0, body[1:], 0.0)[0][0]))
    return gaps


def test_two_robots_left_5_mm_apart_move_apart() -> None:
    assert DEFAULT.safety.separation_depth == 0.02
    # without the contact barrier (which would push them apart on its own)
    params = DEFAULT.replace(**{"contact.gain": 0.0})
    gaps = _standing_pair(params, 0.005, 40)
    # each robot moves apart at 2 (0.02 - 0.005) = 0.03 m/s for a 0.05 s tick: 8 mm
    # after one tick, then the gap left to 20 mm shrinks by 1 - 2 x 2 x 0.05 = 0.8 a tick
    assert abs(gaps[0] - 0.008) < 1e-6
    assert abs((0.02 - gaps[1]) / (0.02 - gaps[0]) - 0.8) < 0.01
    assert all(b >= a - 1e-12 for a, b in zip(gaps, gaps[1:], strict=False))
    assert 0.0199 < gaps[-1] <= 0.02 + 1e-9
    # without the rule the safety rows hold robot 0 where it is pushed: 5 mm
    held = _standing_pair(params.replace(**{"safety.separation_depth": 0.0}), 0.005, 40)
    assert max(abs(g - 0.005) for g in held) < 1e-6
