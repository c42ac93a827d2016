"""The scenario verbs: run, schema, scenarios, init (validate: test_scenario_errors.py)."""

from __future__ import annotations

import io
import json
import sys
import types
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from formation_control.cli.main import main
from formation_control.cli.progress import Progress
from formation_control.model import DEFAULT, GROUPS, PAPER, ControllerParams, describe
from formation_control.outputs.parquet_table import FORCES
from formation_control.outputs.run_files import OUTPUT_FILES
from formation_control.scenario import builtin_names, builtin_text, describe_builtins

SMALL = """\
name: small
description: three robots, two seconds
robots: {count: 3}
formation: {type: triangle, side: 0.5}
leader: {type: waypoints, waypoints: [[0, 0], [3, 0]], speed: 0.1}
obstacles: [{type: circle, center: [2.0, 0.0], radius: 0.2}]
duration: 2.0
seed: 1
"""

COLUMNS = [
    "t", "robot", "x", "y", "theta", "v", "omega", "wheel_left", "wheel_right", "slot_x",
    "slot_y", "error", *(f"f_{f}_{a}" for f in FORCES for a in "xy"),
]  # fmt: skip


@pytest.fixture
def small(tmp_path: Path) -> Path:
    path = tmp_path / "small.yaml"
    path.write_text(SMALL)
    return path


def test_run_writes_reproduce_outputs_and_parquet(small, tmp_path, capsys) -> None:
    out = tmp_path / "out"
    assert main(["run", str(small), "--out", str(out), "--quiet"]) == 0
    stdout, stderr = capsys.readouterr()
    assert stderr == "" and stdout.startswith("small (controller default, noise ideal, seed 1,")
    for name in (*OUTPUT_FILES, "trajectory.parquet"):
        assert (out / name).stat().st_size > 0, name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["experiment"] == "small" and summary["seed"] == 1 and summary["steps"] == 40
    table = pq.read_table(out / "trajectory.parquet")
    assert table.column_names == COLUMNS
    assert table.num_rows == 3 * (40 + 1)
    assert table.schema.field("x").metadata == {b"unit": b"m"}
    data = table.to_pydict()
    assert data["robot"][:4] == [0, 1, 2, 0] and data["t"][:4] == [0.0, 0.0, 0.0, 0.05]
    with np.load(out / "trajectory.npz") as npz:
        np.testing.assert_array_equal(np.asarray(data["x"]).reshape(41, 3), npz["xy"][..., 0])
        np.testing.assert_array_equal(
            np.asarray(data["f_total_y"]).reshape(41, 3), npz["f_total"][..., 1]
        )
        np.testing.assert_allclose(
            np.asarray(data["error"]).reshape(41, 3),
            np.linalg.norm(npz["xy"] - npz["slot_xy"], axis=2),
        )


def test_run_seed_and_outputs_switches(tmp_path, capsys) -> None:
    path = tmp_path / "quiet.yaml"
    path.write_text(
        SMALL + "outputs: {table: false, plots: false, arrays: false, parquet: false}\n"
    )
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--seed", "7"]) == 0
    _, stderr = capsys.readouterr()
    # the obstacle lies on the path: a warning; stderr is not a terminal under capsys: a
    # start and a finish line, no bar
    warning, *lines = stderr.strip().splitlines()
    assert warning.startswith(f"formation: warning: {path}:5: leader: the path runs")
    assert len(lines) == 2 and "simulating 2.0 s" in lines[0] and "x real time" in lines[1]
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]
    assert json.loads((out / "summary.json").read_text())["seed"] == 7


