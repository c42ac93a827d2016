"""Smoke tests of the ``formation`` command line, the report writer and the plots."""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys

import numpy as np
import pytest

from formation_control import __version__, geometry
from formation_control.cli.main import main
from formation_control.cli.reproduce import Progress
from formation_control.outputs.run_files import OUTPUT_FILES, write_outputs
from formation_control.sim import metrics

SUMMARY_KEYS = {
    "experiment", "controller", "noise", "seed", "collision_steps", "min_clearance_m",
    "tracking_error_mm", "recovery_s", "recovery_threshold_mm", "deadlock_events",
    "feedback_activations", "governor_steps", "limit_violations", "limit_violation_detail",
    "duration_s", "steps",
}  # fmt: skip


def _one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("formation: error: ")
    assert "Traceback" not in err
    return lines[0]


def _check_outputs(outdir, experiment: str, n_robots: int, paper: bool) -> dict:
    for name in OUTPUT_FILES:
        assert (outdir / name).is_file(), name
        assert (outdir / name).stat().st_size > 0, name
    summary = json.loads((outdir / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary)
    assert summary["experiment"] == experiment
    assert set(summary["tracking_error_mm"]) == {str(i) for i in range(1, n_robots + 1)}
    with (outdir / "table1.csv").open() as fh:
        header = next(csv.reader(fh))
    expected = ["time_s"]
    for i in range(1, n_robots + 1):
        expected += [f"E{i}", f"E{i}_paper"] if paper else [f"E{i}"]
    assert header == expected
    md = (outdir / "table1.md").read_text()
    assert "Time/s | E1/mm (ours)" in md
    assert ("E1/mm (paper)" in md) == paper
    with np.load(outdir / "trajectory.npz") as data:
        for key in (
            "t",
            "xy",
            "theta",
            "slot_xy",
            "obstacle_vertices",
            "obstacle_radius",
            "offsets",
        ):
            assert key in data.files
        assert data["xy"].shape[1:] == (n_robots, 2)
    return summary


@pytest.mark.slow
def test_reproduce_entity(tmp_path, capsys):
    assert main(["reproduce", "entity", "--out", str(tmp_path), "--seed", "0", "--quiet"]) == 0
    out, err = capsys.readouterr()
    assert err == ""  # --quiet: no progress
    assert out.startswith("entity (controller default")
    summary = _check_outputs(tmp_path / "entity", "entity", 3, paper=True)
    assert summary["seed"] == 0 and summary["noise"] == "platform"
    assert summary["steps"] == 1600


@pytest.mark.slow
def test_reproduce_simulation(tmp_path, capsys):
    args = ["reproduce", "simulation", "--out", str(tmp_path), "--controller", "paper"]
    assert main([*args, "--seed", "1"]) == 0
    out, err = capsys.readouterr()
    assert "simulation (controller paper" in out
    # stderr is not a TTY under capsys: just a start and a finish line.
    lines = err.strip().splitlines()
    assert len(lines) == 2 and "simulating" in lines[0] and "real time" in lines[1]
    summary = _check_outputs(tmp_path / "simulation", "simulation", 5, paper=False)
    assert summary["controller"] == "paper" and summary["seed"] == 1


def test_params_prints_every_parameter_grouped_with_units(capsys):
    from formation_control.model import GROUPS, ControllerParams, describe, summary

    assert main(["params"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0] == f"controller preset 'default' (79 parameters in {len(GROUPS)} groups)"
    assert lines[2].split() == ["name", "value", "unit", "description"]
    # one section per group, in order, headed by its name and what it is
    heads = [i for i, line in enumerate(lines) if " -- " in line and not line.startswith(" ")]
    assert [lines[i].split(" -- ")[0] for i in heads] == list(GROUPS)
    for i, group in zip(heads, GROUPS, strict=True):
        assert lines[i] == f"{group} -- {summary(GROUPS[group])}"
    # every parameter on its own line under its group: name, value, unit, description
    rows = describe(ControllerParams)
    assert len(rows) == 79
    for row in rows:
        group, name = row["group"], row["name"].removeprefix(row["group"] + ".")
        start = heads[list(GROUPS).index(group)] if group else 0
        mine = [line for line in lines[start:] if line.split()[:1] == [name]]
        assert mine, row["name"]
        assert mine[0].startswith("  ") if group else mine[0].startswith(name), row["name"]
        assert mine[0].endswith(row["description"]), row["name"]
        assert f"  {row['unit'] or '-'}  " in mine[0], row["name"]
    safety = lines[heads[list(GROUPS).index("safety")] :]
    reserve = next(line for line in safety if line.split()[:1] == ["obstacle_reserve"])
    assert reserve.split()[:3] == ["obstacle_reserve", "0.06", "m"]
    # the default's detour clearance and relaxation margin follow the reserve: '^'
    assert "^ follows safety.obstacle_reserve (null in the preset)" in lines
    detours = lines[heads[list(GROUPS).index("detours")] :]
    clearance = next(line for line in detours if line.split()[:1] == ["clearance"])
    assert clearance.split()[:4] == ["clearance", "0.06", "^", "*"]
    openings = next(line for line in detours if line.split()[:1] == ["openings"])
    assert openings.split()[:3] == ["openings", "auto", "-"]
    assert "* differs from the paper preset (27 parameters)" in lines
    assert main(["params", "--controller", "paper"]) == 0
    paper = capsys.readouterr().out
    assert "differs from the paper" not in paper and "follows" not in paper


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["reproduce", "entity", "--out", "OUT", "--controller", "bogus"], "bogus"),
        (["params", "--controller", "bogus"], "bogus"),
        (["reproduce", "nonsense", "--out", "OUT"], "nonsense"),
        (["reproduce", "entity", "--out", "OUT", "--seed", "-3"], "-3"),
        (["reproduce", "entity", "--out", "OUT", "--seed", "x"], "'x'"),
        (["reproduce", "entity"], "--out"),
        (["frobnicate"], "frobnicate"),
        ([], "command"),
    ],
)
def test_user_errors_exit_2(tmp_path, capsys, argv, needle):
    argv = [str(tmp_path / "o") if a == "OUT" else a for a in argv]
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert needle in _one_error_line(err)
    assert not (tmp_path / "o").exists()


