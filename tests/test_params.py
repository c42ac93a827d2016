"""Tests for formation_control.model: published values, derived quantities, bounds checks,
parameter groups and paths, presets and the documentation rows."""

from __future__ import annotations

import dataclasses
import math

import pytest

from formation_control import model as params
from formation_control.model import GROUPS, ControllerParams, RobotParams

CLASSES = (ControllerParams, RobotParams, *GROUPS.values())
"""Every class with declared fields (a group's messages read ControllerParams.<group>)."""


def prefix(cls: type) -> str:
    """How a bounds message names a class's fields."""
    group = getattr(cls, "GROUP", "")
    return f"ControllerParams.{group}" if group else cls.__name__


def numeric_fields(cls: type) -> list[dataclasses.Field]:
    return [
        f
        for f in dataclasses.fields(cls)
        if isinstance(f.default, int | float) and not isinstance(f.default, bool)
    ]


def bounded(cls: type) -> list[tuple[str, str, float]]:
    """(field, bound kind, bound) for every declared bound."""
    return [
        (f.name, key, f.metadata[key])
        for f in numeric_fields(cls)
        for key in ("ge", "gt", "le", "lt")
        if f.metadata.get(key) is not None
    ]


# ======================================================================= published values


def test_paper_preset_has_the_published_values() -> None:
    p = params.PAPER
    a, nb, ob = p.attraction, p.neighbours, p.obstacles
    assert nb.P == 2.1
    assert a.I1 == nb.I2 == ob.I3 == 0.15
    assert a.mu == nb.rho == ob.sigma == 0.05
    assert nb.L == 0.40
    assert p.dt == 0.05  # 20 Hz
    assert params.preset("paper") is params.PAPER


def test_robot_defaults_are_the_published_values() -> None:
    r = RobotParams()
    assert r.speed_max == 0.5
    assert r.accel_max == 1.5
    assert (r.length, r.width) == (0.30, 0.30)
    assert r.wheel_speed_max >= r.speed_max  # a robot at full speed can still steer
    assert math.isclose(r.half_diagonal, 0.5 * math.hypot(0.3, 0.3))
    assert math.isclose(r.omega_max, 2 * r.wheel_speed_max / r.wheel_base)


def test_paper_preset_switches_every_extra_off() -> None:
    p = params.PAPER
    for path in (
        "attraction.vector_pd",
        "attraction.feedforward",
        "dynamics.exact_linearisation",
        "neighbours.rest_lengths",
        "neighbours.repulsive_only",
        "safety.enabled",
        "relaxation.enabled",
        "detours.enabled",
        "exchange.enabled",
    ):
        assert p.get(path) is False, path
    assert p.contact.gain == p.escape.gain == p.dynamics.damping == p.attraction.limit == 0.0
    assert p.reciprocal.horizon == p.knot.speed == p.crowd.speed == p.passing.gain == 0.0
    assert p.pin.speed == 0.0


# ==================================================================== derived quantities


def test_paper_loop_frequency_and_damping() -> None:
    p = params.PAPER
    # sqrt(I1 / M) = sqrt(0.15 / 0.025) = sqrt(6) = 2.449 rad/s
    assert math.isclose(p.natural_frequency, math.sqrt(6.0), rel_tol=1e-12)
    assert abs(p.natural_frequency - 2.449) < 1e-3
    # mu / (2 sqrt(I1 M)) = 0.05 / (2 sqrt(0.00375)) = 0.408
    assert math.isclose(p.damping_ratio, 0.05 / (2 * math.sqrt(0.15 * 0.025)), rel_tol=1e-12)
    assert abs(p.damping_ratio - 0.408) < 1e-3
    # the default's mu = 0.08 gives the 0.65 its change log quotes
    assert abs(params.DEFAULT.damping_ratio - 0.653) < 1e-3


def test_damping_ratio_includes_virtual_friction() -> None:
    p = params.PAPER.replace(**{"dynamics.damping": 0.05})
    assert math.isclose(p.damping_ratio, 0.10 / (2 * math.sqrt(0.15 * 0.025)), rel_tol=1e-12)


@pytest.mark.parametrize("mass", [0.025, 0.5, 2.0])
@pytest.mark.parametrize("lever_arm", [0.05, 0.1, 0.3])
def test_inertia_is_mass_times_lever_arm_squared(mass: float, lever_arm: float) -> None:
    p = params.PAPER.replace(dynamics={"mass": mass, "lever_arm": lever_arm})
    assert math.isclose(p.dynamics.inertia, mass * lever_arm**2, rel_tol=1e-15)
    assert math.isclose(params.PAPER.dynamics.inertia, 0.025 * 0.1**2, rel_tol=1e-15)


