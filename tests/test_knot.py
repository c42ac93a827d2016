"""The default controller's knot back-off: who yields, and the command it gets."""

from __future__ import annotations

import dataclasses

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from formation_control.control.fleet import FleetController
from formation_control.geometry import empty_shapes
from formation_control.model import DEFAULT, RobotParams, preset
from formation_control.model.state import FleetState, SlotTargets
from numpy_ref import conflict

TOUCH = DEFAULT.knot.touch


def test_knot_yield_hand_example() -> None:
    # knot {0, 1, 2} (0-1 at 2 cm, 1-2 at 3 cm; 0-2 at 10 cm do not touch), robot 3 is
    # not pinned; knot {4, 5}; robot 6 pinned but alone. The lowest of each knot yields.
    pinned = np.array([1, 1, 1, 0, 1, 1, 1], bool)
    i = np.array([0, 1, 0, 2, 5])
    j = np.array([1, 2, 2, 3, 4])
    clear = np.array([0.02, 0.03, 0.10, 0.01, 0.05])
    yields = conflict.knot_yield(pinned, i, j, clear, TOUCH)
    assert np.flatnonzero(yields).tolist() == [0, 4]
    # beyond knot.touch nobody is in a knot
    far = np.full(5, TOUCH)
    assert not conflict.knot_yield(pinned, i, j, far, TOUCH).any()


@settings(max_examples=100, deadline=None)
@given(
    n=st.integers(2, 12),
    seed=st.integers(0, 2**32 - 1),
)
def test_every_knot_opens_at_its_lowest_robot(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    pinned = rng.uniform(size=n) < 0.7
    i, j = np.triu_indices(n, 1)
    clear = rng.uniform(0.0, 0.12, len(i))
    yields = conflict.knot_yield(pinned, i, j, clear, TOUCH)
    touch = pinned[i] & pinned[j] & (clear < TOUCH)
    graph = coo_matrix((np.ones(touch.sum()), (i[touch], j[touch])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    for comp in np.unique(label):
        members = np.flatnonzero(label == comp)
        if len(members) < 2:
            assert not yields[members].any()  # alone: not a knot
        else:
            assert yields[members.min()]  # every knot opens somewhere
    assert not yields[~pinned].any()
    # a yielding robot has no touching pinned partner of lower index
    assert not yields[np.maximum(i, j)[touch]].any()


def _nose_to_nose(group: np.ndarray) -> tuple:
    """Robots 0 and 1 face each other 2 cm apart, each with its slot 3 m beyond the
    other, stopped, stuck for a full window, and due to draw an eq. 9 disturbance."""
    params = preset("default")
    robot = RobotParams()
    xy = np.array([[0.0, 0.0], [robot.length + 0.02, 0.0]])
    slot_xy = np.array([[3.0, 0.0], [-3.0, 0.0]])
    ctrl = FleetController(params, robot, np.zeros((2, 2)), group)
    state = FleetState(xy, np.array([0.0, np.pi]), np.zeros(2), np.zeros(2))
    slots = SlotTargets(slot_xy, np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2), np.zeros(2))
    mem = ctrl.initial_memory(state)
    mem = dataclasses.replace(mem, filled=mem.history.shape[0])  # no progress in the window
    return ctrl, state, slots, mem


def test_the_lower_robot_of_a_knot_backs_straight_off() -> None:
    ctrl, state, slots, mem = _nose_to_nose(np.array([0, 1]))
    cmd, mem, diag = ctrl.step(state, slots, empty_shapes(), mem, np.random.default_rng(0))
    assert diag.deadlocked.all()
    assert mem.backoff is not None
    assert mem.backoff.tolist() == [ctrl.params.knot.hold, 0.0]
    # robot 0 reverses (as fast as one tick's acceleration allows), without turning
    dv = ctrl.robot.accel_max * ctrl.params.dt
    assert -dv - 1e-12 <= cmd.v[0] < 0.0
    assert abs(cmd.omega[0]) < 1e-12
    # the next tick keeps backing off, one tick less to go
    _, mem2, _ = ctrl.step(state, slots, empty_shapes(), mem, np.random.default_rng(0))
    assert mem2.backoff is not None
    assert abs(mem2.backoff[0] - (ctrl.params.knot.hold - ctrl.params.dt)) < 1e-12


def test_members_of_one_formation_do_not_back_off() -> None:
    ctrl, state, slots, mem = _nose_to_nose(np.array([0, 0]))
    _, mem, _ = ctrl.step(state, slots, empty_shapes(), mem, np.random.default_rng(0))
    assert mem.backoff is not None and not mem.backoff.any()


def test_back_off_switched_off_keeps_no_timer() -> None:
    ctrl, state, slots, mem = _nose_to_nose(np.array([0, 1]))
    ctrl = dataclasses.replace(ctrl, params=ctrl.params.replace(**{"knot.speed": 0.0}))
    _, mem, _ = ctrl.step(state, slots, empty_shapes(), mem, np.random.default_rng(0))
    assert mem.backoff is None


def _turn_beside_a_neighbour(group: np.ndarray) -> float:
    """Fastest turn (rad/s) robot 0 is commanded over 2 s while robot 1 sits 5 cm to its
    side and robot 0's slot lies behind it (it wants to turn round)."""
    from formation_control.sim.noise import IDEAL
    from formation_control.sim.plant import DiffDrivePlant

    robot = RobotParams()
    xy = np.array([[0.0, 0.0], [0.0, robot.width + 0.05]])
    slot_xy = np.array([[-2.0, -0.3], [0.0, robot.width + 0.05]])
    ctrl = FleetController(preset("default"), robot, np.zeros((2, 2)), group)
    plant = DiffDrivePlant(robot, IDEAL)
    state = FleetState(xy, np.zeros(2), np.zeros(2), np.zeros(2))
    slots = SlotTargets(slot_xy, np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2), np.zeros(2))
    mem, rng = ctrl.initial_memory(state), np.random.default_rng(0)
    left, right, fastest = np.zeros(2), np.zeros(2), 0.0
    for _ in range(40):
        near = np.linalg.norm(state.xy[1] - state.xy[0]) < robot.width + DEFAULT.crowd.reach
        cmd, mem, _ = ctrl.step(state, slots, empty_shapes(), mem, rng)
        if near:
            fastest = max(fastest, abs(float(cmd.omega[0])))
        state, left, right = plant.step(state, cmd.left, cmd.right, left, right, 0.05, rng)
    return fastest


def test_one_neighbour_of_another_formation_caps_the_turn() -> None:
    robot = RobotParams()
    cap = DEFAULT.crowd.turn / (robot.half_diagonal + DEFAULT.dynamics.lever_arm)
    assert _turn_beside_a_neighbour(np.array([0, 1])) <= cap + 1e-9
    # the same request beside a member of its own formation turns faster: the cap binds
    assert _turn_beside_a_neighbour(np.array([0, 0])) > cap + 0.1