def test_unwritable_output_dir(tmp_path, capsys):
    blocker = tmp_path / "file.txt"
    blocker.write_text("not a directory")
    assert main(["reproduce", "entity", "--out", str(blocker), "--quiet"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "output directory" in line
    assert main(["reproduce", "all", "--out", str(blocker / "sub"), "--quiet"]) == 2
    _one_error_line(capsys.readouterr().err)


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"formation {__version__}"


def test_help(capsys):
    assert main(["--help"]) == 0
    assert "reproduce" in capsys.readouterr().out
    assert main(["reproduce", "--help"]) == 0
    assert "--controller" in capsys.readouterr().out


def test_progress_modes():
    live = io.StringIO()
    p = Progress("demo", 10.0, live, quiet=False, live=True)
    p.begin()
    for k in range(1, 101):
        p(k, 100)
    p.finish()
    text = live.getvalue()
    assert text.startswith("\r") and "x real time" in text and text.endswith("\n")
    assert text.count("\n") == 1  # a single line, rewritten in place

    plain = io.StringIO()
    p = Progress("demo", 10.0, plain, quiet=False, live=False)
    p.begin()
    p(50, 100)
    p.finish()
    lines = plain.getvalue().splitlines()
    assert len(lines) == 2 and "\r" not in plain.getvalue()

    quiet = io.StringIO()
    p = Progress("demo", 10.0, quiet, quiet=True, live=True)
    p.begin()
    p(50, 100)
    p.finish()
    assert quiet.getvalue() == ""


def test_core_imports_do_not_load_matplotlib():
    code = (
        "import sys; import formation_control.outputs.run_files, formation_control.sim.metrics, "
        "formation_control.cli.main; print('matplotlib' in sys.modules)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "False"


def test_write_outputs_small_run(tmp_path, make_setup, make_result):
    """Report and plots on a hand-made run: wall + polygon obstacles, no paper table."""
    n_t = 41
    x = np.linspace(0.0, 2.0, n_t)
    xy = np.stack([np.stack([x, np.full(n_t, y)], axis=1) for y in (0.0, 0.5, 1.0)], axis=1)
    obstacles = geometry.concat(
        geometry.wall([1.0, -0.6], [1.0, -0.3], 0.05),
        geometry.polygon([[1.2, 1.4], [1.5, 1.4], [1.35, 1.7]]),
        geometry.circle([0.5, 1.5], 0.1),
    )
    setup = make_setup(
        3,
        obstacles=obstacles,
        duration=2.0,
        steady_windows=((0.5, 1.5),),
        table_times=(0.5, 1.0, 9.0),
    )
    result = make_result(xy, slot_xy=xy + 0.01)
    summary = metrics.summarize(result, setup, "tiny", "default", 0)
    rows = metrics.table1(result.error, result.t, setup.table_times, setup.paper_table)
    paths = write_outputs(tmp_path / "run", setup, result, summary, rows)
    assert [p.name for p in paths] == list(OUTPUT_FILES)
    _check_outputs(tmp_path / "run", "tiny", 3, paper=False)
    md = (tmp_path / "run" / "table1.md").read_text()
    assert md.splitlines()[0].startswith("Table 1") and "| 0.5 | 14.1 |" in md


def test_plots_without_obstacles(tmp_path, make_setup, make_result):
    from formation_control.viz import plots

    n_t = 21
    xy = np.zeros((n_t, 1, 2))
    xy[:, 0, 0] = np.linspace(0.0, 1.0, n_t)
    setup = make_setup(1)
    result = make_result(xy)
    ks, labels, focus = plots.panel_times(setup, result)
    assert ks == [5, 10, 15] and labels == ["", "", ""] and focus == 0
    assert plots.plot_trajectory(setup, result, tmp_path / "t.png").stat().st_size > 0
    assert plots.plot_errors(setup, result, tmp_path / "e.png").stat().st_size > 0


def test_a_reader_that_leaves_the_pipe_stops_the_command_quietly(monkeypatch, capsys):
    # `formation params | head -1`: the first write after the reader left raises
    # BrokenPipeError; the command stops with 128 + SIGPIPE and says nothing
    class LeftPipe:
        def write(self, text: str) -> int:
            raise BrokenPipeError(32, "Broken pipe")

        def flush(self) -> None:
            raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(sys, "stdout", LeftPipe())
    assert main(["params"]) == 141
    assert capsys.readouterr().err == ""
