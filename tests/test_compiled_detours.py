"""Compiled slot targets round obstacles: slot relaxation (rules.relaxation) and detours
(rules.detours); hand values and agreement with the numpy controller."""

from __future__ import annotations

import math
from dataclasses import replace
from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal
from scipy.spatial import ConvexHull

from formation_control import geometry
from formation_control.model import DEFAULT, PAPER, ControllerParams, RobotParams
from formation_control.model.state import FleetState, SlotTargets
from formation_control.rules import detours, field_tiles, relaxation
from formation_control.rules import roadmap as navigate
from formation_control.scenario import trap_families as traps
from formation_control.scenario.library import load_builtin
from numpy_ref import detour as ref_detour
from numpy_ref import relax
from reference_controller import ControllerMemory, ReferenceController

ATOL = 1e-9
CAPTURE = DEFAULT.detours.capture
ROBOT = RobotParams()
GROW = ROBOT.half_width + DEFAULT.relaxation_margin  # 0.21 m
SPACING = 2.0 * ROBOT.half_diagonal + DEFAULT.relaxation.spacing
TRAPS = ["u_trap_3", "door_3", "clutter_5", "gnron_3"]
BUILTINS = ["entity", "wedge_walls", "line_polygons"]


def random_obstacles(rng: np.random.Generator, k: int) -> geometry.Shapes:
    """k obstacles round the origin: discs, points, walls, rectangles, convex polygons."""
    parts = []
    for _ in range(k):
        c = rng.uniform(-1.5, 1.5, 2)
        kind = rng.integers(5)
        if kind == 0:
            parts.append(geometry.circle(c, rng.uniform(0.0, 0.4)))
        elif kind == 1:
            parts.append(geometry.wall(c, c + rng.uniform(-1, 1, 2), rng.uniform(0.0, 0.1)))
        elif kind == 2:
            w = rng.choice([0.0, rng.uniform(0.05, 0.5)])
            parts.append(geometry.rectangle(c, rng.uniform(0.1, 1.0), w, rng.uniform(-3, 3)))
        else:
            pts = c + rng.uniform(-0.4, 0.4, (7, 2))
            parts.append(geometry.polygon(pts[ConvexHull(pts).vertices]))
    return geometry.concat(*parts)


@cache
def obstacles(name: str) -> geometry.Shapes:
    """A trap's (trial 0) or built-in scenario's obstacles."""
    if name in BUILTINS:
        return load_builtin(name)[1].obstacles
    return traps.trial_setup(name, 0)[0].obstacles


@cache
def scene(name: str) -> tuple[geometry.Shapes, navigate.Roadmap]:
    """A scenario's obstacles and their roadmap (default controller, 0.30 m squares)."""
    obs = obstacles(name)
    rb, p = ROBOT, DEFAULT
    rm = navigate.build_roadmap(
        obs,
        rb.half_diagonal + p.detour_clearance,
        rb.half_diagonal + p.detours.node_clearance,
    )
    return obs, rm


def around(obs: geometry.Shapes, rng: np.random.Generator, n: int, pad: float) -> np.ndarray:
    b = obs.bounds()
    return rng.uniform(b[:, :2].min(axis=0) - pad, b[:, 2:].max(axis=0) + pad, (n, 2))


def random_slots(rng: np.random.Generator, xy: np.ndarray) -> SlotTargets:
    """Slots at xy, a third of them at rest, the others moving at up to 0.2 m/s."""
    n = len(xy)
    vel = rng.uniform(-0.2, 0.2, (n, 2))
    vel[rng.random(n) < 0.3] = 0.0
    return SlotTargets(
        xy, vel, rng.uniform(-1, 1, (n, 2)), rng.uniform(-np.pi, np.pi, n), np.zeros(n)
    )


def _controller(params: ControllerParams = DEFAULT) -> ReferenceController:
    return ReferenceController(params, ROBOT, np.zeros((0, 2)))


# ------------------------------------------------------------------------- relaxation


