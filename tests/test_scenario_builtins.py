"""The built-in scenarios: the paper's two build exactly the set-ups scenario/experiments.py built
in code before it loaded them (hard-coded here), and every built-in validates and runs."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from formation_control import formation, geometry
from formation_control.formation.leader import PolylineLeader
from formation_control.model import DEFAULT, PAPER, RobotParams
from formation_control.model.state import FleetState
from formation_control.scenario import (
    builtin_names,
    builtin_text,
    experiments,
    load_builtin,
    problems,
)
from formation_control.sim.noise import IDEAL, PLATFORM, NoiseModel
from formation_control.sim.sensors import GROUND_TRUTH
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import simulate

PAPER_TABLE1 = {
    "E1": [52.8, 50.1, 49.7, 55.3, 58.4, 54.3, 52.1, 50.9],
    "E2": [53.6, 51.9, 49.2, 56.2, 56.5, 53.7, 51.7, 49.6],
    "E3": [51.4, 49.6, 50.4, 52.8, 53.2, 51.5, 50.4, 49.8],
}


# The set-ups exactly as scenario/experiments.py built them in code before the scenario files.
def _on_slots(offsets: np.ndarray, leader: PolylineLeader) -> FleetState:
    s = leader.sample(0.0)
    psi = float(s.heading[0])
    c, sn = np.cos(psi), np.sin(psi)
    rot = np.array([[c, -sn], [sn, c]])
    return FleetState.at_rest(s.xy[0] + offsets @ rot.T, np.full(len(offsets), psi))


def code_entity() -> Setup:
    offsets = formation.triangle(0.40)
    leader = PolylineLeader([[0.0, 0.0], [12.0, 0.0]], speed=0.10, accel=0.10, stop_at_end=False)
    return Setup(
        name="entity",
        description="3 robots, triangle of side 0.40 m, 0.30 x 0.40 m obstacle at x = 4 m",
        robot=RobotParams(),
        offsets=offsets,
        group=np.zeros(3, dtype=np.intp),
        leaders=[leader],
        obstacles=geometry.rectangle([4.0, 0.0], 0.30, 0.40),
        initial=_on_slots(offsets, leader),
        duration=80.0,
        noise=PLATFORM,
        steady_windows=((5.0, 25.0), (65.0, 80.0)),
        recovery_threshold=0.05,
        table_times=tuple(float(t) for t in range(10, 81, 10)),
        paper_table=PAPER_TABLE1,
    )


def code_simulation() -> Setup:
    offsets = formation.quadrilateral(0.80)
    leader = PolylineLeader(
        [[0.0, 0.0], [3.0, 0.0], [3.0, 5.0]], speed=0.12, accel=0.10, turn_radius=1.0
    )
    duration = float(np.ceil(leader.duration)) + 10.0
    return Setup(
        name="simulation",
        description="5 robots, quadrilateral formation, one turn, circular obstacle on the path",
        robot=RobotParams(),
        offsets=offsets,
        group=np.zeros(5, dtype=np.intp),
        leaders=[leader],
        obstacles=geometry.circle([3.0, 2.5], 0.25),
        initial=_on_slots(offsets, leader),
        duration=duration,
        noise=IDEAL,
        steady_windows=((5.0, 15.0),),
        recovery_threshold=0.02,
        table_times=tuple(float(t) for t in range(10, int(duration) + 1, 10)),
    )


def assert_leaders_equal(a: PolylineLeader, b: PolylineLeader) -> None:
    np.testing.assert_array_equal(a.waypoints, b.waypoints)
    for attr in ("cruise", "accel", "start_time", "stop_at_end", "length"):
        assert getattr(a, attr) == getattr(b, attr), attr
    for attr in ("_p0", "_h0", "_len", "_kappa", "_s0"):
        np.testing.assert_array_equal(getattr(a, attr), getattr(b, attr))
    t = np.linspace(0.0, a.duration + 5.0, 301)
    sa, sb = a.sample(t), b.sample(t)
    for f in dataclasses.fields(sa):
        np.testing.assert_array_equal(getattr(sa, f.name), getattr(sb, f.name))


def assert_setups_equal(a: Setup, b: Setup) -> None:
    """Every field of two set-ups, arrays bit for bit."""
    for f in dataclasses.fields(Setup):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "leaders":
            assert len(x) == len(y)
            for la, lb in zip(x, y, strict=True):
                assert_leaders_equal(la, lb)
        elif f.name == "obstacles":
            np.testing.assert_array_equal(x.vertices, y.vertices)
            np.testing.assert_array_equal(x.radius, y.radius)
            assert x.kind == y.kind
        elif f.name == "initial":
            for g in dataclasses.fields(x):
                np.testing.assert_array_equal(getattr(x, g.name), getattr(y, g.name))
        elif isinstance(x, np.ndarray):
            assert x.dtype == y.dtype, f.name
            np.testing.assert_array_equal(x, y)
        else:
            assert x == y, f.name


@pytest.mark.parametrize(
    ("name", "reference"), [("entity", code_entity), ("simulation", code_simulation)]
)
def test_paper_builtins_equal_the_code_built_setups(name, reference) -> None:
    _, setup, params, seed = load_builtin(name)
    assert_setups_equal(setup, reference())
    assert params == DEFAULT and seed == 0


@pytest.mark.parametrize(
    ("name", "reference"), [("entity", code_entity), ("simulation", code_simulation)]
)
def test_experiments_use_the_builtins(name, reference) -> None:
    assert_setups_equal(experiments.EXPERIMENTS[name](), reference())


def test_hard_coded_values() -> None:
    ent = code_entity()
    assert ent.noise == NoiseModel(
        "platform", position_sigma=0.010, heading_sigma=math.radians(0.5), wheel_sigma=0.02,
        latency_ticks=1,
    )  # fmt: skip
    assert ent.paper_table == experiments.PAPER_TABLE1 == PAPER_TABLE1
    sim = code_simulation()
    assert sim.duration == 75.0 and sim.table_times == (10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0)
    assert sim.sensors == GROUND_TRUTH and PAPER.attraction.mu == 0.05


def test_same_run_as_the_code_built_setup() -> None:
    """The first seconds of the entity run are identical (same set-up, same seed)."""
    _, setup, params, _ = load_builtin("entity", duration=2.0)
    a = simulate(setup, params, 3)
    b = simulate(dataclasses.replace(code_entity(), duration=2.0), DEFAULT, 3)
    for key, value in a.arrays().items():
        np.testing.assert_array_equal(value, b.arrays()[key], err_msg=key)


def test_builtin_list() -> None:
    names = builtin_names()
    assert {"entity", "simulation", "wedge_walls", "line_polygons", "sonar_circle"} <= set(names)


@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_validates_and_runs(name, tmp_path) -> None:
    path = tmp_path / f"{name}.yaml"
    path.write_text(builtin_text(name))
    assert problems(path) == []
    _, setup, params, seed = load_builtin(name, duration=2.0)
    result = simulate(setup, params, seed)
    assert np.all(np.isfinite(result.left)) and np.all(np.isfinite(result.right))
    assert result.xy.shape == (int(round(2.0 / params.dt)) + 1, setup.n, 2)
