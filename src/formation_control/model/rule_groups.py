"""Parameter groups of the default's rules: contact, escape, passing, exchange, knot,
pin, safety, crowd, reciprocal, relaxation, detours, estimator; and :data:`GROUPS`, every
group by name."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

from formation_control.model.declare import MAX_ROWS, Group, param
from formation_control.model.paper_groups import (
    Attraction,
    Conflict,
    Dynamics,
    Neighbours,
    Obstacles,
)


@dataclass(frozen=True)
class Contact(Group):
    """Near-contact barrier k/c on the body clearance c (default)."""

    GROUP: ClassVar[str] = "contact"

    gain: float = param(0.0, "N m", "near-contact barrier k/c on body clearance c (0 = off)", ge=0)
    distance: float = param(0.03, "m", "near-contact barrier acts below this body clearance", gt=0)


@dataclass(frozen=True)
class Escape(Group):
    """Tangential escape force round obstacles (default)."""

    GROUP: ClassVar[str] = "escape"

    gain: float = param(
        0.0, "1", "tangential escape force around obstacles, relative to repulsion (0 = off)", ge=0
    )


@dataclass(frozen=True)
class Passing(Group):
    """Keep-right rule between robots on a collision course (default)."""

    GROUP: ClassVar[str] = "passing"

    gain: float = param(
        0.0, "1", "keep-right force between robots on a collision course, relative to eq. 1", ge=0
    )
    distance: float = param(
        1.0, "m", "the keep-right rule acts between robot centres closer than this", gt=0
    )
    on_way: bool = param(
        False,
        "",
        "keep-right acts only against a robot on the way: its centre within 2 (half"
        " diagonal + passing.margin) of the straight line to the robot's target, ahead of"
        " the robot and at most that far past the target",
    )
    margin: float = param(
        0.02, "m", "added to the half diagonal for the lane of passing.on_way", ge=0
    )


@dataclass(frozen=True)
class Exchange(Group):
    """Slot exchange between members of a formation (default)."""

    GROUP: ClassVar[str] = "exchange"

    enabled: bool = param(
        False, "", "members of a formation that swapped places exchange their slots"
    )
    min_gain: float = param(
        0.05,
        "m^2",
        "two members exchange slots when that shortens their summed squared distances to"
        " their slots by more than this (hysteresis: members in formation lose 2 spacing^2)",
        ge=0,
    )


@dataclass(frozen=True)
class Knot(Group):
    """Knot back-off: a robot pinned among other formations' robots backs off (default)."""

    GROUP: ClassVar[str] = "knot"

    speed: float = param(
        0.0,
        "m/s",
        "a robot pinned in a knot with robots of other formations backs straight off at"
        " this speed for knot.hold (0 = off)",
        ge=0,
    )
    hold: float = param(2.0, "s", "how long one back-off out of a knot lasts", gt=0)
    touch: float = param(
        0.06, "m", "pinned robots whose bodies are closer than this form a knot", ge=0
    )
    pinned_speed: float = param(
        0.01,
        "m/s",
        "a stuck robot last commanded slower than this (and knot.pinned_turn) is pinned",
        ge=0,
    )
    pinned_turn: float = param(
        0.05,
        "rad/s",
        "a stuck robot last commanded to turn slower than this (and knot.pinned_speed) is pinned",
        ge=0,
    )