def test_exit_shift_hand_value() -> None:
    # from the centre of a disc of radius 0.5 along +x: span = hypot(1, 1) + 1 mm; the
    # exit is the first point of the fine grid (span / 48^2) at or beyond 0.5 m
    span = math.hypot(1.0, 1.0) + 1e-3
    s = relaxation.exit_shift(np.empty((1, 2)), 0.0, 0.0, 1.0, 0.0, np.zeros((1, 2)), 0.5, 0.0)
    assert 0.5 <= s < 0.5 + span / 48**2
    disc = geometry.circle([0.0, 0.0], 0.5)
    want = relax._exit_shift(np.zeros((1, 2)), np.array([[1.0, 0.0]]), disc, np.zeros(1, int), 0.0)
    assert s == want[0]


def test_relax_slots_hand_values() -> None:
    # a 0.10 m wall along y at x = 1 (surface x = 0.95): a slot at rest 0.03 m inside the
    # wall grown by 0.21 steps straight back along -x to x = 0.95 - 0.21 = 0.74
    wall = geometry.wall([1.0, -2.0], [1.0, 2.0], 0.10)
    slot = np.array([[0.77, 0.4], [0.0, 0.0]])
    out, side = relaxation.relax_slots(
        slot,
        np.zeros((2, 2)),
        np.zeros(2),
        wall.vertices,
        wall.radius,
        wall.centroid,
        GROW,
        5.0,
        np.zeros(2, np.int8),
        0.0,
        0.0,  # rest_slack
    )
    assert_allclose(out, [[0.74, 0.4], [0.0, 0.0]], atol=1e-12)
    assert_array_equal(side, [1, 0])  # lean (0.77 - 1, 0.4) . (0, 1) = 0.4 > 0: side +1
    # heading +y (lateral axis -x), moving along the wall: 0.03 m aside along -x, to within
    # the exit grid's resolution
    out, side = relaxation.relax_slots(
        slot[:1],
        np.array([[0.0, 0.1]]),
        np.full(1, np.pi / 2),
        wall.vertices,
        wall.radius,
        wall.centroid,
        GROW,
        0.0,
        np.zeros(1, np.int8),
        0.0,
        0.0,  # rest_slack
    )
    assert abs(out[0, 1] - 0.4) < 1e-12 and 0.74 - 3e-3 < out[0, 0] <= 0.74 + 1e-12
    assert_array_equal(side, [1])  # lean (0.77 - 1, 0.4) . (-1, 0) = 0.23 > 0: side +1


def test_space_out_hand_value() -> None:
    # two relaxed slots 0.30 m apart along the heading +x, spacing 0.45: the rear one
    # (slot 0: (x0 - x1) . h0 = -0.3 < 0) moves back by -0.3 + sqrt(0.09 + 0.2025 - 0.09)
    out = relaxation.space_out(
        np.array([[0.0, 0.0], [0.3, 0.0]]), np.zeros(2), np.ones(2, np.bool_), 0.45, 2
    )
    assert_allclose(out, [[-0.15, 0.0], [0.3, 0.0]], atol=1e-12)
    # not relaxed: untouched
    xy = np.array([[0.0, 0.0], [0.3, 0.0]])
    assert_allclose(relaxation.space_out(xy, np.zeros(2), np.zeros(2, np.bool_), 0.45, 2), xy)


def test_approach_offset_hand_value() -> None:
    # towards (3, 4) at 0.1 m/s for 0.5 s: 0.05 m along (0.6, 0.8); (0.01, 0) is in reach
    new, vel = relaxation.approach_offset(
        np.zeros((2, 2)), np.array([[3.0, 4.0], [0.01, 0.0]]), 0.1, 0.5
    )
    assert_allclose(new, [[0.03, 0.04], [0.01, 0.0]], atol=1e-15)
    assert_allclose(vel, [[0.06, 0.08], [0.02, 0.0]], atol=1e-14)


def _check_relax_slots(rng: np.random.Generator, obs: geometry.Shapes, xy: np.ndarray) -> int:
    """Compare with numpy; returns how many slots were relaxed."""
    s = random_slots(rng, xy)
    side = rng.integers(-1, 2, len(xy)).astype(np.int8)
    for spacing in (0.0, SPACING):
        want = relax.relax_slots(s.xy, s.vel, s.heading, obs, GROW, 5.0, side, spacing)
        got = relaxation.relax_slots(
            s.xy,
            s.vel,
            s.heading,
            obs.vertices,
            obs.radius,
            obs.centroid,
            GROW,
            5.0,
            side,
            spacing,
            0.0,  # rest_slack
        )
        assert_allclose(got[0], want[0], rtol=0, atol=ATOL)
        assert got[1].dtype == np.int8
        assert_array_equal(got[1], want[1])
    return int(np.count_nonzero(want[1]))


