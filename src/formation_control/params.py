"""Parameters: frozen dataclasses whose fields carry unit, description and constraint.

Every tunable is declared once with :func:`param`; the declaration holds the
default, the unit, a one-line description and the bounds. ``__post_init__``
checks the bounds, and :func:`describe` turns a class into documentation rows
(the same metadata feeds the scenario schema and ``formation params``).

Parameter groups
----------------
The controller's parameters are grouped by the rule that reads them; each group is a
frozen dataclass and :class:`ControllerParams` holds one of each (``params.attraction.I1``,
``params.safety.obstacle_reserve``). The control period ``dt`` is shared by every rule
and stays at the top level (``params.dt``).

==============  =====================================================================
``attraction``  eq. 1: I1, mu, vector_pd, feedforward, limit
``neighbours``  eq. 2: I2, rho, L, P, rest_lengths, repulsive_only
``obstacles``   eq. 3: I3, sigma, influence
``dynamics``    eqs. 5-8: mass, lever_arm, exact_linearisation, damping (+ ``inertia``)
``conflict``    eqs. 9-10: tau, kp, window, progress, force, away, hold
``contact``     near-contact barrier: gain, distance
``escape``      tangential escape round obstacles: gain
``passing``     keep-right rule: gain, distance
``exchange``    slot exchange within a formation: enabled, min_gain
``knot``        knot back-off: speed, hold, touch, pinned_speed, pinned_turn
``safety``      velocity safety filter: enabled, robot_reserve, obstacle_reserve,
                body_reach, corner_reach, max_rows
``crowd``       the safety filter's crowd caps: speed, reach, count, turn
``reciprocal``  ORCA rows between formations: horizon, neighbours, astray, margin,
                max_rows, turn_max
``relaxation``  slot relaxation round obstacles: enabled, margin, spacing, rate, lookahead
``detours``     shortest free paths round obstacles: enabled, clearance, node_clearance
``estimator``   pose estimator: gain
==============  =====================================================================

:data:`MOVED` maps every former flat field name (``mu``, ``governor_margin_obstacle``)
to its path; an old name is refused with a one-line error naming the new path, by
:meth:`ControllerParams.replace` and by the scenario loader.

Changing values: ``params.replace(**{"reciprocal.horizon": 3.0}, dt=0.04)`` takes
dotted paths (one field each) and top-level names; a group name may also take a
mapping of that group's fields, ``params.replace(conflict={"tau": 0.0, "kp": 0.0})``,
or a whole group instance. Every change is validated.

The safety filter's obstacle reserve (``safety.obstacle_reserve``, 0.06 m) is
declared once. The ``default`` preset's detour clearance (``detours.clearance``) and
slot-relaxation margin (``relaxation.margin``) are ``None``, "the obstacle reserve",
and read through :attr:`ControllerParams.detour_clearance` and
:attr:`ControllerParams.relaxation_margin`, so changing the reserve moves all three.

Two named presets exist for the controller:

``paper``
    The equations as printed in He & Lou with the published gains
    (P = 2.1 m, I1 = I2 = I3 = 0.15, mu = rho = sigma = 0.05, L = 0.40 m,
    20 Hz, 0.5 m/s, 1.5 m/s^2). Only eq. 6 is corrected (sin instead of cos).
``default``
    Our best version; every deviation from the paper is a documented field
    (see :data:`DEFAULT_CHANGES`, keyed by path).

Values the paper does not give (why these numbers)
---------------------------------------------------
* ``dynamics.mass`` M = 0.025 kg is a *virtual* mass of the controller's eqs. 5-6,
  not the robot's weight. With the published I1 = 0.15 and mu = 0.05 the tracking
  loop is a spring-damper with natural frequency sqrt(I1/M) and damping ratio
  mu / (2 sqrt(I1 M)). M = 1 kg gives 0.39 rad/s and 0.065 (slow and barely
  damped); M = 0.025 gives 2.45 rad/s and 0.41, a usable loop with the paper's
  own gains.
* ``dynamics.lever_arm`` l = 0.10 m is the paper's "distance between the centre of
  the driving wheels and the centre of mass" in eq. 6. The paper puts the centre of
  mass at the geometric centre, so the wheel axle sits l behind the body centre
  (``RobotParams.axle_offset``, the same 0.10 m). Positions, footprints and the
  tracking error all refer to the body centre, where the force acts.
* ``dynamics.inertia`` I = M l^2 (derived): with it eqs. 5-6 move the point at
  distance l ahead of the axle exactly like a point mass M under the force, so the
  spring-damper analysis above holds for both directions.
* ``wheel_base`` D = 0.25 m for a 0.30 m wide robot; ``wheel_speed_max``
  0.6 m/s so that a robot at the 0.5 m/s body-speed limit can still steer.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar, Self


def param(
    default: Any,
    unit: str,
    description: str,
    *,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
) -> Any:
    """Declare a parameter once: default, unit, description and bounds."""
    meta = {"unit": unit, "description": description, "ge": ge, "gt": gt, "le": le, "lt": lt}
    return field(default=default, metadata=meta)


def _check_bounds(obj: Any, name: str | None = None) -> None:
    """Check every declared field of ``obj``; messages start ``name.field:`` (default:
    the class name)."""
    name = name or type(obj).__name__
    for f in fields(obj):
        value = getattr(obj, f.name)
        meta = f.metadata
        if not meta or "unit" not in meta:
            continue
        if type(f.default) is int and type(value) is not int:
            raise ValueError(f"{name}.{f.name}: expected an integer, got {value!r}")
        if isinstance(value, bool) or not isinstance(value, int | float):
            continue
        if not math.isfinite(value):
            raise ValueError(f"{name}.{f.name}: expected a finite number, got {value!r}")
        for key, ok, word in (
            ("ge", lambda v, b: v >= b, ">="),
            ("gt", lambda v, b: v > b, ">"),
            ("le", lambda v, b: v <= b, "<="),
            ("lt", lambda v, b: v < b, "<"),
        ):
            bound = meta.get(key)
            if bound is not None and not ok(value, bound):
                unit = meta.get("unit", "")
                want = f"{word} {bound} {unit}".rstrip()
                raise ValueError(f"{name}.{f.name}: expected a value {want}, got {value!r}")


MAX_SIZE = 10.0
"""m: the largest footprint dimension, wheel base and axle offset."""
MAX_ROBOT_SPEED = 10.0
"""m/s: the largest body and wheel speed limits."""
MAX_ROBOT_ACCEL = 100.0
"""m/s^2: the largest acceleration limit."""
MIN_SIZE = 1e-3
"""m: the smallest wheel base (and footprint dimension, in a scenario file)."""
MIN_LIMIT = 1e-3
"""m/s and m/s^2: the smallest speed and acceleration limits."""
MIN_DT = 1e-4
"""s: the shortest control period (10 kHz)."""
MAX_ROWS = 256
"""The most safety rows, ORCA rows and ORCA neighbours per robot."""


@dataclass(frozen=True)
class RobotParams:
    """Physical robot: footprint and the limits the lower computer enforces."""

    length: float = param(0.30, "m", "footprint length along the heading", ge=0, le=MAX_SIZE)
    width: float = param(0.30, "m", "footprint width across the heading", ge=0, le=MAX_SIZE)
    radius: float = param(
        0.0,
        "m",
        "footprint rounding: a circle robot has length = width = 0 and this radius",
        ge=0,
        le=MAX_SIZE,
    )
    wheel_base: float = param(
        0.25, "m", "distance D between the two wheels (eq. 8)", ge=MIN_SIZE, le=MAX_SIZE
    )
    axle_offset: float = param(
        0.10, "m", "the wheel axle's centre lies this far behind the body centre", ge=0, le=MAX_SIZE
    )
    speed_max: float = param(
        0.5, "m/s", "body linear speed limit (paper: 0.5 m/s)", ge=MIN_LIMIT, le=MAX_ROBOT_SPEED
    )
    accel_max: float = param(
        1.5,
        "m/s^2",
        "acceleration limit of each wheel (paper: 1.5 m/s^2)",
        ge=MIN_LIMIT,
        le=MAX_ROBOT_ACCEL,
    )
    wheel_speed_max: float = param(
        0.6, "m/s", "speed limit of each wheel", ge=MIN_LIMIT, le=MAX_ROBOT_SPEED
    )

    def __post_init__(self) -> None:
        _check_bounds(self)
        if self.radius == 0 and (self.length == 0 or self.width == 0):
            raise ValueError("RobotParams: a footprint needs length and width > 0, or a radius > 0")

    @classmethod
    def circle(cls, radius: float, **kw: Any) -> RobotParams:
        """A round robot of the given radius, m."""
        return cls(length=0.0, width=0.0, radius=radius, **kw)

    @property
    def half_diagonal(self) -> float:
        """Radius of the circle enclosing the footprint, m."""
        return 0.5 * math.hypot(self.length, self.width) + self.radius

    @property
    def half_width(self) -> float:
        """Half the footprint's extent across the heading, m."""
        return 0.5 * self.width + self.radius

    @property
    def omega_max(self) -> float:
        """Turn rate with the wheels at +-wheel_speed_max, rad/s."""
        return 2.0 * self.wheel_speed_max / self.wheel_base