def test_window_steps() -> None:
    assert params.PAPER.window_steps == 40  # 2 s at 20 Hz
    assert params.PAPER.replace(**{"conflict.window": 0.01}).window_steps == 1  # at least one


# ========================================================================== bounds checks


@pytest.mark.parametrize(
    ("cls", "name", "kind", "bound"),
    [(cls, *b) for cls in CLASSES for b in bounded(cls)],
    ids=lambda x: getattr(x, "__name__", str(x)),
)
def test_out_of_range_values_raise_naming_the_field(cls, name, kind, bound) -> None:
    bad = {"ge": bound - 1, "gt": bound, "le": bound + 1, "lt": bound}[kind]
    with pytest.raises(ValueError, match=rf"^{prefix(cls)}\.{name}: expected a value"):
        cls(**{name: bad})
    # and the bound itself is accepted where it is inclusive
    if kind in ("ge", "le"):
        kwargs = {name: bound}
        if cls is RobotParams and name in ("length", "width"):
            kwargs["radius"] = 0.1  # a zero-size rectangle needs a rounding radius
        assert getattr(cls(**kwargs), name) == bound


def test_every_bound_kind_is_covered() -> None:
    kinds = {k for cls in CLASSES for _, k, _ in bounded(cls)}
    assert {"ge", "gt", "le"} <= kinds
    assert sum(len(bounded(cls)) for cls in GROUPS.values()) >= 40


@pytest.mark.parametrize("cls", CLASSES)
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_values_raise(cls, value: float) -> None:
    for f in numeric_fields(cls):
        want = "an integer" if type(f.default) is int else "a finite"
        with pytest.raises(ValueError, match=rf"{prefix(cls)}\.{f.name}: expected {want}"):
            cls(**{f.name: value})


def test_error_message_states_the_bound_and_unit() -> None:
    with pytest.raises(ValueError, match=r"ControllerParams\.dt: expected a value <= 1\.0 s, "):
        ControllerParams(dt=1.5)
    with pytest.raises(ValueError, match=r"RobotParams\.speed_max: expected a value >= 0\.001 m/s"):
        RobotParams(speed_max=0.0)
    with pytest.raises(ValueError, match=r"^ControllerParams\.attraction\.I1: .* got -0\.1$"):
        params.Attraction(I1=-0.1)
    with pytest.raises(ValueError, match=r"^ControllerParams\.crowd\.count: expected an integer"):
        params.PAPER.replace(**{"crowd.count": 2.5})


def test_replace_validates_and_copies() -> None:
    p = params.PAPER.replace(**{"attraction.I1": 0.3})
    assert p.attraction.I1 == 0.3 and params.PAPER.attraction.I1 == 0.15
    assert p.neighbours is params.PAPER.neighbours  # untouched groups are shared
    with pytest.raises(ValueError, match=r"^ControllerParams\.neighbours\.P: expected"):
        params.PAPER.replace(**{"neighbours.P": -1.0})
    with pytest.raises(dataclasses.FrozenInstanceError):
        params.PAPER.attraction.I1 = 1.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        params.PAPER.dt = 1.0  # type: ignore[misc]


# ================================================================ groups and key paths


def test_replace_takes_dotted_paths_group_mappings_and_group_instances() -> None:
    p = params.DEFAULT
    dotted = p.replace(**{"reciprocal.horizon": 3.0, "conflict.tau": 0.0}, dt=0.04)
    nested = p.replace(reciprocal={"horizon": 3.0}, conflict={"tau": 0.0}, dt=0.04)
    whole = p.replace(
        reciprocal=params.Reciprocal(horizon=3.0), conflict=p.conflict.replace(tau=0.0), dt=0.04
    )
    assert dotted == nested == whole
    assert (dotted.reciprocal.horizon, dotted.conflict.tau, dotted.dt) == (3.0, 0.0, 0.04)
    assert dotted.conflict.kp == p.conflict.kp  # the rest of the group is kept
    assert dotted.get("reciprocal.horizon") == 3.0 and dotted.get("dt") == 0.04