@given(seed=st.integers(0, 2**32 - 1), n=st.integers(0, 30), k=st.integers(0, 5))
@settings(max_examples=40, deadline=None)
def test_relax_slots_match_numpy(seed: int, n: int, k: int) -> None:
    rng = np.random.default_rng(seed)
    obs = random_obstacles(rng, k) if k else geometry.empty_shapes()
    xy = rng.uniform(-1.5, 1.5, (n, 2))
    if n >= 2:
        xy[1] = xy[0]  # coincident slots
    _check_relax_slots(rng, obs, xy)


@pytest.mark.parametrize("name", TRAPS + BUILTINS)
def test_relax_slots_match_numpy_on_scenes(name: str) -> None:
    obs = obstacles(name)
    rng = np.random.default_rng(7)
    assert _check_relax_slots(rng, obs, around(obs, rng, 60, 0.3)) > 0


def test_relax_slots_match_numpy_on_a_large_fleet() -> None:
    # 400 slots: the numpy spacing uses its k-d tree neighbour search
    rng = np.random.default_rng(8)
    obs = obstacles("clutter_5")
    assert _check_relax_slots(rng, obs, around(obs, rng, 400, 0.0)) > 0


def _memory(
    ctrl: ReferenceController, xy: np.ndarray, rng: np.random.Generator
) -> ControllerMemory:
    n = len(xy)
    mem = ctrl.initial_memory(FleetState.at_rest(xy, np.zeros(n)))
    return replace(
        mem,
        relax_side=rng.integers(-1, 2, n).astype(np.int8),
        relax_offset=rng.uniform(-0.1, 0.1, (n, 2)),
    )


@pytest.mark.parametrize("name", ["door_3", "clutter_5", "entity", "none"])
def test_relax_composition_matches_the_controller(name: str) -> None:
    rng = np.random.default_rng(9)
    obs = geometry.empty_shapes() if name == "none" else obstacles(name)
    xy = around(obstacles("door_3") if name == "none" else obs, rng, 40, 0.3)
    slots = random_slots(rng, xy)
    for params in (DEFAULT, PAPER):
        ctrl = _controller(params)
        mem = _memory(ctrl, xy, rng)
        p, rb = ctrl.params, ctrl.robot
        want_slots, want_side, want_off = ctrl._relax(slots, obs, mem)
        got = relaxation.relax(
            slots.xy,
            slots.vel,
            slots.heading,
            obs.vertices,
            obs.radius,
            obs.centroid,
            rb.half_width + p.relaxation_margin,
            p.relaxation.lookahead,
            mem.relax_side,
            2.0 * rb.half_diagonal + p.relaxation.spacing,
            mem.relax_offset,
            p.relaxation.rate,
            p.dt,
            p.relaxation.enabled,
            p.pin.rest_slack,
        )
        for g, w in zip(got, (want_slots.xy, want_slots.vel, want_side, want_off), strict=True):
            assert g.dtype == w.dtype
            assert_allclose(g, w, rtol=0, atol=ATOL)


# ---------------------------------------------------------------------------- detours


def test_lookup_hand_value() -> None:
    # a 2 x 3 field from (1, 1), cells of 0.5 m: (2.2, 1.6) lies in column 2, row 1;
    # (2.6, 1.2) is in column 3, past the field but inside its (padded) tile: +inf
    field = np.arange(6.0).reshape(2, 3)
    index, tiles = navigate.tile_field(field)
    pts = np.array([[2.2, 1.6], [1.0, 1.0], [0.9, 1.2], [2.6, 1.2], [1.0, 9.1]])
    got = field_tiles.lookup(pts, np.array([1.0, 1.0]), index, tiles, 0.5)
    assert_array_equal(got, [5.0, 0.0, np.inf, np.inf, np.inf])