# ================================================================== controller groups


@dataclass(frozen=True)
class Group:
    """Base of a controller parameter group: its path in ControllerParams is ``GROUP``."""

    GROUP: ClassVar[str] = ""

    def __post_init__(self) -> None:
        _check_bounds(self, f"ControllerParams.{self.GROUP}")

    def replace(self, **changes: Any) -> Self:
        """A copy with some fields changed (validated); an unknown name raises a
        one-line TypeError naming the group's fields."""
        names = [f.name for f in fields(self)]
        for key in changes:
            if key not in names:
                raise TypeError(
                    f"ControllerParams.replace: unknown parameter {self.GROUP}.{key}; "
                    f"{self.GROUP} has {', '.join(names)}"
                )
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class Attraction(Group):
    """Eq. 1: each robot's pull towards its slot (the virtual robot)."""

    GROUP: ClassVar[str] = "attraction"

    I1: float = param(0.15, "N/m", "eq. 1 gain on the distance to the virtual robot", ge=0)
    mu: float = param(0.05, "N s/m", "eq. 1 velocity weight", ge=0)
    vector_pd: bool = param(
        False, "", "eq. 1 as a full 2-D PD (damp the whole velocity error, not its projection)"
    )
    feedforward: bool = param(False, "", "add M * slot acceleration to eq. 1")
    limit: float = param(
        0.0, "N", "saturate eq. 1's distance term at this force (0 = no limit)", ge=0
    )


