"""The scenario keys of path-following formations and robot leaders: ``formation:
{type: trail}``, ``follow:``, ``leader: {type: robot, heading_filter: ...}``, and their
one-line errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from formation_control.cli.main import main
from formation_control.formation.track import HeadingFilter
from formation_control.scenario import load, problems
from formation_control.scenario.schema import json_schema
from formation_control.sim.simulator import simulate

LEADER = "leader: {type: waypoints, waypoints: [[0, 0], [6, 0], [6, 4]], speed: 0.1}\n"


def test_trail_builds_k_spacings_back_along_the_path() -> None:
    text = "robots: {count: 4}\nformation: {type: trail, spacing: 0.6}\n" + LEADER
    _, setup, _, _ = load(text + "duration: 1.0\n")
    np.testing.assert_allclose(setup.offsets[:, 0], [-0.6, -1.2, -1.8, -2.4], atol=1e-12)
    assert setup.follow_mask.tolist() == [True] * 4
    # the robots start on their slots: behind the start, on the line back along +x
    np.testing.assert_allclose(setup.initial.xy[:, 0], [-0.6, -1.2, -1.8, -2.4], atol=1e-12)


@pytest.mark.parametrize(
    ("shape", "follow", "expected"),
    [
        ("wedge", "", False),
        ("wedge", ", follow: path", True),
        ("trail", ", follow: frame", False),
        ("column", ", follow: frame", False),
    ],
)
def test_follow_key(shape: str, follow: str, expected: bool) -> None:
    text = f"robots: {{count: 3}}\nformation: {{type: {shape}, spacing: 0.6{follow}}}\n" + LEADER
    _, setup, _, _ = load(text + "duration: 1.0\n")
    assert setup.follow_mask.tolist() == [expected] * 3
    assert (setup.follow is None) == (not expected)


def test_follow_per_group() -> None:
    text = (
        "robots: {count: 4}\nformation: {type: line, spacing: 0.6}\n"
        + LEADER
        + "groups:\n  - count: 2\n    formation: {type: trail, spacing: 0.6}\n"
        "    leader: {type: waypoints, waypoints: [[0, 5], [6, 5]], speed: 0.1}\n"
        "duration: 1.0\n"
    )
    _, setup, _, _ = load(text)
    assert setup.follow_mask.tolist() == [False, False, True, True]


def test_robot_leader_heading_filter_key() -> None:
    text = (
        "robots: {count: 3}\nformation: {type: line, spacing: 0.6}\n"
        "leader: {type: robot, robot: 1, waypoints: [[0, 0], [6, 0]], speed: 0.1,\n"
        "         heading_filter: {distance: 0.3, rest_speed: 0.02}}\nduration: 1.0\n"
    )
    _, setup, _, _ = load(text)
    assert setup.heading_filters == (HeadingFilter(distance=0.3, rest_speed=0.02),)
    _, plain, _, _ = load(
        text.replace(",\n         heading_filter: {distance: 0.3, rest_speed: 0.02}}", "}")
    )
    assert plain.heading_filters == (HeadingFilter(),)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (
            "robots: {count: 3}\nformation: {type: trail, spacing: -0.5}\n" + LEADER,
            "line 2: formation.spacing: expected a value > 0 m, got -0.5",
        ),
        (
            "robots: {count: 3}\nformation: {type: wedge, follow: sideways}\n" + LEADER,
            "line 2: formation.follow: expected 'frame' or 'path', got 'sideways'",
        ),
        (
            "robots: {count: 3}\nformation: {type: trail, folow: path}\n" + LEADER,
            "line 2: formation.folow: unknown key 'folow'; did you mean 'follow'?",
        ),
        (
            "robots: {count: 3}\nformation: {type: trail, spacing: 0.6}\nleader: {type: robot, "
            "robot: 0, waypoints: [[0, 0], [5, 0]], speed: 0.1,\n"
            "  heading_filter: {distance: 0}}\n",
            "line 4: leader.heading_filter.distance: expected a value > 0 m, got 0",
        ),
        (
            "robots: {count: 3}\nformation: {type: trail, spacing: 0.6}\nleader: {type: robot, "
            "robot: 0, waypoints: [[0, 0], [5, 0]], speed: 0.1,\n"
            "  heading_filter: {distanse: 1}}\n",
            "line 4: leader.heading_filter.distanse: unknown key 'distanse'; did you mean "
            "'distance'?",
        ),
        (
            "robots: {count: 3}\nformation: {type: trail, spacing: 0.6}\n"
            "leader: {type: waypoints, waypoints: [[0, 0], [5, 0]], speed: 0.1,\n"
            "  heading_filter: {distance: 1}}\n",
            "line 4: leader.heading_filter: unknown key 'heading_filter'; expected one of: type, "
            "waypoints, speed, accel, turn_radius, stop_at_end, start_time",
        ),
    ],
)
def test_errors_are_one_line_naming_the_key(text: str, expected: str) -> None:
    found = problems(text)
    assert [p.format() for p in found] == [expected]


def test_validate_cli_names_the_key(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("robots: {count: 3}\nformation: {type: trail, follow: yes}\n" + LEADER)
    assert main(["validate", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"formation: error: {bad}:2: formation.follow: expected 'frame' or 'path', got 'yes'"
    ]
    good = tmp_path / "good.yaml"
    good.write_text("robots: {count: 3}\nformation: {type: trail, follow: path}\n" + LEADER)
    assert main(["validate", str(good)]) == 0


def test_schema_documents_the_keys() -> None:
    text = str(json_schema())
    assert "TrailFormation" in text
    assert "offset x measured along the path the leader drove" in text
    assert "HeadingFilterSpec" in text
    assert "rest_speed" in text


def test_goal_slot_warning_follows_the_path() -> None:
    from formation_control.scenario import review

    # the leader ends 0.5 m up a short last leg: the trail's goal slots hang back round
    # the corner, robot 2's at (6 - 1.3, 0) = (4.70, 0.00), on a post
    text = (
        "robots: {count: 3}\nformation: {type: trail, spacing: 0.6}\n"
        "leader: {type: waypoints, waypoints: [[0, 0], [6, 0], [6, 0.5]], speed: 0.1, "
        "turn_radius: 0}\nobstacles: [{type: circle, center: [4.7, 0.0], radius: 0.1}]\n"
    )
    found, warned = review(text)
    assert found == []
    lines = [w.format() for w in warned]
    assert any("goal slot of robot 2 at (4.70, 0.00)" in w for w in lines), lines
    assert not any("goal slot of robot 1" in w for w in lines)


@pytest.mark.slow
def test_robot_led_slalom_arrives_on_the_driven_path() -> None:
    # slalom_4 led by its robot 0 under platform noise, seed 8: on the raw measured
    # positions the trail sat 61-73 mm ahead of its slots at the end and did not arrive
    import formation_control as fc
    from formation_control.api import load as api_load

    scenario = api_load("slalom_4")[0].model_copy(deep=True)
    text = scenario.model_dump(mode="json")
    text["leader"] = {**text["leader"], "type": "robot", "robot": 0}
    result = fc.run(type(scenario).model_validate(text), seed=8)
    assert result.summary.arrived
    assert max(result.summary.final_error_mm) < 30.0


RANDOM_TRAIL = """\
name: robot_trail_random
description: a trail of 4 led by robot 0 from random starts
robots:
  count: 4
  initial: {type: random, seed: 2, region: [-2.0, -1.0, 0.5, 1.0]}
formation: {type: trail, spacing: 0.6}
leader: {type: robot, robot: 0, waypoints: [[0, 0], [4, 0], [4, 3]], speed: 0.12}
noise: platform
seed: 0
"""


@pytest.mark.slow
def test_slot_exchange_leaves_a_robot_leader_on_its_own_slot() -> None:
    # from these starts robot 0 once exchanged its slot with a follower: it then chased
    # a slot hung off its own pose, and the trail stalled at the start (robots 1 and 2
    # 80 and 108 mm off their slots, the follower that took the lead at the goal)
    from formation_control.sim.arrival import arrival

    _, setup, params, seed = load(RANDOM_TRAIL)
    assert setup.keeps == (0,)
    result = simulate(setup, params, seed)
    end = arrival(result, setup)
    assert end.arrived and not end.stalled.any()
    # robot 0 leads to its own goal slot, a spacing (0.6 m) back from the path's end
    assert np.hypot(*(result.xy[-1, 0] - [4.0, 2.4])) < 0.05