def test_lookup_across_tiles() -> None:
    # a 2 x 40 field of 0.04 m cells from (0, 0): columns 0-15, 16-31 and 32-39 are three
    # tiles; only the middle one holds a value (7 at row 1, column 20), the others share
    # the empty tile
    t = navigate.TILE
    field = np.full((2, 40), np.inf)
    field[1, 20] = 7.0
    index, tiles = navigate.tile_field(field)
    assert_array_equal(index[index[:, 2] > 0], [[0, 1, 1]]) and tiles.shape == (2, t, t)
    assert index.shape == (4, 3)  # the least power of two above twice the stored tiles
    pts = np.array([[0.82, 0.06], [0.86, 0.06], [0.82, 0.02], [0.02, 0.02], [1.58, 0.06]])
    got = field_tiles.lookup(pts, np.zeros(2), index, tiles, navigate.CELL)
    assert_array_equal(got, [7.0, np.inf, np.inf, np.inf, np.inf])
    rm = navigate.Roadmap.from_dense(np.zeros(2), field, np.zeros((0, 2)), np.zeros((0, 0)), 0)
    assert_array_equal(ref_detour.lookup(rm, pts), got)
    assert_array_equal(rm.dense((1, 3))[:2, :40], field)
    assert rm.dense().shape == (t, 2 * t)  # up to the last stored tile


def test_tile_table_finds_every_stored_tile_and_no_other() -> None:
    # three tiles, any sign: numbered 1-3 in the order given, 8 slots (the least power of
    # two above 6); a tile not stored reads 0
    rows, cols = np.array([0, -3, 7]), np.array([0, 5, -2])
    table = field_tiles.tile_table(rows, cols)
    assert table.shape == (8, 3) and int(np.sum(table[:, 2] < 0)) == 5
    got = field_tiles.tile_numbers(
        table, np.array([-3, 7, 0, 0, 5, -2, 1]), np.array([5, -2, 0, 1, -3, 7, 0])
    )
    assert_array_equal(got, [2, 3, 1, 0, 0, 0, 0])
    # 5,000 distinct tiles drawn from a 400 x 400 block round the origin (many share a
    # first slot): each found with its number, and 5,000 others are not
    rng = np.random.default_rng(3)
    keys = rng.choice(400 * 400, size=10_000, replace=False)
    r, c = keys // 400 - 200, keys % 400 - 200
    table = field_tiles.tile_table(r[:5000], c[:5000])
    assert table.shape[0] == 16384
    assert_array_equal(field_tiles.tile_numbers(table, r[:5000], c[:5000]), np.arange(1, 5001))
    assert not field_tiles.tile_numbers(table, r[5000:], c[5000:]).any()


def test_lookup_off_the_grid_and_not_finite() -> None:
    # no tile stored: every point, NaN and far ones included, reads +inf
    table = field_tiles.tile_table(np.zeros(0, np.int64), np.zeros(0, np.int64))
    tiles = np.full((1, navigate.TILE, navigate.TILE), np.inf)
    pts = np.array([[0.0, 0.0], [np.nan, 1.0], [1e300, 0.0], [-np.inf, 2.0]])
    assert_array_equal(field_tiles.lookup(pts, np.zeros(2), table, tiles, navigate.CELL), np.inf)


def test_a_far_obstacle_stores_only_the_tiles_round_each_obstacle() -> None:
    # two discs 4.2 km apart (a grid over their box: 22 million tiles): the field's
    # memory is the tiles near them, the values near the far one are its exact
    # distances, and between them every point is free
    import tracemalloc

    centres = np.array([[3000.0, 3000.0], [3000.0, 3000.0], [0.0, 3.0]])
    obstacles = geometry.concat(geometry.circle([0.0, 3.0], 0.2), geometry.circle(centres[0], 0.2))
    tracemalloc.start()
    rm = navigate.build_roadmap(obstacles, 0.3, 0.35)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 20e6
    assert len(rm.tiles) <= 2 * 9 + 1  # at most 3 x 3 tiles round each disc, and tile 0
    near = np.array([[3000.5, 3000.0], [3000.0, 2999.6], [0.0, 3.45]])
    got = field_tiles.lookup(near, rm.origin, rm.index, rm.tiles, navigate.CELL)
    cell_centre = navigate.CELL * (np.floor((near - rm.origin) / navigate.CELL) + 0.5) + rm.origin
    assert_allclose(got, np.hypot(*(cell_centre - centres).T) - 0.2, atol=1e-9)
    between = np.array([[1500.0, 1500.0], [10.0, 10.0], [2990.0, 2990.0]])
    assert_array_equal(
        field_tiles.lookup(between, rm.origin, rm.index, rm.tiles, navigate.CELL), np.inf
    )
    assert_array_equal(
        ref_detour.lookup(rm, np.concatenate([near, between])),
        np.concatenate([got, np.full(3, np.inf)]),
    )


