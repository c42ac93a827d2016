"""The lockstep loop of many scenes (sim.batch, control.batch): batched equals one by one.

Every array of every run is compared with ``np.array_equal`` against the same set-up and
seed stepped alone through the Python loop (``simulate_loop``: a ``Simulation`` calling
``FleetController.step`` every tick)."""

from __future__ import annotations

import numpy as np
import pytest

import formation_control as fc
from formation_control.api import load
from formation_control.sim.batch import batchable, simulate_batch
from formation_control.sim.simulator import simulate, simulate_loop


def _equal(a: fc.api.SimResult, b: fc.api.SimResult) -> list[str]:
    """Names of the arrays that differ (or exist in one run only)."""
    xa, xb = a.arrays(), b.arrays()
    return sorted(k for k in xa.keys() | xb.keys() if not np.array_equal(xa.get(k), xb.get(k)))


def test_batched_entity_equals_one_by_one() -> None:
    _, setup, params, _ = load("entity", duration=6.0)
    seeds = [3, 0, 11]
    runs = simulate_batch([setup] * 3, params, seeds)
    for seed, run in zip(seeds, runs, strict=True):
        alone = simulate_loop(setup, params, seed)
        assert _equal(run, alone) == []
        assert np.array_equal(run.xy, alone.xy)
    # different seeds give different runs (the scenes do not share a stream)
    assert not np.array_equal(runs[0].xy, runs[1].xy)


def test_batched_trap_trials_equal_one_by_one_with_eq9_draws() -> None:
    """Trials of a trap family (jittered starts and obstacles, one roadmap each), long
    enough that eq. 9 draws and the safety filter acts in every scene."""
    seeds = [0, 1, 2]
    _, _, params, _ = load("head_on_3", duration=30.0)
    setups = [load("head_on_3", trial=s, duration=30.0)[1] for s in seeds]
    assert batchable(setups) == ""
    runs = simulate_batch(setups, params, seeds)
    for setup, seed, run in zip(setups, seeds, runs, strict=True):
        alone = simulate_loop(setup, params, seed)
        assert _equal(run, alone) == []
        assert np.any(run.f_disturbance != 0.0)  # eq. 9 drew in this scene
        assert run.governed.any()
    assert not np.array_equal(runs[0].xy, runs[1].xy)


def test_simulate_runs_the_compiled_loop_and_equals_the_python_loop() -> None:
    _, setup, params, _ = load("simulation", duration=4.0)
    ticks: list[int] = []
    fast = simulate(setup, params, 5, progress=lambda k, n: ticks.append(k))
    assert _equal(fast, simulate_loop(setup, params, 5)) == []
    assert ticks == list(range(1, fast.t.shape[0]))


def test_run_batch_equals_run_per_seed_with_trials() -> None:
    batch = fc.run_batch("collinear_3", seeds=[2, 0], trials=True, duration=8.0, keep_runs=True)
    assert batch.runs is not None
    for seed, kept in zip([2, 0], batch.runs, strict=True):
        alone = fc.run("collinear_3", seed=seed, trial=seed, duration=8.0)
        assert _equal(kept.sim, alone.sim) == []
        assert kept.summary.to_dict() == alone.summary.to_dict()


def test_batchable_names_what_it_cannot_batch() -> None:
    _, setup, _, _ = load("entity", duration=1.0)
    _, sonar, _, _ = load("sonar_circle", duration=1.0)
    _, other, _, _ = load("simulation", duration=1.0)
    assert batchable([setup, setup]) == ""
    assert batchable([sonar]) == "sonar or odometry sensing"
    assert "differ" in batchable([setup, other])
    assert batchable([]) == "no set-ups"


def test_simulate_batch_falls_back_one_by_one_and_checks_lengths() -> None:
    _, setup, params, _ = load("entity", duration=1.0)
    _, other, _, _ = load("simulation", duration=1.0)
    runs = simulate_batch([setup, other], params, [0, 0])
    assert _equal(runs[1], simulate_loop(other, params, 0)) == []
    with pytest.raises(ValueError, match="2 set-ups but 1 seeds"):
        simulate_batch([setup, setup], params, [0])


def test_a_sweep_task_batches_its_trials_and_scores_each_as_alone() -> None:
    """run_task steps its seeds together; every metric equals scoring the trial run alone
    (the build of trial s with seed s), and a broken change gives error rows."""
    from formation_control.scenario import builtin_text
    from formation_control.scenario.build import build
    from formation_control.scenario.overrides import load_changed
    from formation_control.sweep.trial import TaskSpec, run_task, score

    text = builtin_text("collinear_3")
    changes = (("duration", 6.0), ("controller.conflict.kp", 1.5))
    rows = run_task(TaskSpec(0, "collinear_3", "collinear", text, 0, changes, (4, 1, 2)))
    assert [r["seed"] for r in rows] == [4, 1, 2]
    scenario = load_changed(text, dict(changes), "collinear_3")
    for row in rows:
        setup, params, _ = build(scenario, trial=row["seed"])
        alone = score(setup, simulate_loop(setup, params, row["seed"]))
        assert row["error"] == "" and row["wall_s"] > 0
        for key, value in alone.items():
            assert value == row[key] or (value != value and row[key] != row[key]), key
    bad = run_task(TaskSpec(1, "collinear_3", "collinear", text, 0, (("duration", -1.0),), (0,)))
    assert bad[0]["error"].startswith("ScenarioError") and not bad[0]["success"]


def test_the_paper_preset_on_the_compiled_loop_equals_the_python_loop() -> None:
    """The paper preset (no estimator, no slot exchange, eq. 9 drawing in a door)."""
    from formation_control.model import preset

    _, setup, params, _ = load("door_3", trial=2, duration=15.0)
    paper = preset("paper").replace(dt=params.dt)
    fast = simulate(setup, paper, 7)
    assert _equal(fast, simulate_loop(setup, paper, 7)) == []
    assert np.any(fast.f_disturbance != 0.0)
