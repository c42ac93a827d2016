"""The ``leader:`` section: the virtual leader the formation rides on.

::

    leader: {type: waypoints, waypoints: [[0, 0], [12, 0]], speed: 0.10}
    leader: {type: robot, robot: 0, waypoints: [[0, 0], [5, 0]], speed: 0.10}

``waypoints`` builds a :class:`formation_control.formation.leader.PolylineLeader`;
``robot`` makes robot ``robot`` (0-based index) track that path on its slot while the
others keep their offsets from that robot's actual pose (``Setup.leader_robots``), in
the frame of that robot's filtered path heading (``heading_filter:``,
:mod:`formation_control.formation.track`).
The defaults are :class:`~formation_control.formation.leader.PolylineLeader`'s.
"""

from __future__ import annotations

import inspect
import math
from typing import TYPE_CHECKING, Literal

from pydantic import Field, field_validator

from formation_control.formation.leader import PolylineLeader
from formation_control.formation.track import HeadingFilter
from formation_control.model import MIN_LIMIT
from formation_control.scenario.base import Point, Spec, generated
from formation_control.scenario.fields import field, param_fields, values
from formation_control.scenario.limits import MAX_ACCEL, MAX_COORD, MAX_SPEED, MAX_TIME
from formation_control.scenario.registry import Registry

LEADERS = Registry("leader")

_DEFAULTS = {
    k: p.default
    for k, p in inspect.signature(PolylineLeader.__init__).parameters.items()
    if p.default is not inspect.Parameter.empty
}


class LeaderBase(Spec):
    """A path with a trapezoidal speed profile and rounded corners."""

    type: str
    waypoints: list[Point] = Field(
        min_length=2, description="corners of the path, [x, y] each, at least two [m]"
    )
    speed: float = field(..., "m/s", "cruise speed", ge=MIN_LIMIT, le=MAX_SPEED)
    accel: float = field(
        _DEFAULTS["accel"],
        "m/s^2",
        "ramp acceleration from and to rest",
        ge=MIN_LIMIT,
        le=MAX_ACCEL,
    )
    turn_radius: float = field(
        _DEFAULTS["turn_radius"], "m", "radius of the arcs rounding the corners", ge=0, le=MAX_COORD
    )
    stop_at_end: bool = field(
        _DEFAULTS["stop_at_end"], "", "slow down to stop on the last waypoint"
    )
    start_time: float = field(
        _DEFAULTS["start_time"],
        "s",
        "the leader waits at the first waypoint until then",
        ge=0,
        le=MAX_TIME,
    )

    @field_validator("waypoints")
    @classmethod
    def _distinct(cls, pts: list[list[float]]) -> list[list[float]]:
        for k in range(len(pts) - 1):
            if math.dist(pts[k], pts[k + 1]) < 1e-9:
                raise ValueError(
                    f"expected distinct consecutive waypoints, got {k} and {k + 1} both at {pts[k]}"
                )
        return pts

    def polyline(self) -> PolylineLeader:
        """The core leader object."""
        return PolylineLeader(
            self.waypoints,
            speed=self.speed,
            accel=self.accel,
            turn_radius=self.turn_radius,
            start_time=self.start_time,
            stop_at_end=self.stop_at_end,
        )

    def leader_robots(self) -> tuple[int, ...]:
        """``Setup.leader_robots``: () for a virtual leader."""
        return ()

    def heading_filter_core(self) -> HeadingFilter:
        """The filter of a robot leader's path heading (the defaults for a virtual one)."""
        return HeadingFilter()


class _HeadingFilter(Spec):
    def core(self) -> HeadingFilter:
        return HeadingFilter(**values(self, HeadingFilter))


if TYPE_CHECKING:
    HeadingFilterSpec = _HeadingFilter
else:
    HeadingFilterSpec = generated(
        "HeadingFilterSpec",
        _HeadingFilter,
        "How the formation's frame follows a robot leader: its path heading, low-pass "
        "filtered over the distance driven and held at rest.",
        param_fields(HeadingFilter),
    )


@LEADERS.register
class WaypointLeader(LeaderBase):
    """A virtual leader along the waypoints; every robot tracks its slot."""

    type: Literal["waypoints"]


@LEADERS.register
class RobotLeader(LeaderBase):
    """Robot ``robot`` tracks its slot on the path; the others follow that robot."""

    type: Literal["robot"]
    robot: int = Field(ge=0, description="index of the leading robot (0-based)")
    heading_filter: HeadingFilterSpec = Field(
        default_factory=lambda: HeadingFilterSpec(),
        description="the formation's frame: the leading robot's filtered path heading",
    )

    def leader_robots(self) -> tuple[int, ...]:
        return (self.robot,)

    def heading_filter_core(self) -> HeadingFilter:
        return self.heading_filter.core()