@pytest.mark.parametrize("extra", ["record", "animate"])
def test_missing_extra_exits_2_after_writing_the_rest(extra, small, tmp_path, capsys, monkeypatch):
    module = {
        "record": "formation_control.record.rosbag",
        "animate": "formation_control.viz.animate",
    }
    monkeypatch.setitem(sys.modules, module[extra], None)  # import raises ImportError
    out = tmp_path / "out"
    assert main(["run", str(small), "--out", str(out), "--quiet", f"--{extra}"]) == 2
    stdout, stderr = capsys.readouterr()
    line = stderr.strip()
    assert "\n" not in line and line.startswith(f"formation: error: --{extra} needs the optional")
    assert f"pip install 'formation-control[{extra}]'" in line
    assert stdout.startswith("small (")
    for name in (*OUTPUT_FILES, "trajectory.parquet"):
        assert (out / name).is_file(), name


def test_record_and_animate_are_called(small, tmp_path, capsys, monkeypatch) -> None:
    calls: list[tuple] = []
    rosbag = types.ModuleType("formation_control.record.rosbag")
    rosbag.write_rosbag = lambda out_dir, setup, result: calls.append(
        ("bag", out_dir, setup, result)
    )
    anim = types.ModuleType("formation_control.viz.animate")
    anim.animate = lambda setup, result, path: calls.append(("mp4", path, setup, result))
    monkeypatch.setitem(sys.modules, "formation_control.record.rosbag", rosbag)
    monkeypatch.setitem(sys.modules, "formation_control.viz.animate", anim)
    out = tmp_path / "out"
    assert main(["run", str(small), "--out", str(out), "--quiet", "--record", "--animate"]) == 0
    assert [(c[0], c[1]) for c in calls] == [
        ("bag", out / "rosbag"),
        ("mp4", out / "animation.mp4"),
    ]
    setup, result = calls[0][2], calls[0][3]
    assert setup.name == "small" and result.xy.shape == (41, 3, 2)
    capsys.readouterr()


def test_run_missing_out_dir_argument(small, capsys) -> None:
    assert main(["run", str(small)]) == 2
    assert "--out" in capsys.readouterr().err


def test_schema_is_json_with_the_controller_gains(capsys) -> None:
    assert main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert schema["title"] == "formation-control scenario"
    assert {"robots", "formation", "leader"} <= set(schema["required"])
    defs = schema["$defs"]

    def props(preset: str, group: str) -> dict:
        title = preset + "Controller" + (GROUPS[group].__name__ if group else "")
        return defs[title]["properties"]

    for row in describe(ControllerParams):
        path, group, unit = row["name"], row["group"], row["unit"]
        name = path.removeprefix(group + ".")
        default, paper = props("Default", group)[name], props("Paper", group)[name]
        text = f"{row['description']} [{unit}]" if unit else row["description"]
        assert default["description"] == text
        assert default["default"] == DEFAULT.get(path)
        assert paper["default"] == PAPER.get(path)
        number = next((b for b in default.get("anyOf", []) if b.get("type") == "number"), default)
        for bound, key in (("ge", "minimum"), ("gt", "exclusiveMinimum"), ("le", "maximum")):
            if row[bound] is not None:
                assert number[key] == row[bound], (path, bound)
    # a preset's groups default to its values, e.g. the default's safety filter
    assert defs["DefaultController"]["properties"]["safety"]["default"]["enabled"] is True
    assert defs["PaperController"]["properties"]["safety"]["default"]["enabled"] is False
    i1 = props("Default", "attraction")["I1"]["description"]
    assert i1 == "eq. 1 gain on the distance to the virtual robot [N/m]"