@dataclass(frozen=True)
class Neighbours(Group):
    """Eq. 2: springs between neighbouring robots."""

    GROUP: ClassVar[str] = "neighbours"

    I2: float = param(0.15, "N/m", "eq. 2 spring gain between neighbours", ge=0)
    rho: float = param(0.05, "N s/m", "eq. 2 relative-velocity weight", ge=0)
    L: float = param(0.40, "m", "optimal distance between robots (eq. 2)", gt=0)
    P: float = param(2.1, "m", "neighbour threshold: j is a neighbour of i if d_ij < P", gt=0)
    rest_lengths: bool = param(
        False, "", "eq. 2 rest length of a pair = their slot distance, not one L for all"
    )
    repulsive_only: bool = param(
        False, "", "eq. 2 acts only when closer than the rest length (slots keep the shape)"
    )


@dataclass(frozen=True)
class Obstacles(Group):
    """Eq. 3: repulsion from obstacles."""

    GROUP: ClassVar[str] = "obstacles"

    I3: float = param(0.15, "N/m", "eq. 3 obstacle repulsion gain", ge=0)
    sigma: float = param(0.05, "N s/m", "eq. 3 approach-velocity weight", ge=0)
    influence: float = param(
        0.40, "m", "eq. 3 influence distance, measured from the robot's body", gt=0
    )


@dataclass(frozen=True)
class Dynamics(Group):
    """Eqs. 5-8: force to body velocities to wheel speeds."""

    GROUP: ClassVar[str] = "dynamics"

    mass: float = param(0.025, "kg", "virtual mass M of eqs. 5-6", gt=0)
    lever_arm: float = param(
        0.10, "m", "lever arm l of eq. 6: body centre ahead of the axle centre", gt=0
    )
    exact_linearisation: bool = param(
        False, "", "eqs. 5-6 plus the centripetal terms of the body centre (exact dynamics)"
    )
    damping: float = param(0.0, "N s/m", "virtual friction on the body centre's velocity", ge=0)

    @property
    def inertia(self) -> float:
        """Moment of inertia I = M l^2 of eq. 6, kg m^2 (see the module docstring)."""
        return self.mass * self.lever_arm**2


@dataclass(frozen=True)
class Conflict(Group):
    """Eqs. 9-10: deadlock disturbance and repulsion feedback."""

    GROUP: ClassVar[str] = "conflict"

    tau: float = param(0.02, "N", "eq. 9 magnitude of the random disturbance", ge=0)
    kp: float = param(2.0, "1", "eq. 10 proportional factor of the repulsion feedback", ge=0)
    window: float = param(2.0, "s", "eq. 9: window over which progress is measured", gt=0, le=600.0)
    progress: float = param(
        0.05, "m", "eq. 9: a robot moving less than this over the window is stuck", ge=0
    )
    force: float = param(0.003, "N", "eq. 9: a resultant below this is 'near zero'", ge=0)
    away: float = param(
        0.10, "m", "eq. 9: only robots at least this far from their slot can be stuck", ge=0
    )
    hold: float = param(1.0, "s", "eq. 9: how long one random draw is applied", gt=0)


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
        Safety,
        Crowd,
        Reciprocal,
        Relaxation,
        Detours,
        Estimator,
    )
}
"""Group name -> class, in the order ControllerParams holds them."""