@dataclass(frozen=True)
class WallPin(Group):
    """Wall-pin escape: a robot pinned by an obstacle backs off the free way, turns and
    tries again (on in the ``default`` preset, ``speed: 0.05``; off in ``paper``)."""

    GROUP: ClassVar[str] = "pin"

    speed: float = param(
        0.0,
        "m/s",
        "a robot pinned by an obstacle within the filter's reserve (plus pin.reach) backs"
        " off along the free direction of its heading at this speed for pin.back (0 = off)",
        ge=0,
    )
    back: float = param(1.0, "s", "how long the back-off of one wall-pin escape lasts", gt=0)
    turn: float = param(
        1.5,
        "s",
        "how long a wall-pin escape then turns in place, nose away from the obstacle",
        ge=0,
    )
    turn_rate: float = param(0.3, "rad/s", "turn rate of a wall-pin escape's turn", ge=0)
    angle: float = param(
        0.1,
        "rad",
        "a wall-pin escape's turn stops once the heading points this far away from the"
        " obstacle's face",
        ge=0,
        le=1.5,
    )
    floor: float = param(
        0.02,
        "m",
        "while a robot escapes a wall pin, the safety filter keeps this much clearance in"
        " reserve from obstacles for it instead of safety.obstacle_reserve",
        ge=0,
    )
    reach: float = param(
        0.01,
        "m",
        "a robot is pinned by an obstacle closer than safety.obstacle_reserve plus this",
        ge=0,
    )
    heading: float = param(
        0.6,
        "rad",
        "a robot is pinned by an obstacle only when its nose points into the obstacle's"
        " face by at most this angle (a robot facing a wall is the detours' task)",
        ge=0,
        le=1.5708,
    )
    slack: float = param(
        0.0,
        "m",
        "relaxed slots keep safety.obstacle_reserve plus this from obstacles when"
        " relaxation.margin is null (room for a heading error; 0.005 m took the door"
        " family from 95 to 90 % on trials 0-49)",
        ge=0,
    )
    rest_slack: float = param(
        0.01,
        "m",
        "a relaxed slot at rest (its leader arrived) keeps this much more clearance from"
        " obstacles than a moving one: room to correct a heading error when parking"
        " beside a wall",
        ge=0,
    )


@dataclass(frozen=True)
class Safety(Group):
    """Velocity safety filter: every approach must be able to stop in time (default)."""

    GROUP: ClassVar[str] = "safety"

    enabled: bool = param(
        False, "", "velocity safety filter: every approach must be able to stop in time"
    )
    robot_reserve: float = param(
        0.01, "m", "clearance the speed governor keeps in reserve from other robots", ge=0
    )
    obstacle_reserve: float = param(
        0.06, "m", "clearance the speed governor keeps in reserve from obstacles", ge=0
    )
    body_reach: float = param(
        0.5,
        "m",
        "footprint clearances (contact barrier, safety filter) are computed for robot pairs"
        " whose bodies may be closer than this (the stopping distance at 0.5 m/s is 0.17 m)",
        ge=0,
    )
    corner_reach: float = param(
        0.30,
        "m",
        "corners closer than this to another body get a safety row of their own (a corner"
        " turning at the top rate sweeps 0.05 m a tick)",
        ge=0,
    )
    max_rows: int = param(
        32,
        "1",
        "safety rows a robot keeps (its tightest); more nearby is a pile-up",
        ge=1,
        le=MAX_ROWS,
    )
    separation_depth: float = param(
        0.0,
        "m",
        "two robots estimated closer than this get a soft row each asking them to move"
        " apart (0 = off)",
        ge=0,
    )
    separation_rate: float = param(
        2.0,
        "1/s",
        "separation rows ask for rate x (depth - clearance) m/s apart",
        gt=0,
    )


@dataclass(frozen=True)
class Crowd(Group):
    """The safety filter's speed caps for robots in a crowd of other formations (default)."""

    GROUP: ClassVar[str] = "crowd"

    speed: float = param(
        0.0,
        "m/s",
        "speed cap with crowd.count or more other formations' bodies within crowd.reach (0 = none)",
        ge=0,
    )
    reach: float = param(0.15, "m", "bodies closer than this count towards a crowd", ge=0)
    count: int = param(2, "1", "a robot with this many bodies that close is in a crowd", ge=1)
    # A robot spinning at 2-3.5 rad/s beside another swept a corner 1-13 mm into it in 2 of
    # 100 antipodal_32 trials with the knot back-off (the filter's rows follow the nearest
    # points to first order); at 0.15 m/s the two front robots of head_on_3 could not turn
    # out of each other's way in 3 of 50 trials.
    turn: float = param(
        0.30,
        "m/s",
        "corners' turning speed cap (|omega| (half diagonal + lever arm)) with one body of"
        " another formation within crowd.reach (0.96 rad/s, about reciprocal.turn_max)",
        gt=0,
    )


