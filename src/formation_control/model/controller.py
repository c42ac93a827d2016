"""The controller's parameters, :class:`ControllerParams`: the control period and one
group per rule, read and changed by path; :data:`MOVED`, the former flat names."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from formation_control.model.declare import MIN_DT, Group, check_bounds, param
from formation_control.model.paper_groups import (
    Attraction,
    Conflict,
    Dynamics,
    Neighbours,
    Obstacles,
)
from formation_control.model.rule_groups import (
    GROUPS,
    Contact,
    Crowd,
    Detours,
    Escape,
    Estimator,
    Exchange,
    Knot,
    Passing,
    Reciprocal,
    Relaxation,
    Safety,
    WallPin,
)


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
    pin: WallPin = _group(WallPin)
    safety: Safety = _group(Safety)
    crowd: Crowd = _group(Crowd)
    reciprocal: Reciprocal = _group(Reciprocal)
    relaxation: Relaxation = _group(Relaxation)
    detours: Detours = _group(Detours)
    estimator: Estimator = _group(Estimator)

    def __post_init__(self) -> None:
        check_bounds(self)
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
        ``relaxation.margin``, or ``safety.obstacle_reserve`` plus ``pin.slack`` where
        that is None."""
        m = self.relaxation.margin
        return self.safety.obstacle_reserve + self.pin.slack if m is None else m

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
