"""The scale benchmark's pieces (the timings themselves are never asserted)."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from formation_control.bench.scale import field, footprint_clearance, measure, run_scale


def test_field_places_small_formations_at_the_stated_density() -> None:
    offsets, group, leaders = field(10, "paper")
    assert offsets.shape == (10, 2) and group.shape == (10,)
    assert list(np.bincount(group)) == [3, 4, 3]  # triangle, quadrilateral, triangle
    assert len(leaders) == 3
    starts = np.array([ld.sample(0.0).xy[0] for ld in leaders])
    assert np.linalg.norm(starts[1] - starts[0]) == pytest.approx(1.2)
    with pytest.raises(ValueError, match="density"):
        field(10, "dense")


def test_batch_copies_multiply_the_fleet_without_touching() -> None:
    row = measure(7, "paper", batch=3, steps=1, warmup=0)
    assert row.n == 7 and row.batch == 3
    assert row.ms_per_step > 0 and row.robot_steps_per_s > 0 and row.peak_mem_mb > 0


def test_run_scale_writes_the_table_and_the_plot(tmp_path) -> None:
    rows = run_scale([10, 30], tmp_path, controllers=("paper",), steps=1, isolate=False)
    assert [r.n for r in rows] == [10, 30]
    with (tmp_path / "scale.csv").open() as fh:
        table = list(csv.DictReader(fh))
    assert {
        "n",
        "batch",
        "ms_per_step",
        "robot_steps_per_s",
        "realtime_factor",
        "peak_mem_mb",
    } <= set(table[0])
    assert (tmp_path / "scale.png").stat().st_size > 1000


def test_cli_bench_scale_writes_and_rejects_unknown_controllers(tmp_path, capsys) -> None:
    from formation_control.cli.main import main

    assert (
        main(["bench", "scale", "--n", "10", "--steps", "1", "--quiet", "--out", str(tmp_path)])
        == 0
    )
    assert (tmp_path / "scale.csv").exists() and (tmp_path / "scale.png").exists()
    assert "robot-steps/s" in capsys.readouterr().out
    assert main(["bench", "scale", "--controllers", "nope", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["formation: error: unknown controller 'nope'; expected one of: default, paper"]


def test_footprint_clearance_is_the_gap_between_the_squares() -> None:
    from formation_control.model import RobotParams
    from formation_control.model.state import FleetState

    robot = RobotParams()  # 0.30 x 0.30 m squares, rounding robot.radius
    xy = np.array([[0.0, 0.0], [0.5, 0.0], [1.5, 0.0]])
    state = FleetState.at_rest(xy, np.zeros(3))
    want = 0.5 - robot.length - 2.0 * robot.radius  # face to face along x
    assert footprint_clearance(state, robot) == pytest.approx(want, abs=1e-12)
    turned = FleetState.at_rest(xy[:2], np.array([0.0, np.pi / 4]))  # a corner points at a face
    corner = 0.5 - 0.5 * robot.length - robot.half_diagonal - robot.radius
    assert footprint_clearance(turned, robot) == pytest.approx(corner, abs=1e-12)
    assert footprint_clearance(FleetState.at_rest(xy[[0, 2]], np.zeros(2)), robot) == np.inf


def test_scale_rows_report_safety_and_both_presets_run_on_the_fleet_step() -> None:
    row = measure(40, "default", steps=3, warmup=1)
    assert row.collision_steps == 0 and row.min_clearance_m > 0.0
    paper = measure(7, "paper", steps=1, warmup=0)
    assert np.isfinite(paper.min_clearance_m) and paper.collision_steps >= 0


def test_cli_bench_scale_has_no_backend_choice(tmp_path, capsys) -> None:
    from formation_control.cli.main import main

    argv = ["bench", "scale", "--n", "10", "--backend", "swarm", "--out", str(tmp_path)]
    assert main(argv) == 2
    assert "unrecognized arguments: --backend" in capsys.readouterr().err
