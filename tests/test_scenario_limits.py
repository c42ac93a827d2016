"""Resource limits checked at validation: each refusal names the key and the limit, and
the checks that replace quadratic ones give the same answers."""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from formation_control import geometry
from formation_control.model import RobotParams
from formation_control.rules import roadmap as navigate
from formation_control.scenario import checks, limits, load, load_builtin, problems
from formation_control.scenario.robots import Placement, RandomStart
from formation_control.sim.simulator import simulate
from numpy_ref import detour as ref_detour

LINE = "robots: {count: %d}\nformation: {type: line, spacing: 0.5}\n"
LEAD = "leader: {type: waypoints, waypoints: [[0, 0], [5, 0]], speed: 0.1}\n"


def _first(text: str) -> str:
    found = problems(text)
    assert found, text
    return found[0].format()


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (LINE % 3 + LEAD.replace("0.1}", "1e-9}"),
         "line 3: leader.speed: expected a value >= 0.001 m/s, got 1e-09"),
        (LINE % 3 + LEAD + "duration: 1.0e+9\n",
         "line 4: duration: expected a value <= 1e+07 s, got 1000000000.0"),
        (LINE % 3 + LEAD + "duration: 9.0e+6\n",
         "line 4: duration: expected at most 1,000,000 control periods (duration / dt), got "
         "1.8e+08 (9e+06 s, at dt 0.05 s)"),
        (LINE % 3 + LEAD + "dt: 1.0e-300\n",
         "line 4: dt: expected a value >= 0.0001 s, got 1e-300"),
        (LINE % 100_000 + LEAD, "line 1: robots.count: expected a value <= 10000, got 100000"),
        (LINE % 10_000 + LEAD,
         "line 1: robots: expected a run recording at most 2 GiB, got 2.23 GiB (10,000 robots "
         "x 1,221 samples x 196 bytes; fewer robots or a shorter duration)"),
        (LINE % 3 + LEAD + "noise: {latency_ticks: 1000000000}\n",
         "line 4: noise.latency_ticks: expected a value <= 1000 ticks, got 1000000000"),
        (LINE % 3 + LEAD + "controller: {type: default, conflict: {window: 1e9}}\n",
         "line 4: controller.conflict.window: expected a value <= 600 s, got 1000000000.0"),
        (LINE % 3 + LEAD + "dt: 0.0001\ncontroller: {type: default, conflict: {window: 500}}\n",
         "line 5: controller.conflict.window: expected a deadlock window of at most "
         "10,000,000 robot-ticks (window / dt x robots), got 15,000,000 (5,000,000 ticks x 3 "
         "robots)"),
        (LINE % 3 + LEAD + "sensors: {type: sonar, count: 100000000}\n",
         "line 4: sensors.count: expected a value <= 360, got 100000000"),
        (LINE % 800 + LEAD + "duration: 1\nsensors: {type: sonar, count: 360}\n"
         "obstacles: [{type: circle, center: [0, 300], radius: 0.2}, "
         "{type: circle, center: [0, 301], radius: 0.2}, {type: circle, center: [0, 302], "
         "radius: 0.2}]\n",
         "line 5: sensors.count: expected at most 4,000,000 sonar ray tests a tick (robots x "
         "sonars x 5 rays x obstacles), got 4,320,000"),
        (LINE % 3 + LEAD + "obstacles: [{type: circle, center: [3, 3], radius: 1.0e+6}]\n",
         "line 4: obstacles.0.radius: expected a value <= 100000 m, got 1000000.0"),
        (LINE % 3 + LEAD + "obstacles: [{type: circle, center: [3, 1e300], radius: 1}]\n",
         "line 4: obstacles.0.center.1: expected a value <= 100000, got 1e+300"),
        (LINE % 3 + LEAD + "obstacles: [{type: wall, a: [3, 3], b: [3, 3], thickness: 0.1}]\n",
         "line 4: obstacles.0: expected two distinct ends a and b, got both at [3.0, 3.0]"),
        ("robots: {count: 3000}\nformation: {type: line, spacing: 0.5, assignment: nearest}\n"
         + LEAD,
         "line 2: formation.assignment: expected assignment nearest for at most 2,000 robots "
         "(a cost matrix of robots squared), got 3,000; use assignment: fixed"),
        ((LINE % 3).replace("3}", "3, wheel_base: 1e-300}") + LEAD,
         "line 1: robots.wheel_base: expected a value >= 0.001 m, got 1e-300"),
        (LINE % 3 + LEAD.replace("speed: 0.1", "speed: 0.1, accel: 1.0e-300"),
         "line 3: leader.accel: expected a value >= 0.001 m/s^2, got 1e-300"),
    ],
)  # fmt: skip
def test_each_limit_names_the_key_and_the_limit(text, expected) -> None:
    start = time.perf_counter()
    assert _first(text).startswith(expected)
    assert time.perf_counter() - start < 5.0


