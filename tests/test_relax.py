"""Slot relaxation: moving slots step sideways, slots at rest step straight out."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from formation_control import geometry
from numpy_ref.relax import relax_slots

# a wall along y at x = 1 (0.10 m thick, surface at x = 0.95), 4 m long
WALL = geometry.wall([1.0, -2.0], [1.0, 2.0], 0.10)
GROW = 0.21  # half a robot width + margin


def test_slot_at_rest_steps_straight_out_of_the_wall() -> None:
    # formation heading +x, so the lateral axis is y (along the wall); the slot at rest
    # sits 0.03 m inside the grown wall: it moves 0.03 m back along -x, not 2 m along y
    slot = np.array([[0.95 - GROW + 0.03, 0.4]])
    out, side = relax_slots(
        slot, np.zeros((1, 2)), np.zeros(1), WALL, GROW, 5.0, np.zeros(1, np.int8)
    )
    assert_allclose(out[0], [0.95 - GROW, 0.4], atol=1e-9)
    assert side[0] != 0


def test_moving_slot_steps_sideways_along_the_lateral_axis() -> None:
    # heading +y (lateral axis -x), slot moving at 0.1 m/s along the wall, 0.03 m inside
    # the grown wall and leaning to -x: it moves along -x by 0.03 m (the same exit here)
    slot = np.array([[0.95 - GROW + 0.03, 0.0]])
    vel = np.array([[0.0, 0.1]])
    out, side = relax_slots(slot, vel, np.full(1, np.pi / 2), WALL, GROW, 0.0, np.zeros(1, np.int8))
    assert abs(out[0, 1] - slot[0, 1]) < 1e-12  # no motion along the heading
    assert_allclose(out[0, 0], 0.95 - GROW, atol=2e-3)  # exit found by grid search
    # heading +x instead (lateral axis y, along the wall): a moving slot exits past the
    # wall's end, 2 m away, as the formation squeezes round it
    out, _ = relax_slots(
        slot, np.array([[0.1, 0.0]]), np.zeros(1), WALL, GROW, 0.0, np.zeros(1, np.int8)
    )
    assert abs(out[0, 1]) > 2.0


def test_slots_clear_of_obstacles_are_untouched() -> None:
    slot = np.array([[0.0, 0.0], [0.5, 1.0]])
    out, side = relax_slots(
        slot, np.zeros((2, 2)), np.zeros(2), WALL, GROW, 5.0, np.zeros(2, np.int8)
    )
    assert_allclose(out, slot)
    assert np.all(side == 0)


def test_a_slot_at_rest_keeps_the_rest_slack_and_a_moving_one_does_not() -> None:
    # both slots just outside the grown wall (0.005 m); with rest_slack 0.01 m the one at
    # rest is inside the wall grown by GROW + 0.01 and steps straight out to 0.01 m
    # beyond GROW, while the moving one (0.1 m/s along the wall) is clear and untouched;
    # the compiled rule gives the same slots
    from formation_control.rules import relaxation

    slot = np.array([[0.95 - GROW - 0.005, 0.4], [0.95 - GROW - 0.005, -0.8]])
    vel = np.array([[0.0, 0.0], [0.0, 0.1]])
    heading = np.full(2, np.pi / 2)
    side = np.zeros(2, np.int8)
    out, new_side = relax_slots(slot, vel, heading, WALL, GROW, 0.0, side, rest_slack=0.01)
    assert_allclose(out[0], [0.95 - GROW - 0.01, 0.4], atol=1e-9)
    assert_allclose(out[1], slot[1])
    assert new_side[0] != 0 and new_side[1] == 0
    # without the slack neither moves
    plain, _ = relax_slots(slot, vel, heading, WALL, GROW, 0.0, side)
    assert_allclose(plain, slot)
    got, got_side = relaxation.relax_slots(
        slot, vel, heading, WALL.vertices, WALL.radius, WALL.centroid, GROW, 0.0, side, 0.0,
        0.01,
    )  # fmt: skip
    assert_allclose(got, out, atol=1e-12)
    assert np.array_equal(got_side, new_side)


def test_far_obstacles_are_skipped_and_change_nothing() -> None:
    # slots by the wall, moving or at rest, some of them or their ahead-points (slot +
    # 5 s x vel) inside it; obstacles far off (a disc 40 m out listed first, a rectangle
    # 25 m out) are skipped by their enclosing discs: the compiled rule gives exactly the
    # slots and sides of the numpy reference, which measures every obstacle, and of the
    # world without them
    from formation_control.rules import relaxation

    rng = np.random.default_rng(3)
    near = geometry.circle([3.0, 0.0], 0.3)
    far = geometry.concat(
        geometry.circle([40.0, 0.0], 0.5), geometry.rectangle([0.0, 25.0], 2.0, 1.0, 0.3)
    )
    world = geometry.concat(far, WALL, near)
    slot = np.column_stack([rng.uniform(0.3, 1.0, 40), rng.uniform(-2.5, 2.5, 40)])
    vel = np.where(rng.uniform(size=(40, 1)) < 0.3, 0.0, rng.normal(0.0, 0.1, (40, 2)))
    heading = rng.uniform(-np.pi, np.pi, 40)
    side = rng.integers(-1, 2, 40).astype(np.int8)
    want, want_side = relax_slots(slot, vel, heading, world, GROW, 5.0, side, rest_slack=0.01)
    for shapes in (world, geometry.concat(WALL, near)):
        got, got_side = relaxation.relax_slots(
            slot, vel, heading, shapes.vertices, shapes.radius, shapes.centroid, GROW, 5.0,
            side, 0.0, 0.01,
        )  # fmt: skip
        assert np.array_equal(got, want) and np.array_equal(got_side, want_side)
    assert (want_side != 0).sum() >= 5
