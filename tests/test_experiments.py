"""The paper's two experiments meet the core issue's numbers for seeds 0-9.

entity (default controller): 0 collision steps, body clearance to the obstacle
>= 0.05 m, robots never touch, steady-state mean error <= 25 mm per robot in
5-25 s and 65-80 s, recovery <= 15 s. simulation: 0 collision steps and the
formation back under 20 mm within 10 s of passing the obstacle. The paper
controller must run both without NaN or limit violations (its numbers are
reported, not asserted).
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
import pytest

from formation_control.model import preset
from formation_control.scenario.experiments import EXPERIMENTS
from formation_control.sim import metrics
from formation_control.sim.simulator import simulate

SEEDS = range(10)


def _run(args: tuple[str, str, int]) -> dict[str, Any]:
    name, controller, seed = args
    setup = EXPERIMENTS[name]()
    result = simulate(setup, preset(controller), seed)
    summary = metrics.summarize(result, setup, name, controller, seed)
    err = result.error
    t = result.t
    summary["_steady_by_window"] = [
        err[(t >= a) & (t <= b)].mean(axis=0).tolist() for a, b in setup.steady_windows
    ]
    summary["_finite"] = bool(
        np.all(np.isfinite(result.left)) and np.all(np.isfinite(result.right))
    )
    return summary


@pytest.fixture(scope="module")
def runs() -> dict[tuple[str, str, int], dict[str, Any]]:
    jobs = [(e, "default", s) for e in ("entity", "simulation") for s in SEEDS]
    jobs += [(e, "paper", 0) for e in ("entity", "simulation")]
    with ProcessPoolExecutor(max_workers=2) as pool:
        return dict(zip(jobs, pool.map(_run, jobs), strict=True))


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_entity_default_meets_the_numbers(runs, seed: int) -> None:
    s = runs[("entity", "default", seed)]
    assert s["collision_steps"] == {"robot_robot": 0, "robot_obstacle": 0}
    assert s["min_clearance_m"]["robot_obstacle"] >= 0.05
    assert s["min_clearance_m"]["robot_robot"] > 0.0
    for window in s["_steady_by_window"]:  # 5-25 s and 65-80 s, each robot
        assert max(window) <= 0.025
    assert s["recovery_s"] is not None and s["recovery_s"] <= 15.0
    assert s["limit_violations"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
def test_simulation_default_meets_the_numbers(runs, seed: int) -> None:
    s = runs[("simulation", "default", seed)]
    assert s["collision_steps"] == {"robot_robot": 0, "robot_obstacle": 0}
    assert s["recovery_threshold_mm"] == pytest.approx(20.0)
    assert s["recovery_s"] is not None and s["recovery_s"] <= 10.0
    assert s["limit_violations"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["entity", "simulation"])
def test_paper_controller_runs_every_experiment(runs, name: str) -> None:
    s = runs[(name, "paper", 0)]
    assert s["_finite"]
    assert s["limit_violations"] == 0
    assert s["controller"] == "paper"