@dataclass(frozen=True)
class Reciprocal(Group):
    """ORCA half-planes between formations, soft rows of the safety filter (default)."""

    GROUP: ClassVar[str] = "reciprocal"

    horizon: float = param(
        0.0,
        "s",
        "ORCA half-planes between formations in the safety filter, this horizon (0 = off)",
        ge=0,
    )
    neighbours: int = param(
        10,
        "1",
        "robots of other formations (the nearest) whose ORCA rows a robot meets (RVO2's"
        " maxNeighbors)",
        ge=1,
        le=MAX_ROWS,
    )
    astray: float = param(
        0.25,
        "m",
        "a robot this far from its slot is out of formation, and its own formation's members"
        " are met by ORCA too",
        ge=0,
    )
    margin: float = param(0.02, "m", "added to the half diagonal for ORCA's disc", ge=0)
    max_rows: int = param(
        10, "1", "soft (ORCA) rows a robot keeps (its tightest)", ge=1, le=MAX_ROWS
    )
    # The body centre sits 0.10 m ahead of the axle, so a sideways ORCA velocity asks for
    # 10 rad/s per m/s; spinning that fast beside another body swings corners in faster than
    # the safety rows see (with discs 0.05 m over the half diagonal, 2 of 54 antipodal
    # trials collided by 2 cm without this cap, 0 of 20 with it).
    turn_max: float = param(
        1.0,
        "rad/s",
        "a command that meets the soft rows turns no faster than this (a sideways ORCA"
        " velocity would spin the robot and swing its corners into a neighbour)",
        gt=0,
    )


@dataclass(frozen=True)
class Relaxation(Group):
    """Slot relaxation: slots inside an obstacle move sideways until the robot fits (default)."""

    GROUP: ClassVar[str] = "relaxation"

    enabled: bool = param(
        False, "", "move slots that lie inside an obstacle sideways until the robot fits"
    )
    margin: float | None = param(
        0.08,
        "m",
        "slot relaxation: clearance added to half the robot width (null: the safety"
        " filter's safety.obstacle_reserve)",
        ge=0,
    )
    spacing: float = param(
        0.03, "m", "slot relaxation: relaxed slots stay a robot diagonal plus this apart", ge=0
    )
    rate: float = param(
        0.12, "m/s", "slot relaxation: how fast a relaxed slot moves aside and back", gt=0
    )
    lookahead: float = param(
        2.0, "s", "slot relaxation: also test where the slot will be this much later", ge=0
    )


@dataclass(frozen=True)
class Detours(Group):
    """Detours: aim along the shortest free path where the line to the slot is blocked
    (default)."""

    GROUP: ClassVar[str] = "detours"

    enabled: bool = param(
        False, "", "aim along the shortest free path where the line to the slot is blocked"
    )
    clearance: float | None = param(
        0.03,
        "m",
        "detours keep the robot's half-diagonal plus this from obstacles (null: the safety"
        " filter's safety.obstacle_reserve)",
        ge=0,
    )
    node_clearance: float = param(
        0.09, "m", "detour corners lie the half-diagonal plus this outside obstacles", gt=0
    )
    capture: float = param(
        0.05,
        "m",
        "a robot this close to the first node of its detour heads for the next node (near"
        " its node the way to it turns with every centimetre of motion)",
        ge=0,
    )
    # rules/openings.py: the choice, its codes and the ratio of the auto rule
    openings: Literal["auto", "squeeze", "detour"] = param(
        "auto",
        "",
        "where the formation meets an opening narrower than itself: squeeze (file through"
        " the opening, slots relaxed towards the leader's line), detour (round the"
        " obstacles' ends) or auto (squeeze when the detour is more than twice as long as"
        " the way through the opening, per robot)",
        choices=("auto", "squeeze", "detour"),
    )


@dataclass(frozen=True)
class Estimator(Group):
    """Pose estimator: odometry prediction blended with the measurement (default)."""

    GROUP: ClassVar[str] = "estimator"

    gain: float = param(
        1.0,
        "1",
        "pose estimate = odometry prediction + gain (measurement - prediction); 1 = raw",
        gt=0,
        le=1,
    )


GROUPS: dict[str, type[Group]] = {
    cls.GROUP: cls
    for cls in (
        Attraction,
        Neighbours,
        Obstacles,
        Dynamics,
        Conflict,
        Contact,
        Escape,
        Passing,
        Exchange,
        Knot,
        WallPin,
        Safety,
        Crowd,
        Reciprocal,
        Relaxation,
        Detours,
        Estimator,
    )
}
"""Group name -> class, in the order ControllerParams holds them."""