def test_replace_refuses_unknown_names_in_one_line() -> None:
    for key in ("attraction.nope", "nope", "nope.I1"):
        with pytest.raises(TypeError, match=r"^ControllerParams\.replace: unknown parameter") as e:
            params.PAPER.replace(**{key: 1.0})
        assert "\n" not in str(e.value)
    with pytest.raises(TypeError, match=r"attraction has I1, mu, vector_pd"):
        params.PAPER.replace(attraction={"nope": 1.0})
    with pytest.raises(TypeError, match=r"attraction: expected a mapping of its fields"):
        params.PAPER.replace(attraction=0.2)
    for path in ("nope", "attraction", "attraction.nope", "dt.x"):
        with pytest.raises(KeyError):
            params.PAPER.get(path)


@pytest.mark.parametrize(("old", "new"), sorted(params.MOVED.items()))
def test_an_old_flat_name_names_its_new_path(old: str, new: str) -> None:
    with pytest.raises(TypeError) as err:
        params.PAPER.replace(**{old: params.PAPER.get(new)})
    assert str(err.value) == f"ControllerParams.replace: {old} was moved to {new}"
    assert not hasattr(params.PAPER, old)


def test_moved_covers_every_parameter_once() -> None:
    paths = [r["name"] for r in params.describe(ControllerParams)]
    moved = list(params.MOVED.values())
    assert len(set(moved)) == len(moved)
    assert set(moved) <= set(paths)
    former = set(FORMER_CONSTANTS.values())
    assert set(paths) - set(moved) - former == {"dt"} | ADDED


ADDED = {
    "detours.capture",
    "detours.openings",
    "passing.on_way",
    "passing.margin",
    "safety.separation_depth",
    "safety.separation_rate",
} | {
    f"pin.{k}"
    for k in (
        "speed",
        "back",
        "turn",
        "turn_rate",
        "angle",
        "floor",
        "reach",
        "heading",
        "slack",
        "rest_slack",
    )  # fmt: skip
}
"""Parameters that came after the flat names were grouped (neither moved nor former
constants)."""


FORMER_CONSTANTS = {
    "control.settings.BODY_REACH": "safety.body_reach",
    "control.settings.CORNER_REACH": "safety.corner_reach",
    "control.settings.CROWD_REACH": "crowd.reach",
    "control.settings.CROWD_COUNT": "crowd.count",
    "control.settings.CROWD_TURN": "crowd.turn",
    "control.settings.PINNED_SPEED": "knot.pinned_speed",
    "control.settings.PINNED_TURN": "knot.pinned_turn",
    "control.settings.REASSIGN_GAIN": "exchange.min_gain",
    "control.settings.RECIPROCAL_NEIGHBOURS": "reciprocal.neighbours",
    "control.settings.RECIPROCAL_ASTRAY": "reciprocal.astray",
    "control.settings.RECIPROCAL_MARGIN": "reciprocal.margin",
    "numpy_ref.conflict.KNOT_TOUCH": "knot.touch",
    "rules.knot.KNOT_TOUCH": "knot.touch",
    "numpy_ref.safety.MAX_ROWS": "safety.max_rows",
    "numpy_ref.safety.MAX_SOFT": "reciprocal.max_rows",
    "numpy_ref.safety.SOFT_TURN_MAX": "reciprocal.turn_max",
    "rules.safety_filter.MAX_ROWS": "safety.max_rows",
    "rules.safety_filter.MAX_SOFT": "reciprocal.max_rows",
    "rules.safety_filter.SOFT_TURN_MAX": "reciprocal.turn_max",
}
"""The former hidden module constants (module.NAME, in formation_control or the tests'
numpy references; the numpy controller's, formerly in ``controller``, then
``control.settings``) and the parameters that replace them."""

FORMER_VALUES = {
    "safety.body_reach": 0.5,
    "safety.corner_reach": 0.30,
    "crowd.reach": 0.15,
    "crowd.count": 2,
    "crowd.turn": 0.30,
    "knot.pinned_speed": 0.01,
    "knot.pinned_turn": 0.05,
    "exchange.min_gain": 0.05,
    "reciprocal.neighbours": 10,
    "reciprocal.astray": 0.25,
    "reciprocal.margin": 0.02,
    "knot.touch": 0.06,
    "safety.max_rows": 32,
    "reciprocal.max_rows": 10,
    "reciprocal.turn_max": 1.0,
}


