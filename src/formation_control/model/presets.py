"""The named presets ``paper`` and ``default``, why the default differs
(:data:`DEFAULT_CHANGES`), and :func:`describe`, the documentation rows of a
parameter class."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from formation_control.model.controller import ControllerParams

PAPER = ControllerParams()

DEFAULT = PAPER.replace(
    attraction={"mu": 0.08, "vector_pd": True, "feedforward": True, "limit": 0.03},
    neighbours={"rest_lengths": True, "repulsive_only": True},
    obstacles={"influence": 0.10},
    dynamics={"exact_linearisation": True},
    contact={"gain": 2e-4},
    escape={"gain": 1.5},
    passing={"gain": 1.0, "distance": 2.5, "on_way": True},
    exchange={"enabled": True},
    knot={"speed": 0.05},
    pin={"speed": 0.05},
    safety={"enabled": True, "robot_reserve": 0.03, "separation_depth": 0.02},
    crowd={"speed": 0.08},
    reciprocal={"horizon": 2.0},
    relaxation={"enabled": True, "margin": None, "lookahead": 5.0},
    detours={"enabled": True, "clearance": None},
    estimator={"gain": 0.1},
)

DEFAULT_CHANGES: dict[str, str] = {
    "attraction.mu": "0.08 instead of 0.05: damping ratio 0.65 instead of 0.41, less overshoot",
    "obstacles.influence": "0.10 m instead of L = 0.40 m: the 0.40 m triangle must pass a"
    " 0.40 m obstacle, and with slot relaxation eq. 3 only guards the last centimetres",
    "attraction.vector_pd": "eq. 1 projects the velocity error on the line to the slot, so"
    " sideways drift is undamped; the default damps the full 2-D velocity error",
    "attraction.feedforward": "the slot accelerates in turns; M*a feeds that forward",
    "dynamics.exact_linearisation": "eqs. 5-6 drop the centripetal terms v*omega and"
    " l*omega^2 of the body centre; the default adds them back so it is an exact double"
    " integrator",
    "neighbours.rest_lengths": "one L for every neighbour fights any formation whose spacings"
    " are not L; the default uses each pair's slot distance",
    "neighbours.repulsive_only": "the slots already hold the shape; neighbour springs only push",
    "contact.gain": "a k/c barrier on body clearance keeps footprints apart near contact",
    "escape.gain": "a tangential force around an obstacle blocking the slot breaks the"
    " potential-field local minimum (robot 3 behind the obstacle)",
    "attraction.limit": "eq. 1 grows without bound with the distance; saturating it at 0.03 N"
    " lets the obstacle and contact terms always win near a body",
    "relaxation.margin": "the safety filter's obstacle reserve (safety.obstacle_reserve,"
    " 0.06 m) plus pin.slack (0 m; 0.005 m cost door trials) beside the"
    " obstacle: a slot whose robot keeps that body clearance is left in place, so a goal"
    " next to an obstacle stays reachable; the safety filter guards the last centimetres",
    "relaxation.lookahead": "5 s (0.5 m at 0.1 m/s): the robot starts moving aside early"
    " enough to steer round before it reaches the obstacle's face",
    "safety.robot_reserve": "3 cm reserve between robots: 3 sigma of the estimated relative"
    " position (2.3 mm per robot and axis after the estimator) plus the heading's 2 mm at a"
    " corner",
    "relaxation.enabled": "a slot inside an obstacle drags its robot into it; the default"
    " moves that slot sideways (formation squeezes around the obstacle) and back once clear",
    "detours.enabled": "behind a wall or inside a U the straight line to the slot is blocked"
    " and every local rule ends in a minimum; the robot follows the shortest free path instead",
    "detours.clearance": "the safety filter's obstacle reserve (safety.obstacle_reserve,"
    " 0.06 m) over the half diagonal: a detour the filter lets the robot drive (at 0.03 m a"
    " line grazing a door's edge counted as free, and the robot stopped at the edge instead"
    " of entering the door)",
    "crowd.speed": "in a packed crowd a robot sliding fast along a neighbour meets a normal"
    " that turns faster than the filter's first-order rows; 0.08 m/s there keeps footprints"
    " apart",
    "passing.gain": "two robots meeting head-on (or a crowd at one point) push each other"
    " straight back, a symmetric deadlock; both stepping to their right (from 2.5 m, before a"
    " crowd has packed) breaks it one way",
    "exchange.enabled": "two members pushed onto each other's slots (a crossing, an obstacle)"
    " each drive through the other into a symmetric deadlock; the robots are alike, so they"
    " exchange slots instead (the pairwise step of the least-squares assignment)",
    "reciprocal.horizon": "forces push a pair of robots of different formations straight"
    " apart, so a crowd crossing at one point packs into a ring nobody leaves; ORCA's"
    " half-planes (2 s horizon) in the safety filter share each avoidance and let it flow",
    "passing.distance": "2.5 m: a crowd crossing at one point starts circulating before it packs",
    "passing.on_way": "against every robot within 2.5 m, robots of crossing streams 1-2.5 m"
    " to the side, on no collision course, added up to a sideways push as large as the"
    " attraction and drove robots off their lanes (crossing: 17 % of the formations did not"
    " arrive); only a robot on the way to the target is on a collision course",
    "knot.speed": "robots of different formations packed into a knot (antipodal) are each"
    " pinned: corners within the filter's reserve on both sides block turning, a neighbour"
    " blocks the way ahead, and they wait for 20 s or more; the lowest-numbered of each"
    " touching group backs straight off at 0.05 m/s for 2 s and opens it",
    "pin.speed": "a robot stopped beside a wall inside the filter's obstacle reserve, its"
    " nose turned a few degrees into it, may neither drive on nor turn (a line of 5"
    " entering a corridor narrower than itself); backing off 1 s at 0.05 m/s and turning"
    " the nose away frees it",
    "safety.separation_depth": "inside the reserve the filter's rows forbid approach but"
    " never ask for separation, so the estimate's few-millimetre error lets a robot turning"
    " in place beside a neighbour creep into it (antipodal_32 trial 26 with 1 mm more start"
    " jitter overlapped 1.5 mm); below 20 mm (4 sigma of the estimate's relative error, 13"
    " mm, and a margin) both robots are asked to move apart, as soft"
    " rows (as hard rows the asks of a robot wedged between two could not all be met, and"
    " the filter's fallback let one drive into its neighbour)",
    "estimator.gain": "the platform's 10 mm position noise exceeds the safety filter's 2 cm"
    " margins at 3 sigma; blending odometry with the measurement (gain 0.1) leaves 23 % of it",
    "safety.enabled": "a velocity safety filter over footprint constraints (translation and"
    " rotation) keeps every approach slow enough to stop before contact",
}
"""Path -> why the default preset changes it from the paper."""

PRESETS: dict[str, ControllerParams] = {"paper": PAPER, "default": DEFAULT}


def preset(name: str) -> ControllerParams:
    """The controller parameters of a named preset (``paper`` or ``default``)."""
    try:
        return PRESETS[name]
    except KeyError:
        known = ", ".join(sorted(PRESETS))
        raise ValueError(f"unknown controller preset {name!r}; expected one of: {known}") from None


def describe(cls: type) -> list[dict[str, Any]]:
    """Documentation rows (name, default, unit, description, bounds) of a parameter class.

    For :class:`ControllerParams` one row per parameter, named by its path (``dt``,
    ``attraction.I1``) with its ``group`` ("" at the top level); for any other class
    (a group, RobotParams) one row per field."""
    rows = []
    for f in fields(cls):
        meta = dict(f.metadata)
        group = meta.get("group")
        if isinstance(group, type):
            for row in describe(group):
                rows.append({**row, "name": f"{f.name}.{row['name']}", "group": f.name})
            continue
        row = {"name": f.name, "default": f.default, **meta}
        if cls is ControllerParams:
            row["group"] = ""
        rows.append(row)
    return rows