def test_segment_free_samples_as_the_batch_longest_needs() -> None:
    # one bad cell [0.04, 0.08)^2 in a 3 x 3 field of 0.04 m cells; the segment
    # (0.036, 0.072) -> (0.048, 0.084) is inside it for s in [1/3, 2/3). Alone (0.017 m)
    # it is sampled at its ends only: free. Beside a 0.4 m segment every segment gets
    # 21 samples (s = 0.35 ... 0.65 fall in the cell): blocked.
    field = np.ones((3, 3))
    field[1, 1] = -1.0
    origin = np.zeros(2)
    rm = navigate.Roadmap.from_dense(origin, field, np.zeros((0, 2)), np.zeros((0, 0)), 0.0)
    a = np.array([[0.036, 0.072], [0.0, 0.11]])
    b = np.array([[0.048, 0.084], [0.4, 0.11]])
    need = np.zeros(2)
    cell, tol = navigate.CELL, navigate.TOL
    alone = detours.segment_free(a[:1], b[:1], need[:1], origin, rm.index, rm.tiles, cell, tol)
    both = detours.segment_free(a, b, need, origin, rm.index, rm.tiles, cell, tol)
    assert_array_equal(alone, [True])
    assert_array_equal(both, [False, True])
    assert_array_equal(alone, ref_detour.segment_free(rm, a[:1], b[:1], need[:1]))
    assert_array_equal(both, ref_detour.segment_free(rm, a, b, need))
    assert detours.sample_count(0.0, cell) == 2 and detours.sample_count(0.4, cell) == 21


def test_segments_meeting_no_stored_tile_are_clear_without_samples() -> None:
    # door_3's field is stored in 0.64 m tiles near its obstacles only: a segment whose
    # box (grown by a cell) meets none of them reads +inf throughout and is clear; one
    # through the door, with a NaN end or spanning more tiles than allowed is not
    # decided by the shortcut (the caller samples)
    _, rm = scene("door_3")
    o, idx, tl, cell = rm.origin, rm.index, rm.tiles, navigate.CELL
    t = tl.shape[1]
    far = (40.0, 40.0, 45.0, 41.0)
    assert field_tiles.no_stored_tile(*far, 1000, o, idx, t, cell)
    assert not field_tiles.no_stored_tile(*far, 2, o, idx, t, cell)  # 9 x 3 tiles > 2
    pts = rm.nodes[:2].ravel()
    assert not field_tiles.no_stored_tile(*pts, 10**6, o, idx, t, cell)
    assert not field_tiles.no_stored_tile(np.nan, 40.0, 45.0, 41.0, 1000, o, idx, t, cell)
    assert detours.segment_clear(*far, 3000, 1e9, o, idx, tl, cell)
    assert not detours.segment_clear(*far, 3000, np.nan, o, idx, tl, cell)


@pytest.mark.parametrize("name", ["door_3", "clutter_5", "u_trap_3"])
def test_segment_free_matches_numpy_near_and_far(name: str) -> None:
    # batches of segments round and far from the obstacles, short and up to 60 m long
    # (so the short ones get many samples): the compiled test, with its no-stored-tile
    # shortcut, gives numpy's sampled answer segment for segment
    _, rm = scene(name)
    rng = np.random.default_rng(11)
    lo, hi = rm.nodes.min(axis=0) - 2.0, rm.nodes.max(axis=0) + 2.0
    for _ in range(20):
        m = 60
        a = rng.uniform(lo, hi, (m, 2))
        b = a + rng.normal(0.0, 0.5, (m, 2))
        a[:5] += rng.uniform(10.0, 30.0, (5, 2))  # far off, long or short
        b[:3] = a[:3] + rng.uniform(-60.0, 60.0, (3, 2))
        need = rng.uniform(0.0, 0.4, m)
        got = detours.segment_free(
            a, b, need, rm.origin, rm.index, rm.tiles, navigate.CELL, navigate.TOL
        )
        assert_array_equal(got, ref_detour.segment_free(rm, a, b, need))


