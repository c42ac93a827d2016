"""Every class of mistake in a scenario file gives one actionable line and exit status 2:
``formation: error: FILE:LINE: key.path: expected ..., got ...``."""

from __future__ import annotations

from pathlib import Path

import pytest

from formation_control.cli.main import main
from formation_control.scenario import ScenarioError, load, load_scenario, problems

FIXTURES = Path(__file__).parent / "fixtures" / "scenarios"

# fixture -> the message after "FILE:" (the line number first, when known)
EXPECTED = {
    "missing.yaml": "cannot read the file: No such file or directory",
    "yaml_syntax.yaml": "5: invalid YAML (column 7): did not find expected ',' or '}', while "
    "parsing a flow mapping that starts on line 4",
    "unknown_key.yaml": "4: robots.footprnt: unknown key 'footprnt'; did you mean 'footprint'?",
    "wrong_type.yaml": "3: robots.count: expected an integer, got 'three'",
    "out_of_range.yaml": "4: robots.speed_max: expected a value >= 0.001 m/s, got -0.5",
    "too_few_slots.yaml": "4: formation: expected one slot per robot (4 robots), got 3 slots "
    "(a triangle has 3)",
    "too_many_slots.yaml": "4: formation: expected one slot per robot (2 robots), got 3 offsets",
    "robot_in_obstacle.yaml": "5: robots.list.1.pose: expected robot 1 to start clear of "
    "obstacle 0, got an overlap of 0.250 m",
    "overlapping_robots.yaml": "5: robots.list.1.pose: expected robots 0 and 1 apart at the "
    "start, got an overlap of 0.150 m",
    "old_flat_key.yaml": "8: controller.governor_margin_obstacle: was moved to "
    "controller.safety.obstacle_reserve",
}


