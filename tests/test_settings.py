"""control.settings: every declared controller parameter reaches the compiled step.

:func:`settings` is the one place the compiled step reads parameters. For each path of
:class:`ControllerParams`, changing its value changes exactly the StepSettings fields
listed here (and nothing else), so no parameter is silently ignored and no former module
constant stands in for one.
"""

from __future__ import annotations

from typing import Any

import pytest

from formation_control.control.settings import StepSettings, as_record, settings
from formation_control.model import DEFAULT, PAPER, ControllerParams, RobotParams, describe
from formation_control.rules import openings

FIELDS: dict[str, set[str]] = {
    "dt": {"dt", "window_steps"},
    "attraction.I1": {"I1"},
    "attraction.mu": {"mu"},
    "attraction.vector_pd": {"vector_pd"},
    "attraction.feedforward": {"accel_feedforward"},
    "attraction.limit": {"attraction_limit"},
    "neighbours.I2": {"I2"},
    "neighbours.rho": {"rho"},
    "neighbours.L": {"L"},
    "neighbours.P": {"P"},
    "neighbours.rest_lengths": {"formation_rest_lengths"},
    "neighbours.repulsive_only": {"neighbour_repulsive_only"},
    "obstacles.I3": {"I3"},
    "obstacles.sigma": {"sigma"},
    "obstacles.influence": {"influence"},
    "dynamics.mass": {"mass", "inertia"},
    "dynamics.lever_arm": {"lever_arm", "inertia"},
    "dynamics.exact_linearisation": {"exact_linearisation"},
    "dynamics.damping": {"damping"},
    "conflict.tau": {"tau"},
    "conflict.kp": {"kp"},
    "conflict.window": {"window_steps"},
    "conflict.progress": {"deadlock_progress"},
    "conflict.force": {"deadlock_force"},
    "conflict.away": {"deadlock_away"},
    "conflict.hold": {"disturbance_hold"},
    "contact.gain": {"contact_gain"},
    "contact.distance": {"contact_distance"},
    "escape.gain": {"vortex_gain"},
    "passing.gain": {"pass_gain"},
    "passing.distance": {"pass_distance"},
    "passing.on_way": {"pass_lane"},
    "passing.margin": {"pass_lane"},
    "exchange.enabled": {"reassign_slots"},
    "exchange.min_gain": {"reassign_gain"},
    "knot.speed": {"backoff_speed"},
    "knot.hold": {"backoff_hold"},
    "knot.touch": {"knot_touch"},
    "knot.pinned_speed": {"pinned_speed"},
    "knot.pinned_turn": {"pinned_turn"},
    "safety.enabled": {"governor"},
    "safety.robot_reserve": {"governor_margin"},
    # the default's relaxation margin is None: it follows the obstacle reserve
    "safety.obstacle_reserve": {"governor_margin_obstacle", "relax_margin"},
    "safety.body_reach": {"body_reach"},
    "safety.corner_reach": {"corner_reach"},
    "safety.max_rows": {"max_rows"},
    "safety.separation_depth": {"separation_depth"},
    "safety.separation_rate": {"separation_rate"},
    "crowd.speed": {"crowd_speed"},
    "crowd.reach": {"crowd_reach"},
    "crowd.count": {"crowd_count"},
    "crowd.turn": {"crowd_turn"},
    "reciprocal.horizon": {"reciprocal_horizon"},
    "reciprocal.neighbours": {"reciprocal_neighbours"},
    "reciprocal.astray": {"reciprocal_astray"},
    "reciprocal.margin": {"reciprocal_margin"},
    "reciprocal.max_rows": {"max_soft"},
    "reciprocal.turn_max": {"soft_turn_max"},
    "pin.speed": {"pin_speed"},
    "pin.back": {"pin_back"},
    "pin.turn": {"pin_turn"},
    "pin.turn_rate": {"pin_turn_rate"},
    "pin.angle": {"pin_angle"},
    "pin.floor": {"pin_floor"},
    "pin.reach": {"pin_reach"},
    "pin.heading": {"pin_heading"},
    "pin.slack": {"relax_margin"},  # relaxation.margin is None in DEFAULT: reserve + slack
    "pin.rest_slack": {"relax_rest_slack"},
    "relaxation.enabled": {"relax_slots"},
    "relaxation.margin": {"relax_margin"},
    "relaxation.spacing": {"relax_spacing"},
    "relaxation.rate": {"relax_rate"},
    "relaxation.lookahead": {"relax_lookahead"},
    "detours.enabled": {"navigate"},
    # the detour roadmap is built by FleetController (ControllerParams.detour_clearance)
    "detours.clearance": set(),
    "detours.node_clearance": set(),
    "detours.capture": {"detour_capture"},
    "detours.openings": {"openings"},
    "estimator.gain": {"estimate_gain"},
}
"""Parameter path -> the StepSettings fields it sets (starting from DEFAULT)."""


def _changed(value: Any) -> Any:
    if isinstance(value, str):  # a choice (detours.openings)
        return "squeeze" if value != "squeeze" else "auto"
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    if value is None:  # "follow the obstacle reserve": a value of its own
        return 0.07
    return value * 0.5 if value >= 1.0 else value * 1.5 + 0.01


def test_every_parameter_has_its_fields() -> None:
    paths = [r["name"] for r in describe(ControllerParams)]
    assert sorted(FIELDS) == sorted(paths)
    named = set().union(*FIELDS.values())
    assert named <= set(StepSettings._fields)


@pytest.mark.parametrize("path", sorted(FIELDS))
def test_a_parameter_reaches_exactly_its_fields(path: str) -> None:
    robot = RobotParams()
    base = settings(DEFAULT, robot)
    moved = settings(DEFAULT.replace(**{path: _changed(DEFAULT.get(path))}), robot)
    differ = {f for f in StepSettings._fields if getattr(base, f) != getattr(moved, f)}
    assert differ == FIELDS[path], path


@pytest.mark.parametrize("params", [PAPER, DEFAULT], ids=["paper", "default"])
def test_the_record_holds_the_declared_values(params: ControllerParams) -> None:
    rec = as_record(settings(params, RobotParams()))[0]
    for path, names in FIELDS.items():
        value = params.get(path)
        if path == "detours.openings":  # the compiled step reads the choice's code
            value = openings.CODES[value]
        derived = ("conflict.window", "pin.slack", "passing.on_way", "passing.margin")
        if len(names) == 1 and value is not None and path not in derived:
            (name,) = names
            assert rec[name] == value, path
    assert rec["window_steps"] == params.window_steps == 40
    hd = RobotParams().half_diagonal  # the keep-right lane: 2 (half diagonal + margin), or off
    lane = 2.0 * (hd + params.passing.margin) if params.passing.on_way else 0.0
    assert rec["pass_lane"] == lane == (0.0 if params is PAPER else 2.0 * (hd + 0.02))
    assert rec["relax_margin"] == params.relaxation_margin
    assert rec["knot_touch"] == params.knot.touch == 0.06
    assert (rec["max_rows"], rec["max_soft"], rec["soft_turn_max"]) == (32, 10, 1.0)
