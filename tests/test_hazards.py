"""Warnings about a scenario's world (formation_control.scenario.hazards): narrow gaps, goal
slots in obstacles, leader paths through obstacles; one line each from ``formation
validate`` and ``formation run``, and the run goes ahead."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from formation_control.cli.main import main
from formation_control.scenario import builtin_names, load_builtin, review
from formation_control.scenario.hazards import MAX_EACH, goal_slots, hazards, leader_path

# A column of 3 (0.5 m apart) driving from (0, 0) to (6, 0); the obstacles are added per test.
BASE = """\
robots: {count: 3}
formation: {type: column, spacing: 0.5}
leader: {type: waypoints, waypoints: [[0, 0], [6, 0]], speed: 0.2}
"""


def _warnings(obstacles: str, base: str = BASE) -> list[str]:
    found, warned = review(base + "obstacles:\n" + obstacles)
    assert found == []
    return [w.format() for w in warned]


def _door(width: float, y: float = 0.0, span: float = 3.0) -> str:
    """Two walls along x = 3, ``span`` long each way from ``y``, with a door ``width``
    wide (centre to centre of the wall ends) centred on ``y``."""
    lo, hi = y - width / 2, y + width / 2
    return (
        f"  - {{type: wall, a: [3.0, {y - span}], b: [3.0, {lo}], thickness: 0.1}}\n"
        f"  - {{type: wall, a: [3.0, {hi}], b: [3.0, {y + span}], thickness: 0.1}}\n"
    )


def test_a_door_narrower_than_the_robot_warns_with_its_width() -> None:
    # walls of thickness 0.1 end in half-discs of radius 0.05: the door is 0.35 - 0.1 wide
    assert _warnings(_door(0.35)) == [
        "line 5: obstacles.0: the gap between obstacles 0 and 1 near (3.00, 0.00) is 0.250 m "
        "wide, narrower than the robot (0.300 m): no robot fits through it"
    ]
    assert _warnings(_door(0.45)) == []  # a 0.35 m door: the 0.30 m robot fits
    # the same narrow door 4 m to the side of the path: out of the formation's reach
    assert _warnings(_door(0.35, y=4.0, span=1.5)) == []


LINE = BASE.replace("{type: column, spacing: 0.5}", "{type: line, spacing: 0.5}")


def test_a_goal_slot_inside_or_against_an_obstacle_warns() -> None:
    # the line's goal slots beside the path's end: (6, 0.5), (6, 0), (6, -0.5)
    inside = "  - {type: circle, center: [6.1, 0.5], radius: 0.2}\n"
    assert _warnings(inside, LINE) == [
        "line 2: formation: the goal slot of robot 0 at (6.00, 0.50) lies inside obstacle 0"
    ]
    # 0.10 m from the slot of robot 2: under half the 0.30 m footprint, any heading overlaps
    close = "  - {type: rectangle, center: [6.0, -0.7], length: 0.4, width: 0.2}\n"
    assert _warnings(close, LINE) == [
        "line 2: formation: the goal slot of robot 2 at (6.00, -0.50) is 0.100 m from "
        "obstacle 0, under half the robot's footprint (0.150 m): the robot overlaps it at "
        "every heading"
    ]
    farther = "  - {type: rectangle, center: [6.0, -0.8], length: 0.4, width: 0.2}\n"
    assert _warnings(farther, LINE) == []


def test_a_path_through_an_obstacle_warns_once_per_obstacle() -> None:
    wall = "  - {type: wall, a: [3.0, -1.0], b: [3.0, 1.0], thickness: 0.1}\n"
    post = "  - {type: circle, center: [4.0, 0.5], radius: 0.3}\n"  # 0.2 m beside the path
    (line,) = _warnings(wall + post)
    assert line.startswith("line 3: leader: the path runs through obstacle 0 (near (")
    assert line.endswith(")): the robots leave their slots to pass it")
    x, y = (float(v) for v in line.split("near (")[1].split(")")[0].split(", "))
    assert abs(x - 3.0) <= 0.05 + 0.05 and y == 0.0  # within a path step of the wall


def test_path_checks_follow_the_rounded_corners() -> None:
    # An L path whose corner (4, 0) is rounded with a 1 m radius: a post on the corner
    # itself lies 0.41 m outside the driven arc, a post on the arc is hit.
    base = BASE.replace(
        "waypoints: [[0, 0], [6, 0]], speed: 0.2}",
        "waypoints: [[0, 0], [4, 0], [4, 4]], speed: 0.2, turn_radius: 1.0}",
    )
    corner = "  - {type: circle, center: [4.0, 0.0], radius: 0.1}\n"
    assert _warnings(corner, base) == []
    on_arc = f"  - {{type: circle, center: [{3 + 0.5**0.5}, {1 - 0.5**0.5}], radius: 0.05}}\n"
    assert [w.split(":")[1] for w in _warnings(on_arc, base)] == [" leader"]


def test_leader_path_points_and_goal_slots() -> None:
    _, setup, _, _ = load_builtin("entity")
    leader = setup.leaders[0]
    pts = leader_path(leader)
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert steps.max() <= 0.05 + 1e-9
    assert np.sum(steps) == pytest.approx(leader.length, rel=1e-4)
    end = leader.sample(leader.duration)
    np.testing.assert_allclose(pts[-1], end.xy[0], atol=1e-9)
    goal = goal_slots(setup)
    h = float(end.heading[0])
    rot = np.array([[np.cos(h), -np.sin(h)], [np.sin(h), np.cos(h)]])
    np.testing.assert_allclose(goal, end.xy[0] + setup.offsets @ rot.T, atol=1e-12)


def test_many_warnings_are_capped_with_a_count() -> None:
    # 14 posts 0.4 m apart on a 12 m path: MAX_EACH lines, then one line for the rest
    posts = "".join(
        f"  - {{type: circle, center: [{0.6 + 0.5 * k:.1f}, 0.0], radius: 0.05}}\n"
        for k in range(14)
    )
    lines = _warnings(posts, BASE.replace("[6, 0]", "[12, 0]"))
    assert len(lines) == MAX_EACH + 1
    assert lines[-1] == "line 3: leader: ... and 4 more paths through obstacles"


# The built-ins: the paper's experiments and the obstacle traps put an obstacle on the path
# on purpose (the formation must leave its slots to pass it); wedge_walls has 0.20 m slits
# between its walls.
EXPECTED_BUILTIN = {
    "entity": ["leader: the path runs through obstacle 0"],
    "simulation": ["leader: the path runs through obstacle 0"],
    "sonar_circle": ["leader: the path runs through obstacle 0"],
    "wedge_walls": ["obstacles.0: the gap between obstacles 0 and 2", "obstacles.1: the gap "
                    "between obstacles 1 and 3"],
    "clutter_3": ["leader: the path runs through obstacle 1", "leader: the path runs through "
                  "obstacle 9", "leader: the path runs through obstacle 10"],
    "collinear_3": ["leader: the path runs through obstacle 0"],
    "u_trap_3": ["leader: the path runs through obstacle 0"],
}  # fmt: skip
for _n in (5,):
    for _f in ("clutter", "collinear", "u_trap"):
        EXPECTED_BUILTIN[f"{_f}_{_n}"] = EXPECTED_BUILTIN[f"{_f}_3"]


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_warnings_are_the_intended_ones(name: str) -> None:
    _, setup, _, _ = load_builtin(name)
    got = [w.format() for w in hazards(setup)]
    if name.startswith("crossing"):  # obstacles on lanes: their formations must leave them
        assert len(got) > 3
        for line in got:
            assert re.match(r"(groups\.\d+\.)?leader: the path runs through obstacle \d", line) or (
                re.match(r"groups: \.\.\. and \d+ more paths through obstacles$", line)
            ), line
        return
    want = EXPECTED_BUILTIN.get(name, [])
    assert len(got) == len(want), got
    for line, start in zip(got, want, strict=True):
        assert line.startswith(start), line


def test_validate_and_run_print_warnings_and_go_ahead(tmp_path: Path, capsys) -> None:
    # robot 0's goal slot (2.0, 0.5) lies in a disc: the run goes ahead, and robot 0 stalls
    # against the disc; validate and run print the same warning line.
    path = tmp_path / "goal.yaml"
    path.write_text(
        "robots: {count: 3}\n"
        "formation: {type: line, spacing: 0.5}\n"
        "leader: {type: waypoints, waypoints: [[0, 0], [2, 0]], speed: 0.2}\n"
        "obstacles: [{type: circle, center: [2.0, 0.5], radius: 0.12}]\n"
        "duration: 40\n"
    )
    line = (
        f"formation: warning: {path}:2: formation: the goal slot of robot 0 at (2.00, 0.50) "
        "lies inside obstacle 0"
    )
    assert main(["validate", str(path)]) == 0
    out, err = capsys.readouterr()
    assert out == f"{path}: ok\n" and err.splitlines() == [line]
    out_dir = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out_dir)]) == 0
    out, err = capsys.readouterr()
    assert err.splitlines()[0] == line  # then the progress bar's lines
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["stalled_robots"] == [0] and summary["arrived"] is False
    assert summary["final_error_mm"][0] > 200.0  # held off by the disc (0.12 m + body)
    assert max(summary["final_error_mm"][1:]) < 50.0
    assert "Did not arrive: robot 0 stalled." in out
    assert summary["collision_steps"] == {"robot_robot": 0, "robot_obstacle": 0}
    # --quiet leaves the warnings out, with the progress output
    assert main(["run", str(path), "--out", str(out_dir), "--quiet", "--force"]) == 0
    assert capsys.readouterr().err == ""