def test_best_path_skips_blocked_segments_and_breaks_ties_row_major() -> None:
    # three nodes; straight distances robot -> node d_x and node -> goal d_g, node-to-node
    # dist. Pairs (a, c): (0, 0) = 1 + 0 + 5 = 6, (1, 1) = 2 + 0 + 2 = 4, (0, 1) = 1 + 1 +
    # 2 = 4 (before (1, 1) in row-major order), (2, 2) = 9
    d_x, d_g = np.array([1.0, 2.0, 3.0]), np.array([5.0, 2.0, 6.0])
    dist = np.array([[0.0, 1.0, 9.0], [1.0, 0.0, 9.0], [9.0, 9.0, 0.0]])
    unknown = np.full(3, -1, np.int8)
    assert detours.best_path(d_x, d_g, dist, unknown, unknown.copy()) == (0, 1, 4.0)
    no_x0 = np.array([0, -1, -1], np.int8)  # x -> node 0 blocked
    assert detours.best_path(d_x, d_g, dist, no_x0, unknown.copy()) == (1, 1, 4.0)
    none = np.zeros(3, np.int8)
    a, c, length = detours.best_path(d_x, d_g, dist, none, unknown.copy())
    assert length == np.inf


def test_detour_hand_value() -> None:
    # a wall from (0, -1) to (0, 1) between a robot at (-1, 0) and its slot at (1, 0):
    # the path goes round an end, |x - a| + path + |b - goal| >= 2 hypot(1, 1) = 2.83 m
    wall = geometry.wall([0.0, -1.0], [0.0, 1.0], 0.1)
    rm = navigate.build_roadmap(wall, 0.27, 0.31)
    xy, goal = np.array([[-1.0, 0.0], [-1.0, 2.0]]), np.array([[1.0, 0.0], [1.0, 2.0]])
    aim, length, blocked = detours.detour(
        xy,
        goal,
        rm.origin,
        rm.index,
        rm.tiles,
        rm.nodes,
        rm.dist,
        rm.clearance,
        navigate.CELL,
        navigate.TOL,
        CAPTURE,
    )
    assert_array_equal(blocked, [True, False])  # the second one passes above the wall
    assert 2.0 * math.hypot(1.0, 1.0) < length[0] < 3.5
    assert abs(aim[0, 1]) > 1.0  # heads for a node beyond an end of the wall
    assert_allclose(aim[1], goal[1])
    assert abs(length[1] - 2.0) < 1e-15


def _check_detour(rm: navigate.Roadmap, xy: np.ndarray, goal: np.ndarray) -> int:
    want = ref_detour.detour(rm, xy, goal, CAPTURE)
    got = detours.detour(
        xy,
        goal,
        rm.origin,
        rm.index,
        rm.tiles,
        rm.nodes,
        rm.dist,
        rm.clearance,
        navigate.CELL,
        navigate.TOL,
        CAPTURE,
    )
    assert_allclose(got[0], want[0], rtol=0, atol=ATOL)
    assert_allclose(got[1], want[1], rtol=0, atol=ATOL)
    assert_array_equal(got[2], want[2])
    return int(np.count_nonzero(want[2]))


@pytest.mark.parametrize("name", TRAPS + BUILTINS)
def test_detour_matches_numpy_on_scenes(name: str) -> None:
    obs, rm = scene(name)
    rng = np.random.default_rng(10)
    blocked = 0
    for n in (0, 1, 25):
        xy, goal = around(obs, rng, n, 1.0), around(obs, rng, n, 1.0)
        if n > 1:
            goal[0] = xy[0]  # at its slot
            xy[1] = rm.nodes[0]  # on a node
        blocked += _check_detour(rm, xy, goal)
    assert blocked > 0
    rm_empty = navigate.Roadmap(
        rm.origin, rm.index, rm.tiles, np.zeros((0, 2)), np.zeros((0, 0)), 0.27
    )
    _check_detour(rm_empty, xy, goal)