def test_slow_leader_gives_a_long_default_duration() -> None:
    text = LINE % 3 + "leader: {type: waypoints, waypoints: [[0, 0], [5000, 0]], speed: 0.001}\n"
    assert _first(text) == (
        "line 1: duration: expected at most 1,000,000 control periods (duration / dt), got "
        "1e+08 (5e+06 s, the leaders' time plus 10 s, at dt 0.05 s)"
    )


def test_recorded_bytes_per_sample_match_a_run() -> None:
    for name, sonars in (("entity", 0), ("sonar_circle", 8)):
        _, setup, params, seed = load_builtin(name)
        setup = replace(setup, duration=5 * params.dt)
        res = simulate(setup, params, seed)
        samples, n = res.theta.shape
        per = sum(a.nbytes for a in res.arrays().values() if a.ndim >= 2) / (samples * n)
        assert per == 8 * (limits.RECORDED_FLOATS + sonars) + limits.RECORDED_FLAGS


def _brute_robots(xy, theta, robot):
    body = geometry.rect_vertices(xy, theta, robot.length, robot.width)
    clear = geometry.footprint_clearance_matrix(body, body, robot.radius, robot.radius)
    i, j = np.triu_indices(len(xy), 1)
    bad = clear[i, j] <= 0
    return [
        (int(a), int(b), float(c)) for a, b, c in zip(i[bad], j[bad], clear[i, j][bad], strict=True)
    ]


def _brute_obstacles(xy, theta, robot, obstacles):
    body = geometry.rect_vertices(xy, theta, robot.length, robot.width)
    clear = geometry.footprint_clearance_matrix(
        body, obstacles.vertices, robot.radius, obstacles.radius
    )
    i, k = np.nonzero(clear <= 0.0)
    return [(int(a), int(b), float(clear[a, b])) for a, b in zip(i, k, strict=True)]


@pytest.mark.parametrize("robot", [RobotParams(), RobotParams.circle(0.2)])
def test_overlap_checks_agree_with_the_full_matrices(robot) -> None:
    rng = np.random.default_rng(3)
    xy = rng.uniform(0, 4, (150, 2))
    theta = rng.uniform(-np.pi, np.pi, 150)
    obstacles = geometry.concat(
        geometry.circle([1.0, 1.0], 0.3),
        geometry.rectangle([3.0, 2.0], 0.5, 0.2, 0.4),
        geometry.wall([0.0, 3.5], [4.0, 3.0], 0.05),
    )
    got = checks.robot_overlaps(xy, theta, robot)
    want = _brute_robots(xy, theta, robot)
    assert len(want) > checks.MAX_REPORTED  # the dense case is tested, then capped
    assert got == want[: checks.MAX_REPORTED]
    sparse = xy * 5.0
    assert checks.robot_overlaps(sparse, theta, robot) == _brute_robots(sparse, theta, robot)
    got = checks.obstacle_overlaps(sparse, theta, robot, obstacles)
    assert got == _brute_obstacles(sparse, theta, robot, obstacles)[: checks.MAX_REPORTED]
    assert (
        checks.obstacle_overlaps(xy, theta, robot, obstacles)
        == (_brute_obstacles(xy, theta, robot, obstacles)[: checks.MAX_REPORTED])
    )


def _brute_random(rule: RandomStart, ctx: Placement):
    """The placement as first written: every candidate against every footprint."""
    n, rb = ctx.slot_xy.shape[0], ctx.robot
    rng = np.random.default_rng(rule.seed)
    r = rb.half_diagonal
    lo, hi = np.array(rule.region[:2]) + r, np.array(rule.region[2:]) - r
    xy, theta = np.zeros((n, 2)), np.zeros(n)
    obs = ctx.obstacles
    for i in range(n):
        for _ in range(rule.tries):
            p = rng.uniform(lo, hi)
            th = float(rng.uniform(-math.pi, math.pi))
            body = geometry.rect_vertices(p[None], np.array([th]), rb.length, rb.width)
            ok = True
            if i:
                others = geometry.rect_vertices(xy[:i], theta[:i], rb.length, rb.width)
                c = geometry.footprint_clearance_matrix(body, others, rb.radius, rb.radius)
                ok = bool(np.all(c > rule.min_clearance))
            if ok and len(obs):
                c = geometry.footprint_clearance_matrix(body, obs.vertices, rb.radius, obs.radius)
                ok = bool(np.all(c > rule.min_clearance))
            if ok:
                xy[i], theta[i] = p, th
                break
    return xy, theta


