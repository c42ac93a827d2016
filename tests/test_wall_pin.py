"""The default controller's wall-pin escape: the rule's functions by hand, and a robot
pinned inside the safety filter's reserve, turned into a wall, getting free."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from formation_control import geometry
from formation_control.control.fleet import FleetController
from formation_control.formation.leader import PolylineLeader
from formation_control.model import DEFAULT as PRESET
from formation_control.model import RobotParams
from formation_control.model.state import FleetState
from formation_control.rules.wall_pin import escape_command, escape_time, filter_clearance
from formation_control.sim import metrics
from formation_control.sim.noise import noise_model
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import simulate
from reference_controller import ReferenceController

ON = PRESET.replace(**{"pin.speed": 0.05, "pin.slack": 0.01})
"""The default preset with the wall-pin escape switched on (no preset switches it on)."""
PIN = ON.pin
RESERVE = ON.safety.obstacle_reserve


def _unit(deg: float) -> tuple[float, float]:
    return math.cos(math.radians(deg)), math.sin(math.radians(deg))


# ---------------------------------------------------------------------- the rule by hand


def test_escape_command_backs_away_then_turns_the_nose_away() -> None:
    # wall below (normal +y); heading 2 degrees into it: h . n = sin(-2 deg) < 0
    hx, hy = _unit(-2.0)
    args = (hx, hy, 0.0, 1.0, 0.05, 0.3, 0.1)
    assert escape_command(2.0, 1.5, *args) == (-0.05, 0.0)  # 2.0 s > turn: reverse
    # turn phase: (J h) . n = hx > 0, so the nose turns counter-clockwise (away)
    assert escape_command(1.5, 1.5, *args) == (0.0, 0.3)
    assert escape_command(0.05, 1.5, *args) == (0.0, 0.3)
    # heading already 10 degrees away from the face: sin(10 deg) = 0.174 >= sin(0.1)
    hx, hy = _unit(10.0)
    assert escape_command(1.0, 1.5, hx, hy, 0.0, 1.0, 0.05, 0.3, 0.1) == (0.0, 0.0)
    # rear towards the wall (heading 178 deg, h . n = sin 2 deg > 0): forward is free,
    # and the nose turns clockwise ((J h) . n = cos 178 deg < 0), towards 170 deg
    hx, hy = _unit(178.0)
    assert escape_command(2.0, 1.5, hx, hy, 0.0, 1.0, 0.05, 0.3, 0.1) == (0.05, 0.0)
    assert escape_command(1.0, 1.5, hx, hy, 0.0, 1.0, 0.05, 0.3, 0.1) == (0.0, -0.3)


def test_escape_time_starts_only_for_robots_pinned_by_an_obstacle() -> None:
    # every robot heads 2 degrees into the face of its nearest obstacle (normal +y)
    # 0: pinned at 0.04 m and draws -> back + turn; 1: the same without a draw, its
    # previous timer 0.3 s runs down by dt; 2: pinned but 0.2 m from the obstacle;
    # 3: last command not still (0.05 m/s); 4: backing out of a knot; 5: its escape
    # still running (1.0 s left) when it draws: not restarted; 6: not stuck
    n = 7
    stuck = np.array([1, 1, 1, 1, 1, 1, 0], bool)
    draw = np.array([1, 0, 1, 1, 1, 1, 1], bool)
    v = np.array([0.0, 0.0, 0.0, 0.05, 0.0, 0.0, 0.0])
    omega = np.zeros(n)
    knot_left = np.array([0.0, 0.0, 0.0, 0.0, 1.2, 0.0, 0.0])
    prev = np.array([0.0, 0.3, 0.0, 0.0, 0.0, 1.0, 0.0])
    clear = np.array(
        [[0.5, 0.04], [0.04, 0.9], [0.2, 0.3], [0.04, 1], [0.04, 1], [0.04, 1], [0.04, 1]]
    )
    heading = np.tile(_unit(-2.0), (n, 1))
    normal = np.tile([0.0, 1.0], (n, 2, 1))
    consts = (0.05, 0.06, 0.01, 1.0, 1.5, 0.01, 0.05, 0.35)
    got = escape_time(stuck, draw, v, omega, knot_left, prev, clear, heading, normal, *consts)
    np.testing.assert_allclose(got, [2.5, 0.25, 0.0, 0.0, 0.0, 0.95, 0.0], atol=1e-15)
    # 0.069 m < 0.06 + 0.01 is still pinned by the obstacle, 0.071 m is not
    near = np.array([[0.069], [0.071]])
    two = np.ones(2, bool)
    z = np.zeros(2)
    h2, n2 = heading[:2], normal[:2, :1]
    got = escape_time(two, two, z, z, z, z, near, h2, n2, *consts)
    assert got.tolist() == [2.5, 0.0]
    # no obstacles: nobody escapes
    none = np.zeros((2, 0))
    got = escape_time(two, two, z, z, z, z, none, h2, np.zeros((2, 0, 2)), *consts)
    assert got.tolist() == [0.0, 0.0]


def test_escape_time_needs_the_nose_turned_a_little_into_the_nearest_face() -> None:
    # pin.heading 0.35 rad (20.05 deg): h . n = sin(angle of the heading to the face)
    # 0: 2 deg into the face; 1: 20 deg; 2: 21 deg; 3: almost facing it (89 deg); 4: parallel
    # (0 deg: h . n = 0, pinned); 5: nose 2 deg away from it (the filter lets it drive);
    # 6: 2 deg into its far obstacle (k = 1) but nose away from the nearest (k = 0)
    angles = [-2.0, -20.0, -21.0, -89.0, 0.0, 2.0, 2.0]
    n = len(angles)
    heading = np.array([_unit(a) for a in angles])
    normal = np.tile([0.0, 1.0], (n, 2, 1))
    normal[6, 1] = [0.0, -1.0]
    clear = np.tile([0.04, 0.05], (n, 1))
    one, z = np.ones(n, bool), np.zeros(n)
    consts = (0.05, 0.06, 0.01, 1.0, 1.5, 0.01, 0.05, 0.35)
    got = escape_time(one, one, z, z, z, z, clear, heading, normal, *consts)
    assert got.tolist() == [2.5, 2.5, 0.0, 0.0, 2.5, 0.0, 0.0]
    # pin.heading at its bound (1.5708 rad, about pi / 2): facing the wall counts too
    wide = consts[:-1] + (1.5708,)
    got = escape_time(one, one, z, z, z, z, clear, heading, normal, *wide)
    assert got.tolist() == [2.5, 2.5, 2.5, 2.5, 2.5, 0.0, 0.0]


def test_filter_clearance_raises_only_the_escaping_robots_rows() -> None:
    clear = np.array([[0.04, 0.5], [0.03, 0.2]])
    who = np.array([1, 0, 1])
    extra = np.array([0.05, 0.045, 0.1])
    left = np.array([0.0, 1.2])
    out, out_extra = filter_clearance(clear, who, extra, left, 0.06, 0.02)
    np.testing.assert_allclose(out, [[0.04, 0.5], [0.07, 0.24]], atol=1e-15)
    np.testing.assert_allclose(out_extra, [0.09, 0.045, 0.14], atol=1e-15)
    assert clear[1, 0] == 0.03  # the input is left alone
    same, same_extra = filter_clearance(clear, who, extra, left, 0.06, 0.06)
    np.testing.assert_array_equal(same, clear)
    np.testing.assert_array_equal(same_extra, extra)


# -------------------------------------------------------------- a robot pinned at a wall


def _pinned(gap: float = 0.04, tilt_deg: float = 2.0, duration: float = 8.0) -> Setup:
    """One robot beside a wall whose face is y = 0: its front right corner ``gap`` m
    from it, heading ``tilt_deg`` towards it, its slot 1.5 m ahead at the relaxed slots'
    clearance (reserve + pin.slack)."""
    rb = RobotParams()
    th = -math.radians(tilt_deg)
    corner_y = math.sin(th) * rb.length / 2 - math.cos(th) * rb.half_width
    slot_y = rb.half_width + ON.relaxation_margin
    leader = PolylineLeader([[1.5, slot_y], [1.6, slot_y]], speed=0.1)
    return Setup(
        name="pinned",
        description="a robot pinned at a wall",
        robot=rb,
        offsets=np.zeros((1, 2)),
        group=np.zeros(1, np.intp),
        leaders=[leader],
        obstacles=geometry.wall([-2.0, -0.05], [6.0, -0.05], 0.10),
        initial=FleetState(
            np.array([[0.0, gap - corner_y]]), np.array([th]), np.zeros(1), np.zeros(1)
        ),
        duration=duration,
        noise=noise_model("ideal"),
    )


@pytest.mark.parametrize(("gap", "tilt"), [(0.04, 2.0), (0.037, 3.0), (0.049, 1.0)])
def test_a_robot_pinned_into_a_wall_gets_free(gap: float, tilt: float) -> None:
    setup = _pinned(gap, tilt)
    rb = setup.robot
    clear0 = metrics.robot_obstacle_clearance(
        simulate(dataclasses.replace(setup, duration=0.05), ON), setup
    )[0, 0]
    assert clear0 == pytest.approx(gap, abs=1e-9)
    result = simulate(setup, ON, seed=0)
    clear = metrics.robot_obstacle_clearance(result, setup)[:, 0]
    assert np.all(clear > 0.015)  # never a collision, never below the escape's floor
    assert clear[-1] > RESERVE  # out of the reserve
    assert result.xy[-1, 0, 0] > 0.8  # and on its way to the slot 1.5 m ahead
    assert np.all(np.isfinite(result.left)) and np.all(np.isfinite(result.right))
    wheels = np.concatenate([result.left, result.right], axis=1)
    assert np.max(np.abs(wheels)) <= rb.wheel_speed_max + 1e-9
    step = np.abs(np.diff(wheels, axis=0))
    assert np.max(step) <= rb.accel_max * ON.dt + 1e-9
    # without the rule the same robot never moves
    still = simulate(setup, ON.replace(**{"pin.speed": 0.0}), seed=0)
    assert np.max(np.abs(still.xy[:, 0] - still.xy[0, 0])) < 1e-3


def test_compiled_escape_agrees_with_the_reference_step_by_step() -> None:
    setup = _pinned(0.04, 2.0)
    ctrl = FleetController(ON, setup.robot, setup.offsets, setup.group)
    ref = ReferenceController(ON, setup.robot, setup.offsets, setup.group)
    state = setup.initial
    mem = ctrl.initial_memory(state)
    mem = dataclasses.replace(mem, filled=mem.history.shape[0])  # stuck for a full window
    seen = set()
    for k in range(80):
        slots = setup.slots(k * ON.dt)
        a_cmd, a_mem, _ = ref.step(state, slots, setup.obstacles, mem, np.random.default_rng(k))
        b_cmd, b_mem, _ = ctrl.step(state, slots, setup.obstacles, mem, np.random.default_rng(k))
        np.testing.assert_allclose(b_cmd.v, a_cmd.v, atol=1e-9)
        np.testing.assert_allclose(b_cmd.omega, a_cmd.omega, atol=1e-9)
        np.testing.assert_allclose(b_mem.escape, a_mem.escape, atol=1e-12)
        left = float(b_mem.escape[0])
        seen.add("back" if left > PIN.turn else "turn" if left > 0 else "off")
        # the plant: the commanded unicycle motion of the axle, exactly
        th = state.theta + b_cmd.omega * ON.dt
        xy = state.xy + (b_cmd.v * np.stack([np.cos(state.theta), np.sin(state.theta)], 1)) * ON.dt
        state = FleetState(xy, th, b_cmd.v, b_cmd.omega)
        mem = b_mem
    assert {"back", "turn"} <= seen