def summary(cls: type) -> str:
    """The first paragraph of a class's docstring on one line (a group's description)."""
    return " ".join((cls.__doc__ or cls.__name__).strip().split("\n\n")[0].split())


def _group(cls: type[Group]) -> Any:
    return field(default_factory=cls, metadata={"group": cls, "description": summary(cls)})


@dataclass(frozen=True)
class ControllerParams:
    """The controller's parameters: the control period and one group per rule (see the
    module docstring); the dataclass defaults are the ``paper`` preset."""

    dt: float = param(0.05, "s", "control period (paper: 20 Hz)", ge=MIN_DT, le=1.0)
    attraction: Attraction = _group(Attraction)
    neighbours: Neighbours = _group(Neighbours)
    obstacles: Obstacles = _group(Obstacles)
    dynamics: Dynamics = _group(Dynamics)
    conflict: Conflict = _group(Conflict)
    contact: Contact = _group(Contact)
    escape: Escape = _group(Escape)
    passing: Passing = _group(Passing)
    exchange: Exchange = _group(Exchange)
    knot: Knot = _group(Knot)
    safety: Safety = _group(Safety)
    crowd: Crowd = _group(Crowd)
    reciprocal: Reciprocal = _group(Reciprocal)
    relaxation: Relaxation = _group(Relaxation)
    detours: Detours = _group(Detours)
    estimator: Estimator = _group(Estimator)

    def __post_init__(self) -> None:
        _check_bounds(self)
        for name, cls in GROUPS.items():
            value = getattr(self, name)
            if not isinstance(value, cls):
                raise TypeError(
                    f"ControllerParams.{name}: expected a {cls.__name__}, got {value!r}"
                )

    # ------------------------------------------------------------------ derived values
    @property
    def natural_frequency(self) -> float:
        """sqrt(I1/M) of the attraction loop, rad/s."""
        return math.sqrt(self.attraction.I1 / self.dynamics.mass)

    @property
    def damping_ratio(self) -> float:
        """(mu + damping) / (2 sqrt(I1 M)) of the attraction loop."""
        a, d = self.attraction, self.dynamics
        return (a.mu + d.damping) / (2.0 * math.sqrt(a.I1 * d.mass))

    @property
    def window_steps(self) -> int:
        """Deadlock window in control ticks."""
        return max(1, round(self.conflict.window / self.dt))

    @property
    def detour_clearance(self) -> float:
        """Clearance over the half diagonal that detours keep from obstacles, m:
        ``detours.clearance``, or ``safety.obstacle_reserve`` where that is None."""
        c = self.detours.clearance
        return self.safety.obstacle_reserve if c is None else c

    @property
    def relaxation_margin(self) -> float:
        """Clearance added to half the robot width by slot relaxation, m:
        ``relaxation.margin``, or ``safety.obstacle_reserve`` where that is None."""
        m = self.relaxation.margin
        return self.safety.obstacle_reserve if m is None else m

    # ------------------------------------------------------------------------ by path
    def get(self, path: str) -> Any:
        """The value at ``path`` (``"dt"``, ``"attraction.I1"``)."""
        head, _, rest = path.partition(".")
        if head not in _TOP or (bool(rest) != (head in GROUPS)):
            raise KeyError(_unknown(path))
        value = getattr(self, head)
        if rest:
            if rest not in {f.name for f in fields(value)}:
                raise KeyError(_unknown(path))
            value = getattr(value, rest)
        return value

    def replace(self, **changes: Any) -> ControllerParams:
        """A copy with some values changed (validated).

        Keys are top-level names (``dt``), dotted paths (``**{"reciprocal.horizon":
        3.0}``) or group names taking a mapping of that group's fields
        (``conflict={"tau": 0.0}``) or a group instance. A former flat name (``mu``)
        raises a one-line TypeError naming its path (:data:`MOVED`).
        """
        top: dict[str, Any] = {}
        nested: dict[str, dict[str, Any]] = {}
        for key, value in changes.items():
            head, dot, rest = key.partition(".")
            if key in MOVED:
                raise TypeError(f"ControllerParams.replace: {key} was moved to {MOVED[key]}")
            if head in GROUPS and dot:
                nested.setdefault(head, {})[rest] = value
            elif head in GROUPS and isinstance(value, Mapping):
                nested.setdefault(head, {}).update(value)
            elif head in GROUPS and isinstance(value, GROUPS[head]):
                top[head] = value
            elif head in GROUPS:
                raise TypeError(
                    f"ControllerParams.replace: {key}: expected a mapping of its fields or a "
                    f"{GROUPS[head].__name__}, got {value!r}"
                )
            elif key in _TOP:
                top[key] = value
            else:
                raise TypeError(f"ControllerParams.replace: {_unknown(key)}")
        for name, sub in nested.items():
            top[name] = top.get(name, getattr(self, name)).replace(**sub)
        return dataclasses.replace(self, **top)


