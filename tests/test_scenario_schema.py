"""The scenario model: generated from the core dataclasses, registries, round trips, what
``build`` makes of each section, and a property test over generated scenario files."""

from __future__ import annotations

import dataclasses
import math
import tempfile
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from formation_control import geometry
from formation_control.cli.main import main
from formation_control.model import GROUPS, PRESETS, ControllerParams, RobotParams
from formation_control.scenario import (
    Scenario,
    build,
    builtin_names,
    builtin_text,
    dump_scenario,
    load,
    load_scenario,
)
from formation_control.scenario.base import Spec
from formation_control.scenario.controllers import CONTROLLERS
from formation_control.scenario.fields import unit_of
from formation_control.scenario.noise import NoiseFields
from formation_control.scenario.registry import Registry
from formation_control.scenario.robots import CircleFootprint, RectangleFootprint, RobotsSpec
from formation_control.scenario.sensing import OdometrySpec, SonarSensors
from formation_control.sim.noise import NoiseModel
from formation_control.sim.sensors import Odometry, SonarRing

LEADER = {"type": "waypoints", "waypoints": [[0.0, 0.0], [5.0, 0.0]], "speed": 0.1}


def scenario(**kw: Any) -> Scenario:
    data: dict[str, Any] = {
        "robots": {"count": 3},
        "formation": {"type": "triangle"},
        "leader": LEADER,
    }
    data.update(kw)
    return Scenario.model_validate(data)


# ------------------------------------------------------------- one declaration per parameter


_NOT_LIMITS = ("radius", "wheel_base", "axle_offset", "speed_max", "accel_max", "wheel_speed_max")

# every parameter group of each controller preset: (its model, its class, the preset's values)
_GROUP_MODELS = [
    (CONTROLLERS[name].model_fields[group].annotation, cls, getattr(PRESETS[name], group), ())
    for name in PRESETS
    for group, cls in GROUPS.items()
]


@pytest.mark.parametrize(
    ("model", "cls", "defaults", "skip"),
    [
        (CONTROLLERS["paper"], ControllerParams, PRESETS["paper"], ()),
        (CONTROLLERS["default"], ControllerParams, PRESETS["default"], ()),
        (RobotsSpec, RobotParams, None, ("length", "width", "radius")),
        (RectangleFootprint, RobotParams, None, _NOT_LIMITS),
        (SonarSensors, SonarRing, None, ()),
        (OdometrySpec, Odometry, None, ()),
        (NoiseFields, NoiseModel, None, ()),
        *_GROUP_MODELS,
    ],
)
def test_fields_follow_the_dataclass_declarations(model, cls, defaults, skip) -> None:
    for f in dataclasses.fields(cls):
        if "unit" not in f.metadata or f.name in skip:
            continue
        info = model.model_fields[f.name]
        unit, desc = f.metadata["unit"], f.metadata["description"]
        assert info.description == (f"{desc} [{unit}]" if unit else desc)
        assert unit_of(info) == unit
        want = f.default if defaults is None else getattr(defaults, f.name)
        assert info.default == want, f.name
        bounds = {k: getattr(m, k) for m in info.metadata for k in ("ge", "gt", "le", "lt")
                  if hasattr(m, k)}  # fmt: skip
        want_bounds = {
            k: f.metadata[k] for k in ("ge", "gt", "le", "lt") if f.metadata[k] is not None
        }
        if model is not RectangleFootprint:
            assert bounds == want_bounds, f.name


def test_footprint_bounds_are_tightened_and_circle_needs_a_radius() -> None:
    assert RectangleFootprint.model_fields["length"].metadata[0].ge == 0.001
    assert CircleFootprint.model_fields["radius"].is_required()


def test_registry_rejects_duplicates_and_needs_a_type_literal() -> None:
    reg = Registry("thing")

    class A(Spec):
        type: Literal["a"]

    class B(Spec):
        type: Literal["a"]

    class C(Spec):
        kind: str = "c"

    reg.register(A)
    with pytest.raises(ValueError, match="thing type 'a' is already registered"):
        reg.register(B)
    with pytest.raises(TypeError, match="type: Literal"):
        reg.register(C)
    assert reg.names() == ["a"] and "a" in reg and reg["a"] is A