def test_random_start_is_the_same_placement_as_the_full_check() -> None:
    rule = RandomStart(type="random", seed=4, region=[0.0, 0.0, 6.0, 4.0], min_clearance=0.05)
    obstacles = geometry.concat(
        geometry.circle([2.0, 2.0], 0.5), geometry.rectangle([4.5, 1.0], 1.0, 0.6, 0.3)
    )
    n = 40
    ctx = Placement(np.zeros((n, 2)), np.zeros(n), (), RobotParams(), obstacles)
    xy, theta = rule.poses(ctx)
    want_xy, want_theta = _brute_random(rule, ctx)
    assert np.array_equal(xy, want_xy) and np.array_equal(theta, want_theta)


def test_limited_field_keeps_the_roadmap_exact() -> None:
    # the field is measured only near each obstacle: the same nodes, paths and verdicts
    for name in ("clutter_5", "u_trap_5", "door_5", "wedge_walls", "line_polygons"):
        _, setup, params, _ = load_builtin(name)
        obs, rb = setup.obstacles, setup.robot
        clearance = rb.half_diagonal + params.detour_clearance
        rm = navigate.build_roadmap(
            obs, clearance, rb.half_diagonal + params.detours.node_clearance
        )
        lo, hi = navigate.grid_box(obs)
        whole = navigate.Roadmap(*navigate.clearance_field(obs, lo, hi), rm.nodes, rm.dist, 0)
        shape = navigate.tile_shape(lo, hi)
        full, field = whole.dense(shape), rm.dense(shape)
        assert np.array_equal(rm.origin, lo) and field.shape == full.shape
        low = (full < clearance + navigate.FIELD_REACH) | (field < clearance)
        assert np.array_equal(field[low], full[low]), name
        assert np.all(field[~low] >= clearance) and np.all(full[~low] >= clearance), name
        assert np.isinf(field).mean() > 0.5, name  # most of the grid is not measured
        # ... and most of it is not stored: only tiles near an obstacle are
        assert len(rm.tiles) - 1 < 0.5 * shape[0] * shape[1], name


def test_far_obstacle_is_stored_by_what_lies_near_it() -> None:
    # an obstacle 300 m out: the dense field over the box would be 7,500 x 7,575 cells
    # (450 MB); the tiles near the two obstacles and their table take under 2 MB
    import tracemalloc

    obs = geometry.Shapes(
        np.array([[[0.0, 3.0]], [[300.0, 300.0]]]), np.array([0.2, 0.2]), ("circle", "circle")
    )
    tracemalloc.start()
    rm = navigate.build_roadmap(obs, 0.27, 0.31)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 5e6
    assert rm.index.shape[0] <= 64  # the table: the least power of two above 2 x tiles
    # each disc's window (0.4 m and 0.35 m round it: 28 cells a side) spans <= 3 x 3 tiles
    assert 2 <= len(rm.tiles) - 1 <= 18
    near = np.array([[0.0, 3.0 + 0.2 + 0.1], [300.0 + 0.2 + 0.1, 300.0], [150.0, 150.0]])
    assert_allclose(ref_detour.lookup(rm, near)[:2], 0.1, atol=navigate.CELL)
    assert ref_detour.lookup(rm, near)[2] == np.inf  # far from both: free
    assert (
        problems(
            LINE % 3 + LEAD + "obstacles:\n  - {type: circle, center: [0, 3], "
            "radius: 0.2}\n  - {type: circle, center: [300, 300], radius: 0.2}\n"
        )
        == []
    )


def test_a_far_obstacle_costs_only_the_tiles_near_it() -> None:
    # an obstacle 4.2 km from the other: the detour field stores the tiles round each, not
    # a grid over the 3 km box that holds both (22 million tiles, 88 MB of index alone),
    # so the scenario validates and its roadmap takes little memory
    import tracemalloc

    text = (
        LINE % 3
        + LEAD
        + (
            "obstacles:\n  - {type: circle, center: [0, 3], radius: 0.2}\n"
            "  - {type: circle, center: [3000, 3000], radius: 0.2}\n"
        )
    )
    tracemalloc.start()
    assert problems(text) == []
    _, setup, params, _ = load(text)
    rb = setup.robot
    rm = navigate.build_roadmap(
        setup.obstacles,
        rb.half_diagonal + params.detour_clearance,
        rb.half_diagonal + params.detours.node_clearance,
    )
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 50e6
    assert len(rm.tiles) <= 19 and rm.index.shape[0] <= 64  # tiles and their table
    assert np.isfinite(rm.dist[0]).sum() > 1  # the nodes round each disc are joined