_TOP = frozenset(f.name for f in fields(ControllerParams))


def _unknown(path: str) -> str:
    return (
        f"unknown parameter {path}; expected dt or a path group.field with group one of "
        f"{', '.join(GROUPS)}"
    )


MOVED: dict[str, str] = {
    "I1": "attraction.I1",
    "mu": "attraction.mu",
    "vector_pd": "attraction.vector_pd",
    "accel_feedforward": "attraction.feedforward",
    "attraction_limit": "attraction.limit",
    "I2": "neighbours.I2",
    "rho": "neighbours.rho",
    "L": "neighbours.L",
    "P": "neighbours.P",
    "formation_rest_lengths": "neighbours.rest_lengths",
    "neighbour_repulsive_only": "neighbours.repulsive_only",
    "I3": "obstacles.I3",
    "sigma": "obstacles.sigma",
    "influence": "obstacles.influence",
    "mass": "dynamics.mass",
    "lever_arm": "dynamics.lever_arm",
    "exact_linearisation": "dynamics.exact_linearisation",
    "damping": "dynamics.damping",
    "tau": "conflict.tau",
    "kp": "conflict.kp",
    "deadlock_window": "conflict.window",
    "deadlock_progress": "conflict.progress",
    "deadlock_force": "conflict.force",
    "deadlock_away": "conflict.away",
    "disturbance_hold": "conflict.hold",
    "contact_gain": "contact.gain",
    "contact_distance": "contact.distance",
    "vortex_gain": "escape.gain",
    "pass_gain": "passing.gain",
    "pass_distance": "passing.distance",
    "reassign_slots": "exchange.enabled",
    "backoff_speed": "knot.speed",
    "backoff_hold": "knot.hold",
    "governor": "safety.enabled",
    "governor_margin": "safety.robot_reserve",
    "governor_margin_obstacle": "safety.obstacle_reserve",
    "crowd_speed": "crowd.speed",
    "reciprocal_horizon": "reciprocal.horizon",
    "relax_slots": "relaxation.enabled",
    "relax_margin": "relaxation.margin",
    "relax_spacing": "relaxation.spacing",
    "relax_rate": "relaxation.rate",
    "relax_lookahead": "relaxation.lookahead",
    "navigate": "detours.enabled",
    "navigate_clearance": "detours.clearance",
    "navigate_node_clearance": "detours.node_clearance",
    "estimate_gain": "estimator.gain",
}
"""Former flat ControllerParams field -> its path in the groups."""


PAPER = ControllerParams()

DEFAULT = PAPER.replace(
    attraction={"mu": 0.08, "vector_pd": True, "feedforward": True, "limit": 0.03},
    neighbours={"rest_lengths": True, "repulsive_only": True},
    obstacles={"influence": 0.10},
    dynamics={"exact_linearisation": True},
    contact={"gain": 2e-4},
    escape={"gain": 1.5},
    passing={"gain": 1.0, "distance": 2.5},
    exchange={"enabled": True},
    knot={"speed": 0.05},
    safety={"enabled": True, "robot_reserve": 0.03},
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
    " 0.06 m) beside the obstacle: a slot whose robot keeps that body clearance is left in"
    " place, so a goal next to an obstacle stays reachable; the safety filter guards the last"
    " centimetres",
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
    "knot.speed": "robots of different formations packed into a knot (antipodal) are each"
    " pinned: corners within the filter's reserve on both sides block turning, a neighbour"
    " blocks the way ahead, and they wait for 20 s or more; the lowest-numbered of each"
    " touching group backs straight off at 0.05 m/s for 2 s and opens it",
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