# --------------------------------------------------------------------------- round trips


@pytest.mark.parametrize("name", builtin_names())
def test_builtins_round_trip(name) -> None:
    sc = load_scenario(builtin_text(name))
    again = load_scenario(dump_scenario(sc))
    assert again == sc
    assert again.model_dump() == sc.model_dump()


def test_everything_round_trips(tmp_path) -> None:
    sc = scenario(
        robots={
            "list": [{"pose": [-2.0, 0.5, 10]}, {"pose": [-2.0, -0.5, 0]}, {"pose": [-3, 0, 0]}],
            "footprint": {"type": "circle", "radius": 0.2},
            "speed_max": 0.4,
        },
        formation={"type": "custom", "offsets": [[0, 0.5], [0, -0.5], [-0.6, 0]],
                   "assignment": "nearest"},
        leader={**LEADER, "type": "robot", "robot": 2, "turn_radius": 0.2, "start_time": 1.0},
        obstacles=[
            {"type": "circle", "center": [3, 0], "radius": 0.2},
            {"type": "rectangle", "center": [4, 1], "length": 0.3, "width": 0.2, "angle_deg": 30},
            {"type": "polygon", "vertices": [[5, 0], [6, 0], [5.5, 1]]},
            {"type": "wall", "a": [2, -2], "b": [6, -2], "thickness": 0.1},
        ],
        controller={"type": "paper", "attraction": {"mu": 0.07}},
        sensors={"type": "sonar", "count": 6, "odometry": {"drift": 0.02}},
        noise={"name": "mine", "position_sigma": 0.002, "latency_ticks": 2},
        duration=12.5,
        dt=0.04,
        seed=9,
        metrics={"steady_windows": [[1, 2]], "table_times": [1, 2], "paper_table": {"E1": [1, 2]}},
        outputs={"plots": False},
    )  # fmt: skip
    path = tmp_path / "all.yaml"
    path.write_text(dump_scenario(sc))
    assert load_scenario(path) == sc
    assert yaml.safe_load(path.read_text())["controller"]["attraction"]["mu"] == 0.07


# -------------------------------------------------------------------------------- build


def test_build_sections() -> None:
    sc = scenario(
        robots={"list": [{"pose": [-2, 0.6, 0]}, {"pose": [-2, -0.6, 0]}, {"pose": [-3.5, 0, 90]}],
                "footprint": {"type": "circle", "radius": 0.2}, "speed_max": 0.4},
        formation={"type": "custom", "offsets": [[-0.6, 0], [0, 0.5], [0, -0.5]],
                   "assignment": "nearest"},
        leader={**LEADER, "type": "robot", "robot": 1},
        obstacles=[
            {"type": "rectangle", "center": [4, 1], "length": 0.3, "width": 0.2, "angle_deg": 90},
            {"type": "wall", "a": [2, -2], "b": [6, -2], "thickness": 0.1},
        ],
        controller={"type": "paper", "attraction": {"mu": 0.07}},
        sensors={"type": "sonar", "count": 6},
        noise={"position_sigma": 0.002},
        dt=0.04,
        seed=9,
    )  # fmt: skip
    setup, params, seed = build(sc)
    assert setup.robot == RobotParams.circle(0.2, speed_max=0.4)
    # nearest: robot 2 (behind) takes the rear slot, the others the front slots they face
    np.testing.assert_array_equal(setup.offsets, [[0, 0.5], [0, -0.5], [-0.6, 0]])
    np.testing.assert_allclose(setup.initial.theta, [0, 0, math.pi / 2])
    assert setup.leader_robots == (1,)
    assert setup.obstacles.kind == ("rectangle", "wall")
    np.testing.assert_allclose(
        setup.obstacles[0].vertices[0],
        geometry.rectangle([4, 1], 0.3, 0.2, math.pi / 2).vertices[0],
    )
    assert params == PRESETS["paper"].replace(**{"attraction.mu": 0.07}, dt=0.04) and seed == 9
    assert setup.sensors.kind == "sonar" and setup.sensors.sonar == SonarRing(count=6)
    assert setup.noise == NoiseModel("custom", position_sigma=0.002)
    # no duration: the leader's 51 s (5 m at 0.1 m/s with 1 s ramps) plus 10 s
    assert setup.duration == 61.0 and setup.table_times == (10.0, 20.0, 30.0, 40.0, 50.0, 60.0)


