"""Parameters: frozen dataclasses whose fields carry unit, description and constraint.

Every tunable is declared once with :func:`param`; the declaration holds the
default, the unit, a one-line description and the bounds. ``__post_init__``
checks the bounds, and :func:`describe` turns a class into documentation rows
(the same metadata will feed the scenario schema).

Two named presets exist for the controller:

``paper``
    The equations as printed in He & Lou with the published gains
    (P = 2.1 m, I1 = I2 = I3 = 0.15, mu = rho = sigma = 0.05, L = 0.40 m,
    20 Hz, 0.5 m/s, 1.5 m/s^2). Only eq. 6 is corrected (sin instead of cos).
``default``
    Our best version; every deviation from the paper is a documented field
    (see :data:`DEFAULT_CHANGES`).

Values the paper does not give (why these numbers)
---------------------------------------------------
* ``mass`` M = 0.025 kg is a *virtual* mass of the controller's eqs. 5-6, not
  the robot's weight. With the published I1 = 0.15 and mu = 0.05 the tracking
  loop is a spring-damper with natural frequency sqrt(I1/M) and damping ratio
  mu / (2 sqrt(I1 M)). M = 1 kg gives 0.39 rad/s and 0.065 (slow and barely
  damped); M = 0.025 gives 2.45 rad/s and 0.41, a usable loop with the paper's
  own gains.
* ``lever_arm`` l = 0.10 m is the paper's "distance between the centre of the
  driving wheels and the centre of mass" in eq. 6. The paper puts the centre of
  mass at the geometric centre, so the wheel axle sits l behind the body centre
  (``RobotParams.axle_offset``, the same 0.10 m). Positions, footprints and the
  tracking error all refer to the body centre, where the force acts.
* ``inertia`` I = M l^2 (derived): with it eqs. 5-6 move the point at distance
  l ahead of the axle exactly like a point mass M under the force, so the
  spring-damper analysis above holds for both directions.
* ``wheel_base`` D = 0.25 m for a 0.30 m wide robot; ``wheel_speed_max``
  0.6 m/s so that a robot at the 0.5 m/s body-speed limit can still steer.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any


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


def _check_bounds(obj: Any) -> None:
    name = type(obj).__name__
    for f in fields(obj):
        value = getattr(obj, f.name)
        meta = f.metadata
        if not meta or isinstance(value, bool) or not isinstance(value, int | float):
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


@dataclass(frozen=True)
class RobotParams:
    """Physical robot: footprint and the limits the lower computer enforces."""

    length: float = param(0.30, "m", "footprint length along the heading", ge=0)
    width: float = param(0.30, "m", "footprint width across the heading", ge=0)
    radius: float = param(
        0.0, "m", "footprint rounding: a circle robot has length = width = 0 and this radius", ge=0
    )
    wheel_base: float = param(0.25, "m", "distance D between the two wheels (eq. 8)", gt=0)
    axle_offset: float = param(
        0.10, "m", "the wheel axle's centre lies this far behind the body centre", ge=0
    )
    speed_max: float = param(0.5, "m/s", "body linear speed limit (paper: 0.5 m/s)", gt=0)
    accel_max: float = param(
        1.5, "m/s^2", "acceleration limit of each wheel (paper: 1.5 m/s^2)", gt=0
    )
    wheel_speed_max: float = param(0.6, "m/s", "speed limit of each wheel", gt=0)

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


@dataclass(frozen=True)
class ControllerParams:
    """Gains of eqs. 1-10 plus the switches that distinguish ``default`` from ``paper``."""

    # --- published values (paper section 4.1) ---
    I1: float = param(0.15, "N/m", "eq. 1 gain on the distance to the virtual robot", ge=0)
    I2: float = param(0.15, "N/m", "eq. 2 spring gain between neighbours", ge=0)
    I3: float = param(0.15, "N/m", "eq. 3 obstacle repulsion gain", ge=0)
    mu: float = param(0.05, "N s/m", "eq. 1 velocity weight", ge=0)
    rho: float = param(0.05, "N s/m", "eq. 2 relative-velocity weight", ge=0)
    sigma: float = param(0.05, "N s/m", "eq. 3 approach-velocity weight", ge=0)
    L: float = param(0.40, "m", "optimal distance between robots (eq. 2)", gt=0)
    P: float = param(2.1, "m", "neighbour threshold: j is a neighbour of i if d_ij < P", gt=0)
    dt: float = param(0.05, "s", "control period (paper: 20 Hz)", gt=0, le=1.0)
    # --- values the paper does not give (see module docstring) ---
    mass: float = param(0.025, "kg", "virtual mass M of eqs. 5-6", gt=0)
    lever_arm: float = param(
        0.10, "m", "lever arm l of eq. 6: body centre ahead of the axle centre", gt=0
    )
    influence: float = param(
        0.40, "m", "eq. 3 influence distance, measured from the robot's body", gt=0
    )
    tau: float = param(0.02, "N", "eq. 9 magnitude of the random disturbance", ge=0)
    kp: float = param(2.0, "1", "eq. 10 proportional factor of the repulsion feedback", ge=0)
    deadlock_window: float = param(2.0, "s", "eq. 9: window over which progress is measured", gt=0)
    deadlock_progress: float = param(
        0.05, "m", "eq. 9: a robot moving less than this over the window is stuck", ge=0
    )
    deadlock_force: float = param(0.003, "N", "eq. 9: a resultant below this is 'near zero'", ge=0)
    deadlock_away: float = param(
        0.10, "m", "eq. 9: only robots at least this far from their slot can be stuck", ge=0
    )
    disturbance_hold: float = param(1.0, "s", "eq. 9: how long one random draw is applied", gt=0)
    # --- the default controller's changes (all off in the paper preset) ---
    vector_pd: bool = param(
        False, "", "eq. 1 as a full 2-D PD (damp the whole velocity error, not its projection)"
    )
    accel_feedforward: bool = param(False, "", "add M * slot acceleration to eq. 1")
    exact_linearisation: bool = param(
        False, "", "eqs. 5-6 plus the centripetal terms of the body centre (exact dynamics)"
    )
    formation_rest_lengths: bool = param(
        False, "", "eq. 2 rest length of a pair = their slot distance, not one L for all"
    )
    neighbour_repulsive_only: bool = param(
        False, "", "eq. 2 acts only when closer than the rest length (slots keep the shape)"
    )
    contact_gain: float = param(
        0.0, "N m", "near-contact barrier k/c on body clearance c (0 = off)", ge=0
    )
    contact_distance: float = param(
        0.03, "m", "near-contact barrier acts below this body clearance", gt=0
    )
    vortex_gain: float = param(
        0.0, "1", "tangential escape force around obstacles, relative to repulsion (0 = off)", ge=0
    )
    navigate: bool = param(
        False, "", "aim along the shortest free path where the line to the slot is blocked"
    )
    navigate_clearance: float = param(
        0.03, "m", "detours keep the robot's half-diagonal plus this from obstacles", ge=0
    )
    navigate_node_clearance: float = param(
        0.09, "m", "detour corners lie the half-diagonal plus this outside obstacles", gt=0
    )
    crowd_speed: float = param(
        0.0, "m/s", "speed cap with two other formations' bodies within 0.15 m (0 = none)", ge=0
    )
    pass_gain: float = param(
        0.0, "1", "keep-right force between robots on a collision course, relative to eq. 1", ge=0
    )
    pass_distance: float = param(
        1.0, "m", "the keep-right rule acts between robot centres closer than this", gt=0
    )
    reassign_slots: bool = param(
        False, "", "members of a formation that swapped places exchange their slots"
    )
    backoff_speed: float = param(
        0.0,
        "m/s",
        "a robot pinned in a knot with robots of other formations backs straight off at"
        " this speed for backoff_hold (0 = off)",
        ge=0,
    )
    backoff_hold: float = param(2.0, "s", "how long one back-off out of a knot lasts", gt=0)
    reciprocal_horizon: float = param(
        0.0,
        "s",
        "ORCA half-planes between formations in the safety filter, this horizon (0 = off)",
        ge=0,
    )
    damping: float = param(0.0, "N s/m", "virtual friction on the body centre's velocity", ge=0)
    governor: bool = param(
        False, "", "velocity safety filter: every approach must be able to stop in time"
    )
    governor_margin: float = param(
        0.01, "m", "clearance the speed governor keeps in reserve from other robots", ge=0
    )
    governor_margin_obstacle: float = param(
        0.06, "m", "clearance the speed governor keeps in reserve from obstacles", ge=0
    )
    estimate_gain: float = param(
        1.0,
        "1",
        "pose estimate = odometry prediction + gain (measurement - prediction); 1 = raw",
        gt=0,
        le=1,
    )
    attraction_limit: float = param(
        0.0, "N", "saturate eq. 1's distance term at this force (0 = no limit)", ge=0
    )
    relax_slots: bool = param(
        False, "", "move slots that lie inside an obstacle sideways until the robot fits"
    )
    relax_margin: float = param(
        0.08, "m", "slot relaxation: clearance added to half the robot width", ge=0
    )
    relax_spacing: float = param(
        0.03, "m", "slot relaxation: relaxed slots stay a robot diagonal plus this apart", ge=0
    )
    relax_rate: float = param(
        0.12, "m/s", "slot relaxation: how fast a relaxed slot moves aside and back", gt=0
    )
    relax_lookahead: float = param(
        2.0, "s", "slot relaxation: also test where the slot will be this much later", ge=0
    )

    def __post_init__(self) -> None:
        _check_bounds(self)

    @property
    def inertia(self) -> float:
        """Moment of inertia I = M l^2 of eq. 6, kg m^2 (see module docstring)."""
        return self.mass * self.lever_arm**2

    @property
    def natural_frequency(self) -> float:
        """sqrt(I1/M) of the attraction loop, rad/s."""
        return math.sqrt(self.I1 / self.mass)

    @property
    def damping_ratio(self) -> float:
        """(mu + damping) / (2 sqrt(I1 M)) of the attraction loop."""
        return (self.mu + self.damping) / (2.0 * math.sqrt(self.I1 * self.mass))

    @property
    def window_steps(self) -> int:
        """Deadlock window in control ticks."""
        return max(1, round(self.deadlock_window / self.dt))

    def replace(self, **changes: Any) -> ControllerParams:
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)


PAPER = ControllerParams()

DEFAULT = ControllerParams(
    mu=0.08,
    influence=0.10,
    vector_pd=True,
    accel_feedforward=True,
    exact_linearisation=True,
    formation_rest_lengths=True,
    neighbour_repulsive_only=True,
    contact_gain=2e-4,
    contact_distance=0.03,
    vortex_gain=1.5,
    damping=0.0,
    governor=True,
    estimate_gain=0.1,
    pass_gain=1.0,
    pass_distance=2.5,
    backoff_speed=0.05,
    crowd_speed=0.08,
    reciprocal_horizon=2.0,
    reassign_slots=True,
    navigate=True,
    navigate_clearance=0.06,
    governor_margin=0.03,
    attraction_limit=0.03,
    relax_slots=True,
    relax_margin=0.06,
    relax_lookahead=5.0,
)

DEFAULT_CHANGES: dict[str, str] = {
    "mu": "0.08 instead of 0.05: damping ratio 0.65 instead of 0.41, less overshoot",
    "influence": "0.10 m instead of L = 0.40 m: the 0.40 m triangle must pass a 0.40 m"
    " obstacle, and with slot relaxation eq. 3 only guards the last centimetres",
    "vector_pd": "eq. 1 projects the velocity error on the line to the slot, so sideways drift"
    " is undamped; the default damps the full 2-D velocity error",
    "accel_feedforward": "the slot accelerates in turns; M*a feeds that forward",
    "exact_linearisation": "eqs. 5-6 drop the centripetal terms v*omega and l*omega^2 of the"
    " body centre; the default adds them back so it is an exact double integrator",
    "formation_rest_lengths": "one L for every neighbour fights any formation whose spacings"
    " are not L; the default uses each pair's slot distance",
    "neighbour_repulsive_only": "the slots already hold the shape; neighbour springs only push",
    "contact_gain": "a k/c barrier on body clearance keeps footprints apart near contact",
    "vortex_gain": "a tangential force around an obstacle blocking the slot breaks the"
    " potential-field local minimum (robot 3 behind the obstacle)",
    "attraction_limit": "eq. 1 grows without bound with the distance; saturating it at 0.03 N"
    " lets the obstacle and contact terms always win near a body",
    "relax_margin": "0.06 m beside the obstacle: a slot whose robot keeps that body clearance"
    " (the safety filter's obstacle reserve) is left in place, so a goal next to an obstacle"
    " stays reachable; the safety filter guards the last centimetres",
    "relax_lookahead": "5 s (0.5 m at 0.1 m/s): the robot starts moving aside early enough"
    " to steer round before it reaches the obstacle's face",
    "governor_margin": "3 cm reserve between robots: 3 sigma of the estimated relative position"
    " (2.3 mm per robot and axis after the estimator) plus the heading's 2 mm at a corner",
    "relax_slots": "a slot inside an obstacle drags its robot into it; the default moves that"
    " slot sideways (formation squeezes around the obstacle) and back once clear",
    "navigate": "behind a wall or inside a U the straight line to the slot is blocked and every"
    " local rule ends in a minimum; the robot follows the shortest free path instead",
    "navigate_clearance": "0.06 m over the half diagonal, the safety filter's obstacle"
    " reserve: a detour the filter lets the robot drive (at 0.03 m a line grazing a door's"
    " edge counted as free, and the robot stopped at the edge instead of entering the door)",
    "crowd_speed": "in a packed crowd a robot sliding fast along a neighbour meets a normal that"
    " turns faster than the filter's first-order rows; 0.08 m/s there keeps footprints apart",
    "pass_gain": "two robots meeting head-on (or a crowd at one point) push each other straight"
    " back, a symmetric deadlock; both stepping to their right (from 2.5 m, before a crowd has"
    " packed) breaks it one way",
    "reassign_slots": "two members pushed onto each other's slots (a crossing, an obstacle)"
    " each drive through the other into a symmetric deadlock; the robots are alike, so they"
    " exchange slots instead (the pairwise step of the least-squares assignment)",
    "reciprocal_horizon": "forces push a pair of robots of different formations straight"
    " apart, so a crowd crossing at one point packs into a ring nobody leaves; ORCA's"
    " half-planes (2 s horizon) in the safety filter share each avoidance and let it flow",
    "pass_distance": "2.5 m: a crowd crossing at one point starts circulating before it packs",
    "backoff_speed": "robots of different formations packed into a knot (antipodal) are each"
    " pinned: corners within the filter's reserve on both sides block turning, a neighbour"
    " blocks the way ahead, and they wait for 20 s or more; the lowest-numbered of each"
    " touching group backs straight off at 0.05 m/s for 2 s and opens it",
    "estimate_gain": "the platform's 10 mm position noise exceeds the safety filter's 2 cm"
    " margins at 3 sigma; blending odometry with the measurement (gain 0.1) leaves 23 % of it",
    "governor": "a velocity safety filter over footprint constraints (translation and"
    " rotation) keeps every approach slow enough to stop before contact",
}

PRESETS: dict[str, ControllerParams] = {"paper": PAPER, "default": DEFAULT}


def preset(name: str) -> ControllerParams:
    """The controller parameters of a named preset (``paper`` or ``default``)."""
    try:
        return PRESETS[name]
    except KeyError:
        known = ", ".join(sorted(PRESETS))
        raise ValueError(f"unknown controller preset {name!r}; expected one of: {known}") from None


def describe(cls: type) -> list[dict[str, Any]]:
    """Documentation rows (name, default, unit, description, bounds) of a parameter class."""
    rows = []
    for f in fields(cls):
        meta = dict(f.metadata)
        rows.append({"name": f.name, "default": f.default, **meta})
    return rows
