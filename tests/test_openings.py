"""The openings' choice (rules/openings.py): squeeze through an opening or detour round
the obstacles' ends, with hand values, and the narrow_door scene under both."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from formation_control import geometry
from formation_control.model import DEFAULT
from formation_control.rules import openings, relaxation
from formation_control.rules.roadmap import CELL, TOL, build_roadmap
from formation_control.scenario.trap_families import evaluate, trial_setup
from formation_control.sim.simulator import simulate

GROW = 0.21  # relaxation's inflate: half width 0.15 + margin 0.06, m
CLEAR = 0.10  # the roadmap's required clearance in these scenes, m
NODE = 0.30  # the roadmap's node offset, m

# A wall across the path (formation heading +x, lateral axis +y) from y = 0.2 to 1.0 at
# x = 2 (0.10 m thick): its grown ends lie at y = 1.0 + 0.05 + 0.21 = 1.26 and
# y = 0.2 - 0.26 = -0.06. A slot at (2, 0.8) with lateral offset 0.8 (its leader on
# y = 0) leans beyond the wall's centroid (y = 0.6): relaxation's side is +1 (round the
# far end, to y = 1.26), the side towards the leader's line is -1 (to y = -0.06).
WALL = geometry.wall([2.0, 0.2], [2.0, 1.0], 0.10)
# A long wall over the far end (y = 1.05, x = -1 .. 5, touching the wall's end) shuts
# that end off: the way there goes round the lid's left end, at least
# |(1, 0.8) - (-1, 1.05)| + |(-1, 1.05) - (2, 1.26)| = 2.0156 + 3.0073 = 5.02 m (its
# right end is farther: 4.0078 + 3.0073 m).
LID = geometry.wall([-1.0, 1.05], [5.0, 1.05], 0.10)
ROBOT = np.array([[1.0, 0.8]])
SLOT = np.array([[2.0, 0.8]])
OUT = np.array([2.0, 1.26])
IN = np.array([2.0, -0.06])
D_OPEN = math.hypot(1.0, 0.46)  # robot -> slot relaxed round the far end: 1.1007 m
O_OPEN = math.hypot(1.0, 0.86)  # robot -> slot relaxed towards the leader's line: 1.3191 m
ROUND_LID = math.hypot(2.0, 0.25) + math.hypot(3.0, 0.21)  # 5.02 m, a lower bound


def _road(shapes: geometry.Shapes) -> tuple:
    rm = build_roadmap(shapes, CLEAR, NODE)
    return rm.origin, rm.index, rm.tiles, rm.nodes, rm.dist, rm.clearance


def _sides(mode: int, shapes: geometry.Shapes) -> np.ndarray:
    return openings.relax_sides(
        mode,
        np.zeros(1, np.int8),
        np.array([-1], np.int8),
        ROBOT,
        SLOT,
        np.array([[0.1, 0.0]]),  # moving: relaxation moves the slot sideways
        np.zeros(1),
        shapes.vertices,
        shapes.radius,
        shapes.centroid,
        GROW,
        0.0,
        0.0,
        *_road(shapes),
        CELL,
        TOL,
        openings.RATIO,
        0.0,  # rest_slack
    )


def test_squeeze_chosen_hand_values() -> None:
    auto, squeeze, detour = openings.AUTO, openings.SQUEEZE, openings.DETOUR
    assert openings.squeeze_chosen(auto, 5.0, 2.0, 2.0)  # 5 > 2 x 2
    assert not openings.squeeze_chosen(auto, 4.0, 2.0, 2.0)  # not more than twice
    assert openings.squeeze_chosen(auto, math.inf, 2.0, 2.0)  # no detour at all
    assert not openings.squeeze_chosen(auto, math.inf, math.inf, 2.0)  # no opening either
    assert openings.squeeze_chosen(squeeze, 1.0, 3.0, 2.0)  # squeeze whatever the lengths
    assert not openings.squeeze_chosen(squeeze, 1.0, math.inf, 2.0)
    assert not openings.squeeze_chosen(detour, 100.0, 1.0, 2.0)
    assert openings.CODES == {"auto": 0, "squeeze": 1, "detour": 2}


def test_toward_sides_point_at_the_leaders_line() -> None:
    off = np.array([[0.0, 0.5], [0.3, -0.45], [-0.5, 0.0], [0.0, 1e-12]])
    assert_array_equal(openings.toward_sides(off), [-1, 1, 0, 0])


def test_route_lengths_by_hand() -> None:
    road = _road(geometry.concat(WALL, LID))
    a = np.array([[1.0, 0.8], [1.0, 0.8]])
    b = np.array([IN, OUT])
    aim, length = openings.route(a, b, *road, CELL, TOL, 0.05)
    # the line to IN passes the wall's lower end 0.197 - 0.05 = 0.147 m off its surface
    # (>= 0.10 - TOL): free, the straight distance
    assert length[0] == pytest.approx(O_OPEN, abs=1e-12)
    assert_allclose(aim[0], IN)
    # the line to OUT crosses the lid: round the lid's left end, at least 5.02 m, and
    # at most that plus the node offsets round the two ends (2 x 2 x 0.40 m)
    assert ROUND_LID <= length[1] <= ROUND_LID + 1.6
    assert aim[1, 0] < -0.9  # heading for a node round the lid's left end
    # a goal shut in a box of four walls: no path
    box = geometry.concat(
        geometry.wall([4.0, -1.0], [6.0, -1.0], 0.1),
        geometry.wall([6.0, -1.0], [6.0, 1.0], 0.1),
        geometry.wall([6.0, 1.0], [4.0, 1.0], 0.1),
        geometry.wall([4.0, 1.0], [4.0, -1.0], 0.1),
    )
    _, shut = openings.route(
        np.array([[1.0, 0.0]]), np.array([[5.0, 0.0]]), *_road(box), CELL, TOL, 0.05
    )
    assert shut[0] == np.inf


def test_auto_keeps_the_detour_beside_a_short_wall() -> None:
    # D = 1.1007 m round the far end, O = 1.3191 m towards the opening: D < 2 O, detour
    assert D_OPEN < openings.RATIO * O_OPEN
    assert_array_equal(_sides(openings.AUTO, WALL), [0])  # relaxation's own side
    assert_array_equal(_sides(openings.SQUEEZE, WALL), [-1])
    assert_array_equal(_sides(openings.DETOUR, WALL), [0])
    # the two relaxed slots are where the hand values put them (the exit grid's step is
    # the bounding-box diagonal / 48^2, under 1 mm)
    for side, want in ((0, OUT), (-1, IN)):
        out, _ = relaxation.relax_slots(
            SLOT,
            np.array([[0.1, 0.0]]),
            np.zeros(1),
            WALL.vertices,
            WALL.radius,
            WALL.centroid,
            GROW,
            0.0,
            np.array([side], np.int8),
            0.0,
            0.0,  # rest_slack
        )
        assert_allclose(out[0], want, atol=1e-3)


def test_auto_squeezes_when_the_far_end_is_shut_off() -> None:
    # with the lid, D >= 5.02 m > 2 x 1.3191 m: squeeze towards the leader's line
    assert ROUND_LID > openings.RATIO * O_OPEN
    assert_array_equal(_sides(openings.AUTO, geometry.concat(WALL, LID)), [-1])


def _relax_openings(xy, slot, side, offset, mode=openings.AUTO):
    return openings.relax_openings(
        mode,
        xy,
        slot,
        np.array([[0.1, 0.0]]),
        np.zeros(1),
        WALL.vertices,
        WALL.radius,
        WALL.centroid,
        GROW,
        0.0,
        np.array(side, np.int8),
        0.0,
        offset,
        0.12,
        0.05,
        np.array([-1], np.int8),
        *_road(WALL),
        CELL,
        TOL,
        openings.RATIO,
        0.0,  # rest_slack
    )


def test_squeezing_slot_is_held_aside_while_its_robot_is_blocked() -> None:
    slot = np.array([[2.5, 0.8]])  # past the wall: relaxation would let it return
    offset = np.array([[0.0, -0.8]])
    # the robot behind the wall: its line to the slot crosses it; offset and side kept
    xy, _, side, new = _relax_openings(np.array([[1.5, 0.8]]), slot, [-2], offset)
    assert_array_equal(new, offset)
    assert_array_equal(side, [-2])
    assert_allclose(xy, [[2.5, 0.0]], atol=1e-15)
    # through the opening (line free): the offset returns at 0.12 m/s, 6 mm a tick
    _, _, side, new = _relax_openings(np.array([[2.4, 0.8]]), slot, [-2], offset)
    assert_allclose(new, [[0.0, -0.794]], atol=1e-12)
    assert_array_equal(side, [0])
    # a side kept by relaxation itself (+-1) is not held
    _, _, side, new = _relax_openings(np.array([[1.5, 0.8]]), slot, [-1], offset)
    assert_allclose(new, [[0.0, -0.794]], atol=1e-12)
    # a slot inside the wall that squeezes is marked +-2
    _, _, side, _ = _relax_openings(ROBOT, SLOT, [0], np.zeros((1, 2)), openings.SQUEEZE)
    assert_array_equal(side, [-2])


def test_without_a_choice_relax_openings_is_relax_bit_for_bit() -> None:
    rng = np.random.default_rng(3)
    n = 12
    xy = rng.uniform([0.5, -1.5], [3.5, 1.5], (n, 2))
    slot = rng.uniform([1.7, -1.5], [2.3, 1.5], (n, 2))
    vel = np.tile([0.1, 0.0], (n, 1))
    side = rng.integers(-1, 2, n).astype(np.int8)
    off = rng.normal(0.0, 0.1, (n, 2))
    toward = np.zeros(n, np.int8)  # every slot on its leader's line: no side towards it
    args = (vel, np.zeros(n), WALL.vertices, WALL.radius, WALL.centroid, GROW, 2.0)
    want = relaxation.relax(slot, *args, side, 0.45, off, 0.12, 0.05, True, 0.0)
    got = openings.relax_openings(
        openings.AUTO, xy, slot, *args, side, 0.45, off, 0.12, 0.05, toward,
        *_road(WALL), CELL, TOL, openings.RATIO, 0.0,
    )  # fmt: skip
    for g, w in zip(got, want, strict=True):
        assert_array_equal(g, w)


def test_squeeze_rest_takes_the_relaxed_slots_for_squeezing_pairs() -> None:
    i, j = np.array([0, 1, 0]), np.array([1, 2, 2])
    side = np.array([2, 0, 1], np.int8)
    got = openings.squeeze_rest(np.array([0.8, 0.8, 1.6]), np.array([0.45, 0.5, 0.9]), i, j, side)
    assert_array_equal(got, [0.45, 0.8, 0.9])


def test_openings_parameter_is_checked() -> None:
    assert DEFAULT.detours.openings == "auto"
    assert DEFAULT.replace(detours={"openings": "squeeze"}).detours.openings == "squeeze"
    with pytest.raises(ValueError) as err:
        DEFAULT.replace(detours={"openings": "sideways"})
    msg = str(err.value)
    assert msg == (
        "ControllerParams.detours.openings: expected one of auto, squeeze, detour, got 'sideways'"
    )
    assert "\n" not in msg


def _door_run(trial: int, mode: str) -> tuple[np.ndarray, np.ndarray, bool]:
    setup, params = trial_setup("narrow_door_3", trial)
    params = params.replace(detours={"openings": mode})
    res = simulate(setup, params, seed=trial)
    near = np.abs(res.xy[:, :, 0] - 4.0) < 0.2  # robots passing the wall's line
    across = np.where(near, np.abs(res.xy[:, :, 1]), 0.0).max(axis=0)
    path = np.linalg.norm(np.diff(res.xy, axis=0), axis=2).sum(axis=0)
    return across, path, evaluate(setup, res).success


@pytest.mark.parametrize("trial", [0, 2])
def test_narrow_door_squeeze_files_through_and_detour_goes_round(trial: int) -> None:
    # the door spans |y| < 0.30 (jitter: +-0.03 m, 3 degrees); the wall ends lie at
    # |y| = 1.10, their round caps to 1.15
    across, path, ok = _door_run(trial, "squeeze")
    assert ok
    assert np.all(across < 0.30)  # every robot crosses the wall's line in the door
    across_d, path_d, ok_d = _door_run(trial, "detour")
    assert ok_d
    assert across_d[0] > 1.15 and across_d[2] > 1.15  # both outer robots round the ends
    assert across_d[1] < 0.30  # the middle one through the door
    assert np.all(path < 10.0) and np.all(path_d < 10.0)  # 8 m of path and the way aside