@given(seed=st.integers(0, 2**32 - 1))
@settings(max_examples=6, deadline=None)
def test_detour_matches_numpy_on_random_obstacles(seed: int) -> None:
    rng = np.random.default_rng(seed)
    obs = random_obstacles(rng, 3)
    rm = navigate.build_roadmap(obs, 0.27, 0.31)
    _check_detour(rm, rng.uniform(-2.5, 2.5, (15, 2)), rng.uniform(-2.5, 2.5, (15, 2)))


@pytest.mark.parametrize("name", ["u_trap_3", "door_3", "wedge_walls", "none"])
def test_detour_composition_matches_the_controller(name: str) -> None:
    rng = np.random.default_rng(11)
    obs, rm = scene("u_trap_3" if name == "none" else name)
    xy = around(obs, rng, 30, 1.0)
    slots = random_slots(rng, around(obs, rng, 30, 1.0))
    xy[0] = slots.xy[0]  # at its slot: the way falls back to zero
    if name == "none":
        obs = geometry.empty_shapes()
    for params in (DEFAULT, PAPER):
        ctrl = _controller(params)
        mem = replace(
            ctrl.initial_memory(FleetState.at_rest(xy, np.zeros(len(xy)))),
            roadmap=rm,
            roadmap_of=obs,
        )
        want, _ = ctrl._detour(xy, slots, obs, mem)
        if params.detours.enabled and len(obs):
            assert np.any(want.xy != slots.xy)  # some robot is blocked
        got = detours.detour_targets(
            xy,
            slots.xy,
            slots.vel,
            slots.acc,
            rm.origin,
            rm.index,
            rm.tiles,
            rm.nodes,
            rm.dist,
            rm.clearance,
            navigate.CELL,
            navigate.TOL,
            params.detours.capture,
            params.detours.enabled and len(obs) > 0,
        )
        for g, w in zip(got, (want.xy, want.vel, want.acc), strict=True):
            assert_allclose(g, w, rtol=0, atol=ATOL)


def _aim(rm: navigate.Roadmap, xy: np.ndarray, goal: np.ndarray, capture: float) -> np.ndarray:
    return detours.detour(
        xy, goal, rm.origin, rm.index, rm.tiles, rm.nodes, rm.dist, rm.clearance,
        navigate.CELL, navigate.TOL, capture,
    )[0]  # fmt: skip


def test_node_capture_heads_for_the_next_node() -> None:
    # a wall from (0, -1) to (0, 1): a robot at (-1, 0) heads for a node near an end; put
    # on that node it heads for the next node of the path (one reached from the first on
    # a straight free line), and with capture 0 it keeps the first node
    wall = geometry.wall([0.0, -1.0], [0.0, 1.0], 0.1)
    rm = navigate.build_roadmap(wall, 0.27, 0.31)
    goal = np.array([[1.0, 0.0]])
    a = _aim(rm, np.array([[-1.0, 0.0]]), goal, CAPTURE)[0]
    k = int(np.argmin(np.linalg.norm(rm.nodes - a, axis=1)))
    assert_allclose(rm.nodes[k], a, atol=0)
    near = a[None].copy()
    held = _aim(rm, near, goal, 0.0)[0]
    nxt = _aim(rm, near, goal, CAPTURE)[0]
    assert_allclose(held, a, atol=0)
    assert np.linalg.norm(nxt - a) > 0.1
    h = int(np.argmin(np.linalg.norm(rm.nodes - nxt, axis=1)))
    assert_allclose(rm.nodes[h], nxt, atol=0)
    assert rm.dist[k, h] == pytest.approx(np.linalg.norm(nxt - a), rel=1e-12)
    # the next node lies on the shortest path from the first node towards the goal
    assert detours.next_node(rm.nodes, rm.dist, k, k) == k
    assert np.isfinite(rm.dist[k, h])
    # the numpy reference agrees
    assert_allclose(ref_detour.detour(rm, near, goal, CAPTURE)[0], nxt[None], atol=ATOL)
