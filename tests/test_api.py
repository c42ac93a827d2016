"""The Python API (formation_control.api): run, Simulation, run_batch, the result objects."""

from __future__ import annotations

import doctest
import json

import numpy as np
import pytest

import formation_control as fc
from formation_control import api
from formation_control.model.state import WheelCommand
from formation_control.scenario import load_builtin
from formation_control.sim import metrics
from formation_control.sim.simulator import SimResult, simulate


def _same(a: SimResult, b: SimResult) -> None:
    aa, bb = a.arrays(), b.arrays()
    assert aa.keys() == bb.keys()
    for name in aa:
        np.testing.assert_array_equal(aa[name], bb[name], err_msg=name)
    np.testing.assert_array_equal(a.t, b.t)


def test_public_names_are_exported() -> None:
    for name in fc.__all__:
        assert getattr(fc, name) is not None
    assert fc.run is api.run and fc.Simulation is api.Simulation
    with pytest.raises(AttributeError):
        _ = fc.no_such_name  # type: ignore[attr-defined]


def test_docstring_examples_run() -> None:
    for module in (api, fc):
        failed, tried = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
        assert tried > 0 and failed == 0, module.__name__


def test_run_equals_simulate_and_summarize() -> None:
    _, setup, params, seed = load_builtin("entity", duration=4.0)
    res = fc.run("entity", duration=4.0)
    assert res.seed == seed == 0 and res.controller == "default"
    _same(res.sim, simulate(setup, params, seed))
    expect = metrics.summarize(res.sim, setup, setup.name, "default", seed)
    assert res.summary.to_dict() == expect
    assert res.summary.collisions == sum(expect["collision_steps"].values()) == 0
    assert res.summary.n_robots == 3 and res.summary.steps == 80
    assert set(res.arrays) <= set(api.UNITS) and res.arrays["xy"].shape == (81, 3, 2)
    np.testing.assert_allclose(res.error, np.linalg.norm(res.xy - res.sim.slot_xy, axis=2))


def test_run_takes_a_file_a_scenario_and_a_preset(tmp_path) -> None:
    from formation_control.scenario import builtin_text, load_scenario

    path = tmp_path / "mine.yaml"
    path.write_text(builtin_text("simulation"))
    by_file = fc.run(path, seed=3, duration=2.0)
    by_model = fc.run(load_scenario(path), seed=3, duration=2.0)
    _same(by_file.sim, by_model.sim)
    paper = fc.run(path, seed=3, duration=2.0, controller="paper")
    assert paper.controller == "paper" and paper.summary.controller == "paper"
    assert paper.params.conflict.tau == fc.preset("paper").conflict.tau
    assert not np.array_equal(paper.sim.left, by_file.sim.left)


def test_unknown_scenario_is_one_clear_error() -> None:
    with pytest.raises(ValueError, match=r"'nope' is not a scenario file; .*entity"):
        fc.run("nope")


def test_simulation_stepwise_equals_simulate_bit_for_bit() -> None:
    for name in ("entity", "sonar_circle"):
        _, setup, params, _ = load_builtin(name, duration=3.0)
        sim = fc.Simulation(name, duration=3.0)
        state = sim.reset(seed=5)
        np.testing.assert_array_equal(state.xy, setup.initial.xy)
        ticks = 0
        while not sim.done:
            sim.step()
            ticks += 1
        assert ticks == sim.steps == 60 and sim.t == pytest.approx(3.0)
        _same(sim.result(), simulate(setup, params, 5))
        half = fc.Simulation(name, duration=3.0)
        half.reset(5)
        for _ in range(20):
            half.step()
        part = half.result()
        assert part.t.shape == (21,)
        np.testing.assert_array_equal(part.xy, sim.result().xy[:21])


def test_simulation_refuses_steps_out_of_order() -> None:
    sim = fc.Simulation("entity", duration=0.1)
    with pytest.raises(RuntimeError, match="reset"):
        sim.step()
    sim.reset()
    sim.step()
    sim.step()
    with pytest.raises(RuntimeError, match="ended at t = 0.1 s"):
        sim.step()


class StopController:
    """A user's controller: every wheel still."""

    def initial_memory(self, state):
        return None

    def step(self, state, slots, obstacles, memory, rng):
        from formation_control.control.memory import Diagnostics

        n = state.n
        zero, flags = np.zeros((n, 2)), np.zeros(n, dtype=bool)
        diag = Diagnostics(zero, zero, zero, zero, zero, zero, flags, flags, flags, flags)
        z = np.zeros(n)
        return WheelCommand(z, z, z, z), memory, diag


def test_simulation_drives_a_users_controller() -> None:
    sim = fc.Simulation("simulation", controller=StopController(), duration=2.0)
    start = sim.reset(0)
    while not sim.done:
        state = sim.step()
        assert sim.command is not None and not np.any(sim.command.left)
    np.testing.assert_allclose(state.xy, start.xy, atol=1e-12)  # ideal noise: nobody moves
    out = sim.finish()
    assert out.controller == "StopController" and out.summary.collisions == 0


def test_run_batch_equals_runs_one_by_one() -> None:
    batch = fc.run_batch("entity", seeds=[4, 1, 7], duration=5.0)
    assert batch.seeds == [4, 1, 7] and batch.runs is None
    for seed, summary in zip(batch.seeds, batch.summaries, strict=True):
        assert summary.to_dict() == fc.run("entity", seed=seed, duration=5.0).summary.to_dict()
    rows = batch.table()
    assert [r["seed"] for r in rows] == [4, 1, 7]
    assert all(r["collision_steps"] == 0 and r["steady_error_mm"] is not None for r in rows)
    kept = fc.run_batch("entity", seeds=[1], duration=1.0, keep_runs=True)
    assert kept.runs is not None and kept.runs[0].xy.shape == (21, 3, 2)


def test_result_writes_its_files(tmp_path) -> None:
    res = fc.run("entity", duration=2.0)
    files = res.save(tmp_path / "out")
    names = {p.name for p in files}
    assert {"summary.json", "trajectory.npz", "trajectory.png", "trajectory.parquet"} <= names
    saved = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert saved == res.summary.to_dict()
    assert [p.name for p in res.plot(tmp_path / "pics")] == ["trajectory.png", "errors.png"]
    import pyarrow.parquet as pq

    table = pq.read_table(res.to_parquet(tmp_path / "t.parquet"))
    assert table.num_rows == 41 * 3
