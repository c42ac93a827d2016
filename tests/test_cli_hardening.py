"""The command line under abuse: nonsense arguments (one line, status 2), failures while
running (one line, status 1; the traceback only with --debug), outputs that are whole or
absent, and a results directory that is replaced only with --force."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from formation_control.cli.main import main
from formation_control.outputs import atomic
from formation_control.scenario import builtin_text
from formation_control.scenario.yamlread import CoreDumper, compose


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("formation: error: ")
    assert "Traceback" not in err
    return lines[0]


@pytest.fixture
def scenario(tmp_path):
    """The entity experiment, 0.5 s long, without plots."""
    data = compose(builtin_text("entity"), None)[0]
    data.update(duration=0.5, outputs={"plots": False})
    path = tmp_path / "entity.yaml"
    path.write_text(yaml.dump(data, Dumper=CoreDumper, sort_keys=False))
    return path


NONSENSE = [
    ["run"],
    ["run", "FILE"],
    ["run", "FILE", "--out", ""],
    ["run", "FILE", "--out", "   "],
    ["run", "FILE", "--out", "OUT", "--seed", "-1"],
    ["run", "FILE", "--out", "OUT", "--seed", "1e9"],
    ["run", "FILE", "--out", "OUT", "--seed", "9" * 5000],
    ["run", "FILE", "--out", "OUT", "--frobnicate"],
    ["validate"],
    ["validate", "FILE", "--strict"],
    ["reproduce"],
    ["reproduce", "everything", "--out", "OUT"],
    ["reproduce", "entity", "--out", ""],
    ["reproduce", "entity", "--out", "OUT", "--controller", "best"],
    ["scenarios", "extra"],
    ["init"],
    ["init", "entity", "a", "b"],
    ["schema", "--pretty"],
    ["params", "--controller"],
    ["params", "--controller", "nope"],
    ["bench"],
    ["bench", "nothing"],
    ["bench", "traps"],
    ["bench", "traps", "--out", "OUT", "--trials", "-5"],
    ["bench", "traps", "--out", "OUT", "--trials", "100000000000"],
    ["bench", "traps", "--out", "OUT", "--trials", "0:100000000000"],
    ["bench", "traps", "--out", "OUT", "--jobs", "100000"],
    ["bench", "traps", "--out", "OUT", "--jobs", "0"],
    ["bench", "traps", "--out", ""],
    ["bench", "scale", "--out", "OUT", "--n", "100000000"],
    ["bench", "scale", "--out", "OUT", "--n", "1000", "--batch", "10000"],
    ["bench", "scale", "--out", "OUT", "--steps", "1000000000"],
    ["bench", "scale", "--out", "OUT", "--density", "thick"],
    ["--nonsense"],
    ["run", "--debug"],
    [""],
]


@pytest.mark.parametrize("argv", NONSENSE, ids=[" ".join(a) or "empty" for a in NONSENSE])
def test_nonsense_arguments_get_one_line_and_status_2(argv, scenario, tmp_path, capsys):
    out = tmp_path / "o"
    argv = [str(scenario) if a == "FILE" else str(out) if a == "OUT" else a for a in argv]
    assert main(argv) == 2
    _one_line(capsys.readouterr().err)
    assert not out.exists()


def test_empty_out_is_not_the_current_directory(scenario, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(scenario), "--out", "", "--quiet"]) == 2
    assert "expected a directory name, got ''" in _one_line(capsys.readouterr().err)
    assert not (tmp_path / "summary.json").exists()


def test_run_into_earlier_results_needs_force_and_then_clears_them(scenario, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    capsys.readouterr()
    first = json.loads((out / "summary.json").read_text())
    # a stale output of another run, a leftover temporary file and a file of the user's
    (out / "trajectory.png").write_bytes(b"stale")
    (out / ".trajectory.npz.tmp-0123abcd.npz").write_bytes(b"half")
    (out / "notes.txt").write_text("mine")
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 2
    line = _one_line(capsys.readouterr().err)
    assert "holds the results of an earlier run (summary.json, table1.csv, table1.md, ...)" in line
    assert "--force" in line
    assert (out / "trajectory.png").read_bytes() == b"stale"  # nothing touched
    assert main(["run", str(scenario), "--out", str(out), "--quiet", "--force"]) == 0
    assert json.loads((out / "summary.json").read_text()) == first
    assert not (out / "trajectory.png").exists()  # this run writes no plots: the stale is gone
    assert not list(out.glob(atomic.TEMP_GLOB))
    assert (out / "notes.txt").read_text() == "mine"
    assert {p.name for p in out.iterdir()} == {
        "summary.json", "table1.csv", "table1.md", "trajectory.npz", "trajectory.parquet",
        "notes.txt",
    }  # fmt: skip


def test_a_failure_while_running_is_one_line_and_status_1(scenario, tmp_path, capsys, monkeypatch):
    from formation_control.outputs import write_run as pipeline

    def broken(*args, **kwargs):
        raise RuntimeError("the simulator broke\nsecond line")

    monkeypatch.setattr(pipeline, "simulate_and_write", broken)
    argv = ["run", str(scenario), "--out", str(tmp_path / "o"), "--quiet"]
    assert main(argv) == 1
    assert _one_line(capsys.readouterr().err) == (
        "formation: error: internal error: RuntimeError: the simulator broke (run with --debug "
        "for the traceback)"
    )
    assert main(["--debug", *argv]) == 1
    err = capsys.readouterr().err
    assert err.startswith("Traceback (most recent call last):")
    assert "RuntimeError: the simulator broke" in err
    assert err.strip().splitlines()[-1].startswith("formation: error: internal error:")
    assert main([*argv, "--debug"]) == 1  # --debug anywhere on the line
    assert "Traceback" in capsys.readouterr().err


def test_out_of_memory_is_one_line(scenario, tmp_path, capsys, monkeypatch):
    from formation_control.outputs import write_run as pipeline

    def hungry(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(pipeline, "simulate_and_write", hungry)
    assert main(["run", str(scenario), "--out", str(tmp_path / "o"), "--quiet"]) == 1
    assert "out of memory" in _one_line(capsys.readouterr().err)


def test_a_write_that_fails_is_status_1(scenario, tmp_path, capsys, monkeypatch):
    from formation_control.outputs import run_files as report

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(report, "write_outputs", full)
    assert main(["run", str(scenario), "--out", str(tmp_path / "o"), "--quiet"]) == 1
    assert "No space left on device" in _one_line(capsys.readouterr().err)


def test_an_interrupted_write_leaves_no_partial_file(scenario, tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    real = np.savez_compressed

    def interrupted(file, **arrays):
        real(file, **dict(list(arrays.items())[:2]))  # 2 of the arrays are on disk
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez_compressed", interrupted)
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 130
    assert (out / "summary.json").is_file()  # what was finished is whole
    assert not (out / "trajectory.npz").exists()  # what was not is absent
    assert not list(out.glob(atomic.TEMP_GLOB))


def test_replacing_keeps_the_old_file_until_the_new_one_is_whole(tmp_path):
    path = tmp_path / "x.json"
    atomic.write_text(path, "old")
    with pytest.raises(RuntimeError), atomic.replacing(path) as tmp:
        tmp.write_text("new, half")
        assert tmp.suffix == ".json" and tmp.parent == tmp_path
        raise RuntimeError
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"]
    with atomic.replacing_dir(tmp_path / "bag") as building:
        building.mkdir()
        (building / "bag.mcap").write_text("data")
        assert not (tmp_path / "bag").exists()
    assert (tmp_path / "bag" / "bag.mcap").read_text() == "data"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag", "x.json"]


def test_parquet_without_pyarrow(scenario, tmp_path, capsys, monkeypatch):
    from formation_control.outputs import parquet_table as tidy

    monkeypatch.setattr(tidy, "available", lambda: False)
    out = tmp_path / "o"
    assert main(["run", str(scenario), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert (
        "formation: note: no trajectory.parquet (pyarrow is not installed: pip install "
        "'formation-control[parquet]')"
    ) in err
    assert (out / "trajectory.npz").is_file() and not (out / "trajectory.parquet").exists()
    wants = tmp_path / "wants.yaml"
    data = compose(scenario.read_text(), None)[0]
    data["outputs"]["parquet"] = True
    wants.write_text(yaml.dump(data, Dumper=CoreDumper))
    assert main(["run", str(wants), "--out", str(tmp_path / "p"), "--quiet"]) == 2
    assert _one_line(capsys.readouterr().err) == (
        "formation: error: outputs.parquet: trajectory.parquet needs the optional 'parquet' "
        "dependencies (pyarrow): pip install 'formation-control[parquet]'"
    )
    assert not (tmp_path / "p").exists()