def _line(name: str) -> str:
    path = FIXTURES / name
    rest = EXPECTED[name]
    sep = "" if rest[0].isdigit() else " "
    return f"formation: error: {path}:{sep}{rest}"


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_validate_gives_the_exact_line(name, capsys) -> None:
    assert main(["validate", str(FIXTURES / name)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert _one_line(err) == _line(name)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_run_gives_the_same_line_and_writes_nothing(name, tmp_path, capsys) -> None:
    out_dir = tmp_path / "out"
    assert main(["run", str(FIXTURES / name), "--out", str(out_dir), "--quiet"]) == 2
    out, err = capsys.readouterr()
    assert _one_line(err) == _line(name)
    assert not out_dir.exists()


def test_library_raises_scenario_error_with_the_problems() -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario(FIXTURES / "unknown_key.yaml")
    (p,) = info.value.problems
    assert p.path == ("robots", "footprnt") and p.line == 4
    with pytest.raises(ScenarioError) as info:
        load(FIXTURES / "too_few_slots.yaml")
    assert info.value.problems[0].path == ("formation",)
    assert str(info.value) == _line("too_few_slots.yaml").removeprefix("formation: error: ")


def test_validate_reports_every_problem(capsys) -> None:
    path = FIXTURES / "many_problems.yaml"
    assert main(["validate", str(path)]) == 2
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert all(line.startswith(f"formation: error: {path}:") for line in lines)
    parts = [line.removeprefix(f"formation: error: {path}:").split(": ", 2) for line in lines]
    body = [p[1:] for p in parts]
    expected = [
        ["robots.count", "expected a value >= 1, got 0"],
        ["robots.whel_base", "unknown key 'whel_base'; did you mean 'wheel_base'?"],
        ["robots.footprint.radius", "expected a value >= 0.001 m, got -0.1"],
        [
            "formation.type",
            "expected one of triangle, quadrilateral, line, column, wedge, circle, trail, custom, "
            "got 'triangel'; did you mean 'triangle'?",
        ],
        ["leader.waypoints",
         "expected distinct consecutive waypoints, got 0 and 1 both at [0.0, 0.0]"],
        ["leader.speed", "expected a number, got 'fast'"],
        ["obstacles.0.vertices",
         "expected a convex polygon, got one that is not convex at vertex 2"],
        ["noise", "expected 'ideal' or 'platform', got 'idael'; did you mean 'ideal'?"],
        ["controller.attraction.mu", "expected a value >= 0 N s/m, got -1"],
        ["controller.safety.enabled", "expected true or false, got 1"],
        ["metrics.steady_windows", "expected [start, end] with 0 <= start < end, got [5.0, 2.0]"],
    ]  # fmt: skip
    assert sorted(body) == sorted(expected)
    numbers = [int(p[0]) for p in parts]
    assert numbers == sorted(numbers)  # in file order


def test_validate_several_files(capsys) -> None:
    good = Path(__file__).parents[1] / "src/formation_control/scenario/builtin/entity.yaml"
    bad = FIXTURES / "wrong_type.yaml"
    assert main(["validate", str(good), str(bad)]) == 2
    out, err = capsys.readouterr()
    assert out == f"{good}: ok\n"
    # entity's obstacle lies on its leader's path (the paper's set-up): a warning, not an error
    warning, error = err.splitlines()
    assert warning.startswith(f"formation: warning: {good}:16: leader: the path runs through")
    assert _one_line(error) == _line("wrong_type.yaml")
    assert main(["validate", str(good)]) == 0


BASE = "leader: {type: waypoints, waypoints: [[0, 0], [5, 0]], speed: 0.1}\n"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (
            "robots:\n  count: 3\n  count: 3\nformation: {type: triangle}\n" + BASE,
            "line 3: robots.count: expected each key once, got it again (first on line 2)",
        ),
        ("- a\n",
         'line 1: expected a mapping of keys (robots, formation, leader, ...), got ["a"]'),
        ("robots: {count: 3}\nformation: {side: 0.4}\n" + BASE,
         "line 2: formation.type: missing required key (one of: triangle, quadrilateral, line, "
         "column, wedge, circle, trail, custom)"),
        ("robots: {count: 3}\nformation: {type: triangle}\n",
         "line 1: leader: missing required key (the path the formation follows)"),
        ("robots: {count: 3}\nformation: {type: triangle}\nleader: {type: robot, robot: 3, "
         "waypoints: [[0, 0], [5, 0]], speed: 0.1}\n",
         "line 3: leader.robot: expected a robot index from 0 to 2, got 3"),
        ("robots: {count: 2, list: [{}, {}]}\nformation: {type: line}\n" + BASE,
         "line 1: robots: expected exactly one of 'count' or 'list', got both"),
        ("robots: {count: 3}\nformation: {type: line, spacing: 0.3}\n" + BASE,
         "line 2: formation: expected robots 0 and 1 apart at the start, got them touching"),
        ("robots: {count: 3}\nformation: {type: triangle}\nobstacles:\n"
         "  - {type: circle, center: [0.1, 0.2], radius: 0.1}\n" + BASE,
         "line 4: obstacles.0: expected robot 0 to start clear of obstacle 0, got an overlap of "
         "0.235 m"),
        ("robots: {count: 3, initial: {type: random, region: [1, 0, 0, 1]}}\n"
         "formation: {type: line}\n" + BASE,
         "line 1: robots.initial.region: expected xmin < xmax and ymin < ymax, got [1.0, 0.0, 0.0, "
         "1.0]"),
        ("robots: {count: 3}\nformation: {type: triangle}\nnoise: {position_sigma: 0.01, "
         "wheel: 0.02}\n" + BASE,
         "line 3: noise.wheel: unknown key 'wheel'; did you mean 'wheel_sigma'?"),
        ("robots: {count: 3}\nformation: {type: triangle}\ncontroller: {type: papr}\n" + BASE,
         "line 3: controller.type: expected one of paper, default, got 'papr'; did you mean "
         "'paper'?"),
        ("robots: {count: 3}\nformation: {type: triangle}\nduration: .inf\n" + BASE,
         "line 3: duration: expected a finite number, got inf"),
        # controller parameters are grouped: an old flat key names its new path
        ("robots: {count: 3}\nformation: {type: triangle}\ncontroller: {type: paper, I1: 0.2}\n"
         + BASE, "line 3: controller.I1: was moved to controller.attraction.I1"),
        ("robots: {count: 3}\nformation: {type: triangle}\ncontroller:\n  type: default\n"
         "  mu: 0.1\n" + BASE, "line 5: controller.mu: was moved to controller.attraction.mu"),
        ("robots: {count: 3}\nformation: {type: triangle}\ncontroller:\n  type: default\n"
         "  reciprocal: {horizon: -1.0}\n" + BASE,
         "line 5: controller.reciprocal.horizon: expected a value >= 0 s, got -1.0"),
        ("robots: {count: 3}\nformation: {type: triangle}\ncontroller:\n  type: default\n"
         "  safety: {obstacle_reseve: 0.1}\n" + BASE,
         "line 5: controller.safety.obstacle_reseve: unknown key 'obstacle_reseve'; did you mean "
         "'obstacle_reserve'?"),
        ("robots: {count: 3}\nformation: {type: triangle}\ncontroller: {type: default, "
         "saftey: {enabled: false}}\n" + BASE,
         "line 3: controller.saftey: unknown key 'saftey'; did you mean 'safety'?"),
        ("robots: {count: 3}\nformation: {type: triangle}\ncontroller: {type: default, "
         "crowd: {count: 2.0}}\n" + BASE,
         "line 3: controller.crowd.count: expected an integer, got 2.0"),
    ],
)  # fmt: skip
def test_more_problems_from_text(text, expected) -> None:
    found = problems(text)
    assert [p.format() for p in found][:1] == [expected]


def test_run_names_the_misspelt_key_first_and_counts_the_rest(tmp_path, capsys) -> None:
    path = tmp_path / "typo.yaml"
    path.write_text("robots: {count: 3}\nformations: {type: triangle}\n" + BASE)
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    assert _one_line(capsys.readouterr().err) == (
        f"formation: error: {path}:2: formations: unknown key 'formations'; did you mean "
        f"'formation'? (and 1 more problem; see formation validate {path})"
    )
    assert main(["validate", str(path)]) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"formation: error: {path}:1: formation: missing required key (slots in the leader's "
        "frame)",
        f"formation: error: {path}:2: formations: unknown key 'formations'; did you mean "
        "'formation'?",
    ]