def test_scenarios_lists_the_builtins(capsys) -> None:
    assert main(["scenarios"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [line.split()[0] for line in lines] == builtin_names()
    for line, (name, text) in zip(lines, describe_builtins().items(), strict=True):
        assert line.startswith(name) and line.endswith(text) and text


def test_init_copies_and_refuses_to_overwrite(tmp_path, capsys, monkeypatch) -> None:
    dest = tmp_path / "mine.yaml"
    assert main(["init", "entity", str(dest)]) == 0
    assert dest.read_text() == builtin_text("entity")
    assert "wrote" in capsys.readouterr().out
    dest.write_text("# my edits\n")
    assert main(["init", "simulation", str(dest)]) == 2
    err = capsys.readouterr().err.strip()
    assert (
        err == f"formation: error: {dest}: already exists; not overwriting it (choose another DEST)"
    )
    assert dest.read_text() == "# my edits\n"
    assert main(["init", "wedge_walls", str(tmp_path)]) == 0  # a directory: DEST/NAME.yaml
    assert (tmp_path / "wedge_walls.yaml").read_text() == builtin_text("wedge_walls")
    monkeypatch.chdir(tmp_path)
    assert main(["init", "simulation"]) == 0
    assert (tmp_path / "simulation.yaml").is_file()
    capsys.readouterr()
    assert main(["init", "entiti"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("formation: error: expected a built-in scenario (") and err.endswith(
        "got 'entiti'; did you mean 'entity'?"
    )


def test_progress_bar_shows_simulated_time_and_speed() -> None:
    stream = io.StringIO()
    p = Progress("demo", 10.0, stream, quiet=False, live=True)
    p.begin()
    for k in range(1, 201):
        p(k, 200)
    p.finish()
    text = stream.getvalue()
    assert "demo: t = 10.0 / 10.0 s" in text and "x real time]" in text
    assert text.startswith("\r") and text.endswith("\n") and text.count("\n") == 1


def test_extra_that_cannot_write_is_one_line(small, tmp_path, capsys, monkeypatch) -> None:
    def refuse(out_dir, setup, result):
        raise ValueError(f"{out_dir} exists and is not empty; nothing is overwritten")

    rosbag = types.ModuleType("formation_control.record.rosbag")
    rosbag.write_rosbag = refuse
    monkeypatch.setitem(sys.modules, "formation_control.record.rosbag", rosbag)
    out = tmp_path / "out"
    assert main(["run", str(small), "--out", str(out), "--quiet", "--record"]) == 2
    line = capsys.readouterr().err.strip()
    assert line == (
        f"formation: error: --record: cannot write {out / 'rosbag'}: {out / 'rosbag'} exists "
        "and is not empty; nothing is overwritten"
    )
    assert (out / "summary.json").is_file()


def test_record_and_animate_for_real(small, tmp_path, capsys) -> None:
    pytest.importorskip("formation_control.record.rosbag")
    pytest.importorskip("formation_control.viz.animate")
    pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "out"
    assert main(["run", str(small), "--out", str(out), "--quiet", "--record", "--animate"]) == 0
    assert any((out / "rosbag").glob("*.mcap"))
    assert (out / "animation.mp4").stat().st_size > 0
    capsys.readouterr()


def test_record_ros_distro(small, tmp_path, capsys) -> None:
    pytest.importorskip("rosbags")
    import yaml

    out = tmp_path / "out"
    args = ["run", str(small), "--out", str(out), "--quiet", "--record"]
    assert main([*args, "--ros-distro", "humble"]) == 0
    meta = yaml.safe_load((out / "rosbag" / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    assert info["version"] == 8 and info["custom_data"]["formation_control.ros_distro"] == "humble"
    capsys.readouterr()
    assert main([*args, "--force"]) == 0  # the default: kilted
    meta = yaml.safe_load((out / "rosbag" / "metadata.yaml").read_text())
    assert meta["rosbag2_bagfile_information"]["custom_data"]["formation_control.ros_distro"] == (
        "kilted"
    )
    capsys.readouterr()
    assert main([*args, "--force", "--ros-distro", "iron"]) == 2
    assert capsys.readouterr().err == (
        "formation: error: argument --ros-distro: unknown ROS 2 distro 'iron'; "
        "expected one of: humble, jazzy, kilted\n"
    )
    assert main(["run", str(small), "--out", str(out), "--ros-distro", "jazzy"]) == 2
    assert capsys.readouterr().err == (
        "formation: error: --ros-distro sets the rosbag's message definitions: add --record\n"
    )
