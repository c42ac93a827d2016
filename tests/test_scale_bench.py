"""The scale benchmark's pieces (the timings themselves are never asserted)."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from formation_control.bench.scale import field, measure, run_scale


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


def test_compiled_backend_rows_and_a_real_batch() -> None:
    row = measure(4, "paper", batch=50, steps=1, warmup=0, backend="swarm")
    assert (row.n, row.batch, row.backend) == (4, 50, "swarm")
    assert measure(10, "default", steps=1, warmup=0).backend == "fleet"
    with pytest.raises(ValueError, match=r"ControllerParams\.safety\.enabled="):
        measure(10, "default", steps=1, warmup=0, backend="swarm")


def test_cli_bench_scale_refuses_compiled_default(tmp_path, capsys) -> None:
    from formation_control.cli.main import main

    argv = ["bench", "scale", "--controllers", "default", "--backend", "swarm"]
    assert main([*argv, "--quiet", "--out", str(tmp_path)]) == 2
    assert "needs safety.enabled" in capsys.readouterr().err
