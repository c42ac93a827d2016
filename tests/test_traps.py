"""The trap benchmark: its scenario files, several formations per scenario (``groups:``),
per-trial jitter, and the scoring of a trial (success, collision, deadlock, time)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
import yaml

from formation_control import geometry
from formation_control.formation.leader import PolylineLeader
from formation_control.model import preset
from formation_control.scenario import (
    Scenario,
    build,
    builtin_names,
    builtin_text,
    describe_builtins,
    json_schema,
    load_builtin,
    problems,
)
from formation_control.scenario import trap_families as traps
from formation_control.scenario.checks import obstacle_overlaps, robot_overlaps
from formation_control.scenario.library import trap_names
from formation_control.scenario.trap_families import FAMILIES, TrialOutcome, evaluate, trial_setup
from formation_control.scenario.yamlread import CoreDumper
from formation_control.sim.simulator import simulate

TRAPS = [name for names in FAMILIES.values() for name in names]
AMPLITUDES = {"start_xy": 0.03, "start_deg": 3.0, "obstacle_xy": 0.03, "obstacle_deg": 3.0}
LEADER = {"type": "waypoints", "waypoints": [[0.0, 0.0], [5.0, 0.0]], "speed": 0.1}


def _data(name: str) -> dict[str, Any]:
    data = yaml.safe_load(builtin_text(name))
    assert isinstance(data, dict)
    return data


def _valid_start(setup: Any) -> bool:
    xy, th = setup.initial.xy, setup.initial.theta
    return not robot_overlaps(xy, th, setup.robot) and not obstacle_overlaps(
        xy, th, setup.robot, setup.obstacles
    )


def _turn(a: np.ndarray, b: np.ndarray) -> float:
    """Rotation (rad) taking the first edge of polygon a to that of polygon b."""
    ea, eb = a[1] - a[0], b[1] - b[0]
    return abs(math.atan2(ea[0] * eb[1] - ea[1] * eb[0], float(ea @ eb)))


# ------------------------------------------------------------------------------ the files


SIZES = {"antipodal": ("8", "16", "32"), "corridor": ("line_5", "wedge_5"), "slalom": ("4",)}
"""The scenarios of the families not sized 3 and 5 robots."""


def test_families_cover_the_trap_families_with_3_and_5_robots() -> None:
    assert list(FAMILIES) == [
        "collinear", "u_trap", "gnron", "door", "head_on", "antipodal", "clutter", "slalom",
        "narrow_door", "corridor",
    ]  # fmt: skip
    for family, names in FAMILIES.items():
        sizes = SIZES.get(family, ("3", "5"))
        assert names == tuple(f"{family}_{n}" for n in sizes)
    assert sorted(TRAPS) == sorted(trap_names())
    listed = describe_builtins()
    assert set(TRAPS) <= set(builtin_names()) and all(listed[n] for n in TRAPS)
    assert builtin_names()[-len(TRAPS) :] == trap_names()  # general ones first


@pytest.mark.parametrize("name", TRAPS)
def test_every_trap_validates_and_builds(name, tmp_path) -> None:
    path = tmp_path / f"{name}.yaml"
    path.write_text(builtin_text(name))
    assert problems(path) == []
    assert builtin_text(f"traps/{name}") == builtin_text(name)
    data = _data(name)
    assert data["name"] == name and data["description"]
    assert data["noise"] == "platform" and data["controller"] == {"type": "default"}
    assert data["jitter"] == AMPLITUDES
    assert 0 < data["duration"] <= 120.0
    _, setup, params, _ = load_builtin(name)
    assert setup.duration == data["duration"] and params == preset("default")
    assert all(0.1 <= ld.cruise <= 0.15 for ld in setup.leaders)
    assert all(ld.duration < setup.duration - 10.0 for ld in setup.leaders)
    assert _valid_start(setup)
    robots = int(name.rsplit("_", 1)[1])
    if name.startswith("antipodal"):
        assert setup.n == robots and len(setup.leaders) == robots
    elif name.startswith("head_on"):
        assert setup.n == 2 * robots and len(setup.leaders) == 2
        np.testing.assert_array_equal(setup.group, [0] * robots + [1] * robots)
    else:
        assert setup.n == robots and len(setup.leaders) == 1


def test_antipodal_and_clutter_files_hold_what_their_generators_make() -> None:
    for n, radius in traps.ANTIPODAL_RADII.items():
        data = _data(f"antipodal_{n}")
        first = {"count": 1, "formation": data["formation"], "leader": data["leader"]}
        assert [first, *data["groups"]] == traps.antipodal_groups(n, radius)
        _, setup, _, _ = load_builtin(f"antipodal_{n}")
        start = np.array([ld.waypoints[0] for ld in setup.leaders])
        np.testing.assert_allclose(np.linalg.norm(start, axis=1), radius, atol=1e-4)
        np.testing.assert_array_equal([ld.waypoints[1] for ld in setup.leaders], -start)
    field = traps.clutter_obstacles(seed=0)
    assert 0.08 <= traps.obstacle_area(field) / 40.0 < 0.09
    for n in (3, 5):
        assert _data(f"clutter_{n}")["obstacles"] == field
    _, setup, _, _ = load_builtin("clutter_5")
    box = setup.obstacles.bounds()
    assert np.all(box[:, :2] >= [0.0, -2.0]) and np.all(box[:, 2:] <= [10.0, 2.0])
    ends = np.array([[0.0, 0.0], [10.0, 0.0]])
    for c in ends:  # start and goal areas clear
        k = len(setup.obstacles)
        clear = geometry.pairwise_clearance(
            geometry.circle(c, 1.0), setup.obstacles, np.zeros(k, np.intp), np.arange(k)
        )[0]
        assert np.all(clear > 0)
    assert traps.clutter_obstacles(seed=1) != field


def test_gnron_slots_are_near_the_obstacle_and_reachable() -> None:
    for name in FAMILIES["gnron"]:
        _, setup, _, _ = load_builtin(name)
        end = setup.slots(setup.leaders[0].duration + 1.0)
        rb = setup.robot
        body = geometry.rect_vertices(end.xy, end.heading, rb.length, rb.width)
        clear = geometry.footprint_clearance_matrix(
            body, setup.obstacles.vertices, rb.radius, setup.obstacles.radius
        ).min(axis=1)
        assert np.all(clear > 0) and 0.05 <= clear.min() <= 0.10  # a slot close, all free
        # the slot point itself is 0.23 m from the surface: more than the half-diagonal
        k = len(setup.obstacles)
        for p in end.xy[clear < 0.10]:
            d = geometry.pairwise_clearance(
                geometry.circle(p, 0.0), setup.obstacles, np.zeros(k, np.intp), np.arange(k)
            )[0].min()
            assert rb.half_diagonal < d <= 0.25


# ------------------------------------------------------------------------------ groups


def _scenario(**kw: Any) -> Scenario:
    data: dict[str, Any] = {"robots": {"count": 3}, "formation": {"type": "triangle"}}
    data["leader"] = LEADER
    data.update(kw)
    return Scenario.model_validate(data)


def test_groups_number_robots_group_by_group() -> None:
    back = {**LEADER, "waypoints": [[5.0, 3.0], [0.0, 3.0]], "type": "robot", "robot": 1}
    sc = _scenario(
        robots={"count": 5},
        groups=[{"count": 2, "formation": {"type": "line", "spacing": 0.5}, "leader": back}],
    )
    setup, _, _ = build(sc)
    np.testing.assert_array_equal(setup.group, [0, 0, 0, 1, 1])
    assert len(setup.leaders) == 2 and setup.leader_robots == (-1, 4)
    np.testing.assert_allclose(setup.initial.theta[3:], math.pi)
    np.testing.assert_allclose(setup.initial.xy[3:], [[5.0, 2.75], [5.0, 3.25]])
    assert setup.duration == math.ceil(max(ld.duration for ld in setup.leaders)) + 10.0
    schema = json_schema()
    assert {"groups", "jitter"} <= set(schema["properties"])


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        ({"groups": [{"count": 3, "formation": {"type": "triangle"}, "leader": LEADER}]},
         "line 1: groups: expected the groups to leave formation (group 0) at least one of the "
         "3 robots, got 3 robots in groups"),
        ({"robots": {"count": 5}, "groups": [{"count": 2, "formation": {"type": "triangle"},
                                              "leader": LEADER}]},
         "line 1: groups.0.formation: expected one slot per robot (2 robots), got 3 slots (a "
         "triangle has 3)"),
        ({"robots": {"count": 4}, "groups": [{"count": 1, "formation": {"type": "column"},
                                              "leader": {**LEADER, "type": "robot", "robot": 1}}]},
         "line 1: groups.0.leader.robot: expected a robot index from 0 to 0, got 1"),
        ({"jitter": {"start_xy": -0.1}},
         "line 1: jitter.start_xy: expected a value >= 0 m, got -0.1"),
    ],
)  # fmt: skip
def test_group_and_jitter_problems(extra, expected) -> None:
    data: dict[str, Any] = {"robots": {"count": 3}, "formation": {"type": "triangle"}}
    data["leader"] = LEADER
    data.update(extra)
    text = yaml.dump(data, Dumper=CoreDumper, default_flow_style=True, width=10000)
    assert [p.format() for p in problems(text)][:1] == [expected]


# ------------------------------------------------------------------------------- jitter


@pytest.mark.parametrize("name", TRAPS)
def test_jitter_is_reproducible_bounded_and_valid(name) -> None:
    _, exact, _, _ = load_builtin(name)
    a, _ = trial_setup(name, 3)
    b, _ = trial_setup(name, 3)
    np.testing.assert_array_equal(a.initial.xy, b.initial.xy)
    np.testing.assert_array_equal(a.initial.theta, b.initial.theta)
    np.testing.assert_array_equal(a.obstacles.vertices, b.obstacles.vertices)
    c, _ = trial_setup(name, 4)
    assert not np.array_equal(a.initial.xy, c.initial.xy)
    if len(exact.obstacles):
        assert not np.array_equal(a.obstacles.vertices, c.obstacles.vertices)
    for trial in range(6):
        s, _ = trial_setup(name, trial)
        assert _valid_start(s)
        shift = np.linalg.norm(s.initial.xy - exact.initial.xy, axis=1)
        assert np.all(shift <= 0.03 + 1e-12) and np.any(shift > 0)
        turn = np.abs(s.initial.theta - exact.initial.theta)
        assert np.all(turn <= math.radians(3.0) + 1e-12) and np.any(turn > 0)
        moved = np.linalg.norm(s.obstacles.centroid - exact.obstacles.centroid, axis=1)
        assert np.all(moved <= 0.03 + 1e-12)
        for k in range(len(exact.obstacles)):
            np.testing.assert_array_equal(s.obstacles.radius[k], exact.obstacles.radius[k])
            if exact.obstacles.kind[k] != "circle":
                turned = _turn(exact.obstacles.vertices[k], s.obstacles.vertices[k])
                assert turned <= math.radians(3.0) + 1e-9
        # everything but the start and the obstacles is the file's
        assert s.duration == exact.duration and s.noise == exact.noise
        np.testing.assert_array_equal(s.offsets, exact.offsets)


def test_no_trial_no_jitter() -> None:
    sc = _scenario(jitter={"start_xy": 0.05, "start_deg": 5.0})
    exact, _, _ = build(sc)
    none, _, _ = build(sc, trial=None)
    np.testing.assert_array_equal(exact.initial.xy, none.initial.xy)
    np.testing.assert_allclose(exact.initial.xy, exact.slots(0.0).xy, atol=1e-12)  # on slots
    plain, _, _ = build(_scenario(), trial=7)  # no jitter section: the trial changes nothing
    np.testing.assert_array_equal(plain.initial.xy, exact.initial.xy)
    with pytest.raises(ValueError, match="trial number >= 0"):
        trial_setup("collinear_3", -1)


def test_jitter_never_makes_an_invalid_start_even_when_cramped() -> None:
    """Robots 5 cm apart beside a post 5 cm away, jittered by up to 0.3 m and 40 degrees:
    draws that overlap are drawn again, shrunk or left out."""
    sc = _scenario(
        formation={"type": "line", "spacing": 0.35},
        obstacles=[
            {"type": "circle", "center": [0.0, 0.75], "radius": 0.15},
            {"type": "rectangle", "center": [0.4, 0.0], "length": 0.2, "width": 1.2},
        ],
        jitter={"start_xy": 0.3, "start_deg": 40.0, "obstacle_xy": 0.3, "obstacle_deg": 40.0},
    )
    exact, _, _ = build(sc)
    moved = 0
    for trial in range(40):
        s, _, _ = build(sc, trial=trial)
        assert _valid_start(s), trial
        shift = np.linalg.norm(s.initial.xy - exact.initial.xy, axis=1)
        assert np.all(shift <= 0.3 + 1e-12)
        moved += int(np.any(shift > 0.01))
    assert moved > 20  # jitter still happens


# ------------------------------------------------------------------------------ scoring


def _line(n_t: int, n: int, dt: float = 0.1) -> np.ndarray:
    """(n_t, n, 2) robots 1 m apart along y, at rest."""
    return np.repeat(np.stack([np.zeros(n), np.arange(n, dtype=float)], 1)[None], n_t, axis=0)


def test_evaluate_success_and_time(make_setup, make_result) -> None:
    setup = make_setup(2)
    slots = _line(61, 2)
    xy = slots.copy()
    xy[:21, 0, 0] += 0.2  # robot 0 is 0.2 m off until t = 2.0 s ...
    xy[21:31, 0, 0] += 0.06  # ... then 0.06 m until 3.0 s, then on its slot
    out = evaluate(setup, make_result(xy, slot_xy=slots))
    assert out == TrialOutcome(True, False, False, pytest.approx(3.1), pytest.approx(0.8))
    xy[-1, 1, 1] += 0.051  # the last sample off by 51 mm: no success
    out = evaluate(setup, make_result(xy, slot_xy=slots))
    assert not out.success and out.time_s is None and not out.collision
    on = evaluate(setup, make_result(slots))  # on the slots throughout
    assert on.success and on.time_s == 0.0
    single = evaluate(make_setup(1), make_result(slots[:, :1]))
    assert single.success and single.min_clearance_m == math.inf


def test_evaluate_waits_for_the_leaders(make_setup, make_result) -> None:
    setup = make_setup(2)
    slots = _line(61, 2)  # 6 s of samples
    slow = PolylineLeader([[0.0, 0.0], [1.0, 0.0]], speed=0.5, accel=0.5)  # done at 3 s
    late = PolylineLeader([[0.0, 0.0], [10.0, 0.0]], speed=0.5, accel=0.5)  # done at 21 s
    done = evaluate(dataclasses.replace(setup, leaders=[slow]), make_result(slots))
    assert slow.duration == pytest.approx(3.0)
    assert done.success and done.time_s == pytest.approx(3.0)
    running = evaluate(dataclasses.replace(setup, leaders=[slow, late]), make_result(slots))
    assert not running.success and running.time_s is None


def test_evaluate_collision(make_setup, make_result) -> None:
    slots = _line(31, 2)
    xy = slots.copy()
    xy[10, 1] = [0.1, 0.1]  # robot 1 on top of robot 0 at one sample
    out = evaluate(make_setup(2), make_result(xy, slot_xy=xy))
    assert out.collision and not out.success and out.time_s is None
    assert out.min_clearance_m < 0
    post = geometry.rectangle([0.0, 1.25], 0.2, 0.2)  # robot 1 0.05 m from a post ...
    ok = evaluate(make_setup(2, obstacles=post), make_result(slots))
    assert ok.min_clearance_m == pytest.approx(0.05)
    assert not ok.collision
    touch = geometry.rectangle([0.0, 1.2], 0.2, 0.2)  # ... and one touching it: a collision
    out = evaluate(make_setup(2, obstacles=touch), make_result(slots))
    assert out.collision and out.min_clearance_m == pytest.approx(0.0, abs=1e-12)


def test_evaluate_deadlock(make_setup, make_result) -> None:
    setup = make_setup(2)
    slots = _line(81, 2)  # 8 s
    stuck = slots.copy()
    stuck[:, 0, 0] += 0.2  # 0.2 m from its slot, never moving: deadlocked
    assert evaluate(setup, make_result(stuck, slot_xy=slots)).deadlock
    short = slots.copy()
    short[:45, 0, 0] += 0.2  # away for only 4.4 s
    assert not evaluate(setup, make_result(short, slot_xy=slots)).deadlock
    moving = slots.copy()
    moving[:, 0, 0] += 0.2 + 0.03 * np.arange(81) * 0.1  # away, but 0.15 m every 5 s
    assert not evaluate(setup, make_result(moving, slot_xy=slots)).deadlock
    creeping = slots.copy()
    creeping[:, 0, 0] += 0.2 + 0.015 * np.arange(81) * 0.1  # 0.075 m in 5 s: stuck
    assert evaluate(setup, make_result(creeping, slot_xy=slots)).deadlock
    close = slots.copy()
    close[:, 0, 0] += 0.09  # still, but within 0.10 m of its slot: not a deadlock
    out = evaluate(setup, make_result(close, slot_xy=slots))
    assert not out.deadlock and not out.success
    assert not evaluate(setup, make_result(stuck[:40], slot_xy=slots[:40])).deadlock  # < 5 s


# ---------------------------------------------------------------------------- real runs


@pytest.mark.parametrize("family", list(FAMILIES))
def test_one_short_run_per_family(family) -> None:
    name = FAMILIES[family][0]
    setup, params = trial_setup(name, 0)
    short = dataclasses.replace(setup, duration=3.0)
    for p in (params, preset("paper").replace(dt=params.dt)):
        result = simulate(short, p, seed=0)
        assert result.xy.shape == (int(round(3.0 / p.dt)) + 1, setup.n, 2)
        for key in ("xy", "theta", "left", "right", "f_total"):
            assert np.all(np.isfinite(getattr(result, key))), key
        out = evaluate(short, result)
        assert not out.success  # the leaders are far from their goals after 3 s
        assert math.isfinite(out.min_clearance_m)


@pytest.mark.slow
def test_a_whole_trial_is_scored_consistently() -> None:
    from formation_control.sim import metrics

    setup, params = trial_setup("collinear_3", 0)
    result = simulate(setup, params, seed=0)
    out = evaluate(setup, result)
    summary = metrics.summarize(result, setup, "collinear_3", "default", 0)
    lowest = min(summary["min_clearance_m"].values())
    assert out.min_clearance_m == pytest.approx(lowest, abs=1e-4)
    steps = summary["collision_steps"]
    assert out.collision == bool(steps["robot_robot"] or steps["robot_obstacle"])
    assert (out.time_s is not None) == out.success
    if out.success:
        assert float(np.max(result.error[-1])) <= traps.SUCCESS_RADIUS
        assert out.time_s is not None and out.time_s >= setup.leaders[0].duration


def test_nudge_moves_every_start_by_exactly_the_distance():
    from formation_control.scenario.jitter import nudge

    xy = np.array([[0.0, 0.0], [1.0, -2.0], [3.5, 0.25]])
    moved = nudge(xy, 7, 0.001)
    np.testing.assert_allclose(np.linalg.norm(moved - xy, axis=1), 0.001, rtol=1e-12)
    np.testing.assert_array_equal(moved, nudge(xy, 7, 0.001))  # seeded by the trial
    assert not np.array_equal(moved, nudge(xy, 8, 0.001))
    np.testing.assert_array_equal(nudge(xy, 7, 0.0), xy)
    with pytest.raises(ValueError, match="nudge distance"):
        nudge(xy, 7, -0.001)


def test_trial_setup_nudge_changes_only_the_start_positions():
    base, _ = trial_setup("door_3", 2)
    nudged, _ = trial_setup("door_3", 2, nudge=0.001)
    d = np.linalg.norm(nudged.initial.xy - base.initial.xy, axis=1)
    np.testing.assert_allclose(d, 0.001, rtol=1e-9)
    np.testing.assert_array_equal(nudged.initial.theta, base.initial.theta)
    np.testing.assert_array_equal(nudged.obstacles.vertices, base.obstacles.vertices)