def test_random_start_is_reproducible_and_clear() -> None:
    region = [-4.0, -2.0, -1.0, 2.0]
    sc = scenario(
        robots={"count": 6, "initial": {"type": "random", "seed": 3, "region": region}},
        formation={"type": "circle", "assignment": "nearest"},
        obstacles=[{"type": "circle", "center": [-2.5, 0.0], "radius": 0.3}],
    )
    a, _, _ = build(sc)
    b, _, _ = build(sc)
    np.testing.assert_array_equal(a.initial.xy, b.initial.xy)
    body = geometry.rect_vertices(a.initial.xy, a.initial.theta, 0.3, 0.3)
    clear = geometry.footprint_clearance_matrix(body, body)
    assert np.all(clear[~np.eye(6, dtype=bool)] > 0.05)
    assert np.all(geometry.footprint_clearance_matrix(body, a.obstacles.vertices, 0, 0.3) > 0.05)
    assert np.all(body.reshape(-1, 2).min(axis=0) >= region[:2])
    assert np.all(body.reshape(-1, 2).max(axis=0) <= region[2:])
    assert sorted(map(tuple, a.offsets)) == sorted(map(tuple, build(
        scenario(robots={"count": 6}, formation={"type": "circle"}))[0].offsets))  # fmt: skip


def test_controller_defaults_to_the_default_preset() -> None:
    _, params, _ = build(scenario())
    assert params == PRESETS["default"]


def test_grouped_controller_keys_override_a_preset() -> None:
    # the example: both values are the default preset's own
    same = {"type": "default", "safety": {"obstacle_reserve": 0.06}, "reciprocal": {"horizon": 2.0}}
    assert build(scenario(controller=same))[1] == PRESETS["default"]
    # changed values replace those fields only; the rest of each group is the preset's
    text = (
        "robots: {count: 3}\nformation: {type: triangle}\n"
        "leader: {type: waypoints, waypoints: [[0, 0], [5, 0]], speed: 0.1}\n"
        "controller:\n  type: default\n  dt: 0.04\n  safety: {obstacle_reserve: 0.08}\n"
        "  reciprocal: {horizon: 3.0}\n  conflict: {tau: 0.0}\n"
    )
    _, _, params, _ = load(text)
    want = PRESETS["default"].replace(
        **{"safety.obstacle_reserve": 0.08, "reciprocal.horizon": 3.0, "conflict.tau": 0.0},
        dt=0.04,
    )
    assert params == want
    assert params.safety.enabled and params.safety.robot_reserve == 0.03
    assert params.detour_clearance == params.relaxation_margin == 0.08  # follow the reserve
    # the paper preset's groups keep the paper's values
    _, paper, _ = build(scenario(controller={"type": "paper", "safety": {"enabled": True}}))
    assert paper == PRESETS["paper"].replace(**{"safety.enabled": True})
    assert paper.safety.robot_reserve == 0.01 and paper.attraction.mu == 0.05
    # a group value given as null follows the reserve in the paper preset too
    ctl = {"type": "paper", "detours": {"clearance": None}}
    assert build(scenario(controller=ctl))[1].detour_clearance == 0.06


# ------------------------------------------------------------------------- property test


def _formation(draw: Any, n: int) -> dict[str, Any]:
    shapes = ["line", "column", "wedge", "circle", "custom"]
    shapes += ["triangle"] if n == 3 else []
    shapes += ["quadrilateral"] if n == 5 else []
    kind = draw(st.sampled_from(shapes))
    s = draw(st.floats(0.5, 0.8))
    if kind == "triangle":
        return {"type": kind, "side": s}
    if kind == "quadrilateral":
        return {"type": kind, "spacing": s + 0.2}
    if kind == "circle":
        chord = 2.0 * math.sin(math.pi / n) if n > 1 else 1.0
        return {"type": kind, "radius": s / chord}
    if kind == "wedge":
        return {"type": kind, "spacing": s, "angle_deg": draw(st.floats(30.0, 60.0))}
    if kind == "custom":
        return {
            "type": kind,
            "offsets": [[-0.1 * (i % 2), (i - (n - 1) / 2) * s] for i in range(n)],
        }
    return {"type": kind, "spacing": s}