@pytest.mark.parametrize(("constant", "path"), sorted(FORMER_CONSTANTS.items()))
def test_every_former_constant_is_a_declared_parameter(constant: str, path: str) -> None:
    import importlib

    module, name = constant.rsplit(".", 1)
    if not module.startswith("numpy_ref"):
        module = f"formation_control.{module}"
    assert not hasattr(importlib.import_module(module), name), constant
    row = {r["name"]: r for r in params.describe(ControllerParams)}[path]
    assert row["unit"] and len(row["description"]) > 20
    assert any(row[k] is not None for k in ("ge", "gt", "le", "lt")), path
    # the same value in both presets as the constant had (behaviour unchanged)
    assert params.PAPER.get(path) == params.DEFAULT.get(path) == FORMER_VALUES[path]
    assert type(params.PAPER.get(path)) is type(FORMER_VALUES[path])


def test_the_obstacle_reserve_is_declared_once() -> None:
    d = params.DEFAULT
    assert d.safety.obstacle_reserve == 0.06
    # the default's detour clearance and relaxation margin follow it (relaxed slots
    # keep pin.slack beyond it: 0 unless the wall-pin escape is switched on)
    assert d.detours.clearance is None and d.relaxation.margin is None
    assert d.detour_clearance == 0.06 and d.pin.slack == 0.0
    assert d.replace(**{"pin.slack": 0.01}).relaxation_margin == 0.06 + 0.01
    assert d.relaxation_margin == 0.06
    moved = d.replace(**{"safety.obstacle_reserve": 0.08})
    assert moved.detour_clearance == 0.08
    assert moved.relaxation_margin == 0.08
    # a value of their own wins
    own = moved.replace(detours={"clearance": 0.03}, relaxation={"margin": 0.1})
    assert (own.detour_clearance, own.relaxation_margin) == (0.03, 0.1)
    # the paper preset keeps its own numbers (its detours and relaxation are off)
    assert (params.PAPER.detour_clearance, params.PAPER.relaxation_margin) == (0.03, 0.08)
    # no other declared default or preset value repeats the reserve under another name
    for row in params.describe(ControllerParams):
        if row["name"] not in ("safety.obstacle_reserve", "knot.touch"):
            assert d.get(row["name"]) != 0.06, row["name"]


# ================================================================================ presets


def test_preset_names() -> None:
    assert params.preset("default") is params.DEFAULT
    with pytest.raises(ValueError, match=r"unknown controller preset 'nope'") as err:
        params.preset("nope")
    for known in params.PRESETS:
        assert known in str(err.value)
    assert "default, paper" in str(err.value)


PATHS = [r["name"] for r in params.describe(ControllerParams)]


def test_default_changes_name_real_deviations() -> None:
    for path in params.DEFAULT_CHANGES:
        assert path in PATHS, path
        assert params.DEFAULT.get(path) != params.PAPER.get(path), path


def test_every_default_deviation_is_documented() -> None:
    changed = {p for p in PATHS if params.DEFAULT.get(p) != params.PAPER.get(p)}
    assert changed - set(params.DEFAULT_CHANGES) == set()


def test_default_changes_quote_the_default_values() -> None:
    for path in ("attraction.mu", "obstacles.influence"):
        value = params.DEFAULT.get(path)
        assert params.DEFAULT_CHANGES[path].startswith(f"{value:.2f}"), path


# ================================================================================ describe