def _obstacle(draw: Any) -> dict[str, Any]:
    x, y = draw(st.floats(3.5, 6.0)), draw(st.floats(-1.5, 1.5))
    r = draw(st.floats(0.1, 0.3))
    kind = draw(st.sampled_from(["circle", "rectangle", "polygon", "wall"]))
    if kind == "circle":
        return {"type": kind, "center": [x, y], "radius": r}
    if kind == "rectangle":
        return {"type": kind, "center": [x, y], "length": r, "width": 2 * r,
                "angle_deg": draw(st.floats(-90, 90))}  # fmt: skip
    if kind == "polygon":
        return {"type": kind, "vertices": [[x, y], [x + 2 * r, y], [x + r, y + 2 * r]]}
    return {"type": kind, "a": [x, y], "b": [x + 1.0, y + r], "thickness": 0.1}


@st.composite
def scenario_dicts(draw: Any) -> dict[str, Any]:
    n = draw(st.integers(1, 6))
    robots: dict[str, Any] = {"count": n}
    if draw(st.booleans()):
        robots["footprint"] = {"type": "circle", "radius": 0.15}
    formation = _formation(draw, n)
    if draw(st.integers(0, 3)) == 0:
        robots["initial"] = {"type": "random", "seed": draw(st.integers(0, 9)),
                             "region": [-6.0, -2.5, -1.5, 2.5]}  # fmt: skip
        formation["assignment"] = draw(st.sampled_from(["fixed", "nearest"]))
    turn = draw(st.booleans())
    waypoints = [[0.0, 0.0], [4.0, 0.0]] + ([[4.0, 3.0]] if turn else [])
    leader: dict[str, Any] = {
        "type": "waypoints",
        "waypoints": waypoints,
        "speed": draw(st.floats(0.05, 0.2)),
        "stop_at_end": draw(st.booleans()),
    }
    if draw(st.integers(0, 3)) == 0:
        leader = {**leader, "type": "robot", "robot": draw(st.integers(0, n - 1))}
    return {
        "name": "generated",
        "robots": robots,
        "formation": formation,
        "leader": leader,
        "obstacles": [_obstacle(draw) for _ in range(draw(st.integers(0, 3)))],
        "controller": {"type": draw(st.sampled_from(["default", "paper"]))},
        "noise": draw(st.sampled_from(["ideal", "platform"])),
        "duration": draw(st.floats(2.0, 3.0)),
        "seed": draw(st.integers(0, 2**16)),
        "outputs": {"table": False, "plots": False, "arrays": False, "parquet": True},
    }  # fmt: skip


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenario_dicts())
def test_generated_scenarios_validate_and_run_finite(data) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "gen.yaml"
        path.write_text(yaml.safe_dump(data, sort_keys=False))
        assert main(["validate", str(path)]) == 0
        out = Path(tmp) / "out"
        assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
        table = pq.read_table(out / "trajectory.parquet").to_pydict()
        wheels = np.array([table["wheel_left"], table["wheel_right"]])
        assert np.all(np.isfinite(wheels))
        n = data["robots"]["count"]
        steps = int(round(data["duration"] / 0.05))
        assert len(table["t"]) == n * (steps + 1)


def test_the_docs_example_is_a_valid_scenario() -> None:
    page = (Path(__file__).parents[1] / "docs" / "scenarios.md").read_text()
    example = page.split("```yaml\n", 1)[1].split("```", 1)[0]
    sc = load_scenario(example)
    assert sc.name == "my_fleet" and len(sc.obstacles) == 4
    setup, params, seed = build(sc)
    assert setup.n == 4 and setup.duration == 90.0 and params.dt == 0.05 and seed == 0