@pytest.mark.parametrize("cls", [c for c in CLASSES if c is not ControllerParams])
def test_describe_rows_have_unit_and_description(cls) -> None:
    rows = params.describe(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    assert [r["name"] for r in rows] == names
    for row, f in zip(rows, dataclasses.fields(cls), strict=True):
        assert row["default"] == f.default
        assert isinstance(row["unit"], str)
        assert isinstance(row["description"], str) and len(row["description"]) > 5
        if "choices" in row:  # a string choice: no unit, its default one of the choices
            assert f.default in row["choices"] and not row["unit"], f.name
        elif not isinstance(f.default, bool):
            assert row["unit"], f"{f.name} has no unit"
        for key in ("ge", "gt", "le", "lt"):
            assert key in row
    # the instance defaults are what describe() reports
    inst = cls()
    for row in rows:
        assert getattr(inst, row["name"]) == row["default"]


def test_describe_controller_params_by_group_path() -> None:
    rows = params.describe(ControllerParams)
    assert rows[0]["name"] == "dt" and rows[0]["group"] == ""
    want = ["dt"] + [f"{g}.{f.name}" for g, cls in GROUPS.items() for f in dataclasses.fields(cls)]
    assert [r["name"] for r in rows] == want
    for row in rows[1:]:
        group, _, name = row["name"].partition(".")
        assert row["group"] == group
        f = next(f for f in dataclasses.fields(GROUPS[group]) if f.name == name)
        assert row["default"] == f.default == params.PAPER.get(row["name"])
    # the groups are the rules of the design, in this order
    assert list(GROUPS)[:5] == ["attraction", "neighbours", "obstacles", "dynamics", "conflict"]
    assert {"safety", "reciprocal", "relaxation", "detours", "estimator"} <= set(GROUPS)


def test_the_controller_reads_the_reserve_in_all_three_places(monkeypatch) -> None:
    """Changing safety.obstacle_reserve moves the safety rows' obstacle reserve, the detour
    clearance and the slot-relaxation margin of one controller step (the numpy reference
    controller, stage by stage; the compiled one below)."""
    import numpy as np

    import reference_controller as ctl
    from formation_control import geometry
    from formation_control.model.state import FleetState, SlotTargets

    seen: dict[str, float] = {}
    real = (ctl.safety.constraints, ctl.navigate.build_roadmap, ctl.relax_slots)

    def constraints(*args, **kw):
        seen["safety"] = args[15]  # the obstacle reserve, m
        return real[0](*args, **kw)

    def build_roadmap(obstacles, clearance, node_clearance):
        seen["detours"] = clearance - rb.half_diagonal
        return real[1](obstacles, clearance, node_clearance)

    def relax(xy, vel, heading, obstacles, grow, *rest, **kw):
        seen["relaxation"] = grow - rb.half_width
        return real[2](xy, vel, heading, obstacles, grow, *rest, **kw)

    monkeypatch.setattr(ctl.safety, "constraints", constraints)
    monkeypatch.setattr(ctl.navigate, "build_roadmap", build_roadmap)
    monkeypatch.setattr(ctl, "relax_slots", relax)
    rb = RobotParams()
    state = FleetState.at_rest(np.array([[0.0, 0.0]]), np.zeros(1))
    z = np.zeros((1, 2))
    slots = SlotTargets(np.array([[2.0, 0.0]]), z, z, np.zeros(1), np.zeros(1))
    wall = geometry.rectangle([1.0, 0.0], 0.1, 2.0, 0.0)
    for reserve in (0.06, 0.08):
        p = params.DEFAULT.replace(**{"safety.obstacle_reserve": reserve})
        fc = ctl.ReferenceController(p, rb, np.zeros((1, 2)))
        fc.step(state, slots, wall, fc.initial_memory(state), np.random.default_rng(0))
        assert seen == pytest.approx(
            {"safety": reserve, "detours": reserve, "relaxation": reserve}, abs=1e-12
        )


def test_the_compiled_controller_reads_the_reserve_in_all_three_places(monkeypatch) -> None:
    """The same for the compiled FleetController: its settings record carries the reserve
    to the safety rows and the slot relaxation, and its detour roadmap is built with it."""
    import numpy as np

    from formation_control import geometry
    from formation_control.control import fleet
    from formation_control.model.state import FleetState, SlotTargets

    seen: dict[str, float] = {}
    real = fleet.build_roadmap

    def build_roadmap(obstacles, clearance, node_clearance):
        seen["detours"] = clearance - rb.half_diagonal
        return real(obstacles, clearance, node_clearance)

    monkeypatch.setattr(fleet, "build_roadmap", build_roadmap)
    rb = RobotParams()
    state = FleetState.at_rest(np.array([[0.0, 0.0]]), np.zeros(1))
    z = np.zeros((1, 2))
    slots = SlotTargets(np.array([[2.0, 0.0]]), z, z, np.zeros(1), np.zeros(1))
    wall = geometry.rectangle([1.0, 0.0], 0.1, 2.0, 0.0)
    for reserve in (0.06, 0.08):
        p = params.DEFAULT.replace(**{"safety.obstacle_reserve": reserve})
        fc = fleet.FleetController(p, rb, np.zeros((1, 2)))
        fc.step(state, slots, wall, fc.initial_memory(state), np.random.default_rng(0))
        rec = fc._settings[0]
        seen["safety"], seen["relaxation"] = rec["governor_margin_obstacle"], rec["relax_margin"]
        assert seen == pytest.approx(
            {"safety": reserve, "detours": reserve, "relaxation": reserve}, abs=1e-12
        )
