"""The ``robots:`` section: how many robots, their footprint and limits, where they start.

::

    robots:
      count: 3                       # or list: [{pose: [x, y, theta_deg]}, ...]
      footprint: {type: rectangle, length: 0.30, width: 0.30}   # or {type: circle, radius}
      wheel_base: 0.25               # any other RobotParams field (m, m/s, m/s^2)
      initial: {type: on_slots}      # | {type: explicit} | {type: random, seed, region}

Footprint and limit fields are generated from :class:`formation_control.model.RobotParams`.
"""

from __future__ import annotations

import builtins
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field, field_validator, model_validator

from formation_control import geometry
from formation_control.model import MIN_SIZE, RobotParams
from formation_control.scenario.base import Box, Pose, Spec, generated
from formation_control.scenario.fields import field, param_fields, values
from formation_control.scenario.limits import MAX_COORD, MAX_ROBOTS, MAX_TRIES
from formation_control.scenario.registry import Registry

Array = NDArray[np.float64]

FOOTPRINTS = Registry("footprint")
INITIAL_POSES = Registry("initial")

_POSITIVE = {"ge": MIN_SIZE, "gt": None}
_FOOTPRINT_FIELDS = ("length", "width", "radius")  # the rest are limits, set on robots:


# ----------------------------------------------------------------------------- footprints


class FootprintBase(Spec):
    """A robot's shape; :meth:`robot` combines it with the limits into RobotParams."""

    type: str

    def robot(self, **limits: float) -> RobotParams:
        raise NotImplementedError


class _Rectangle(FootprintBase):
    type: Literal["rectangle"]

    def robot(self, **limits: float) -> RobotParams:
        return RobotParams(**values(self, RobotParams), **limits)


class _Circle(FootprintBase):
    type: Literal["circle"]

    def robot(self, **limits: float) -> RobotParams:
        return RobotParams.circle(values(self, RobotParams)["radius"], **limits)


_RECT_FIELDS = param_fields(
    RobotParams, include=("length", "width"), bounds={"length": _POSITIVE, "width": _POSITIVE}
)
_CIRCLE_FIELDS = param_fields(
    RobotParams, include=("radius",), bounds={"radius": _POSITIVE}, required=("radius",)
)

if TYPE_CHECKING:
    RectangleFootprint = _Rectangle
    CircleFootprint = _Circle
else:
    RectangleFootprint = generated(
        "RectangleFootprint", _Rectangle, "A rectangle centred on the body centre.", _RECT_FIELDS
    )
    CircleFootprint = generated(
        "CircleFootprint", _Circle, "A disc centred on the body centre.", _CIRCLE_FIELDS
    )
FOOTPRINTS.register(RectangleFootprint)
FOOTPRINTS.register(CircleFootprint)


# ------------------------------------------------------------------------ initial poses


class PlacementError(ValueError):
    """Initial poses that cannot be made; ``path`` is the key path to blame."""

    def __init__(self, path: tuple[str | int, ...], message: str) -> None:
        super().__init__(message)
        self.path = path
        self.message = message


@dataclass(frozen=True)
class Placement:
    """What an initial-pose rule may use: the slots at t = 0 ((N, 2) m and (N,) rad,
    after assignment), the poses listed in the file (N entries, None where absent;
    x, y in m and theta in rad), the robot and the obstacles."""

    slot_xy: Array
    slot_theta: Array
    listed: tuple[tuple[float, float, float] | None, ...]
    robot: RobotParams
    obstacles: geometry.Shapes


class InitialBase(Spec):
    """Where the robots stand at t = 0 (at rest)."""

    type: str

    def poses(self, ctx: Placement) -> tuple[Array, Array]:
        """(N, 2) positions in m and (N,) headings in rad."""
        raise NotImplementedError

    @property
    def uses_slots(self) -> bool:
        """True when the start poses follow the formation (not given or drawn)."""
        return False


@INITIAL_POSES.register
class OnSlotsStart(InitialBase):
    """Every robot on its slot, facing the leader's initial heading."""

    type: Literal["on_slots"]

    def poses(self, ctx: Placement) -> tuple[Array, Array]:
        return ctx.slot_xy.copy(), ctx.slot_theta.copy()

    @property
    def uses_slots(self) -> bool:
        return True


@INITIAL_POSES.register
class ExplicitStart(InitialBase):
    """The poses given in ``robots.list`` (every robot needs one)."""

    type: Literal["explicit"]

    def poses(self, ctx: Placement) -> tuple[Array, Array]:
        if not ctx.listed:
            raise PlacementError(
                ("robots", "count"),
                "expected robots.list with a pose per robot (initial type explicit), got a count",
            )
        missing = [i for i, p in enumerate(ctx.listed) if p is None]
        if missing:
            raise PlacementError(
                ("robots", "list", missing[0]),
                "expected a pose [x, y, theta_deg] for every robot (initial type explicit), "
                f"got none for robot {missing[0]}",
            )
        arr = np.array([p for p in ctx.listed if p is not None], dtype=np.float64)
        return arr[:, :2].copy(), arr[:, 2].copy()


@INITIAL_POSES.register
class RandomStart(InitialBase):
    """Random poses, footprints inside ``region`` and apart from each other and from
    the obstacles by at least ``min_clearance``; reproducible from ``seed``."""

    type: Literal["random"]
    seed: int = Field(default=0, ge=0, description="seed of the placement (not of the run)")
    region: Box = Field(description="[xmin, ymin, xmax, ymax] the footprints stay inside [m]")
    min_clearance: float = field(
        0.05, "m", "gap kept between footprints and obstacles", ge=0, le=MAX_COORD
    )
    heading_deg: float | None = field(
        None, "deg", "common initial heading (null: a random heading per robot)"
    )
    tries: int = Field(
        default=2000, ge=1, le=MAX_TRIES, description="attempts per robot before giving up"
    )

    @field_validator("region")
    @classmethod
    def _ordered(cls, box: list[float]) -> list[float]:
        if not (box[0] < box[2] and box[1] < box[3]):
            raise ValueError(f"expected xmin < xmax and ymin < ymax, got {box}")
        return box

    def poses(self, ctx: Placement) -> tuple[Array, Array]:
        n = ctx.slot_xy.shape[0]
        rb = ctx.robot
        rng = np.random.default_rng(self.seed)
        r = rb.half_diagonal
        lo = np.array(self.region[:2]) + r
        hi = np.array(self.region[2:]) - r
        if np.any(lo > hi):
            raise PlacementError(
                ("robots", "initial", "region"),
                f"expected a region wider than a robot ({2 * r:.3f} m), got {self.region}",
            )
        xy = np.zeros((n, 2))
        theta = np.zeros(n)
        obs = ctx.obstacles
        box = obs.bounds()
        gap = self.min_clearance
        # Only footprints and obstacles within reach of a candidate's enclosing circle are
        # measured: anything farther is more than min_clearance away.
        reach = 2.0 * r + gap
        for i in range(n):
            for _ in range(self.tries):
                p = rng.uniform(lo, hi)
                th = (
                    math.radians(self.heading_deg)
                    if self.heading_deg is not None
                    else float(rng.uniform(-math.pi, math.pi))
                )
                body = geometry.rect_vertices(p[None], np.array([th]), rb.length, rb.width)
                ok = True
                near = np.flatnonzero(np.hypot(*(xy[:i] - p).T) <= reach)
                if len(near):
                    others = geometry.rect_vertices(xy[near], theta[near], rb.length, rb.width)
                    c = geometry.footprint_clearance_matrix(body, others, rb.radius, rb.radius)
                    ok = bool(np.all(c > gap))
                close = np.flatnonzero(
                    (p[0] >= box[:, 0] - r - gap)
                    & (p[0] <= box[:, 2] + r + gap)
                    & (p[1] >= box[:, 1] - r - gap)
                    & (p[1] <= box[:, 3] + r + gap)
                )
                if ok and len(close):
                    c = geometry.footprint_clearance_matrix(
                        body, obs.vertices[close], rb.radius, obs.radius[close]
                    )
                    ok = bool(np.all(c > gap))
                if ok:
                    xy[i], theta[i] = p, th
                    break
            else:
                raise PlacementError(
                    ("robots", "initial", "region"),
                    f"expected room for {n} robots {self.min_clearance:g} m apart, got no "
                    f"free place for robot {i} after {self.tries} tries",
                )
        return xy, theta


# -------------------------------------------------------------------------------- robots


class RobotItem(Spec):
    """One robot of ``robots.list``."""

    pose: Pose | None = Field(
        default=None,
        description="start pose [x m, y m, theta deg] (used with initial type explicit)",
    )


if TYPE_CHECKING:
    FootprintSpec = FootprintBase
    InitialSpec = InitialBase
else:
    FootprintSpec = FOOTPRINTS.union()
    InitialSpec = INITIAL_POSES.union()


class _Robots(Spec):
    count: int | None = Field(
        default=None, ge=1, le=MAX_ROBOTS, description="number of robots (or give list)"
    )
    list: builtins.list[RobotItem] | None = Field(
        default=None,
        min_length=1,
        max_length=MAX_ROBOTS,
        description="one entry per robot (or give count)",
    )
    footprint: FootprintSpec = Field(
        default_factory=lambda: RectangleFootprint(type="rectangle"),
        description="the robots' shape",
    )
    initial: InitialSpec | None = Field(
        default=None,
        description="start poses (default: explicit when the list gives poses, else on_slots)",
    )

    @model_validator(mode="after")
    def _count_or_list(self) -> _Robots:
        if (self.count is None) == (self.list is None):
            got = "both" if self.count is not None else "neither"
            raise ValueError(f"expected exactly one of 'count' or 'list', got {got}")
        return self

    @property
    def n(self) -> int:
        """Number of robots."""
        if self.list is not None:
            return len(self.list)
        return self.count or 0

    def initial_rule(self) -> InitialBase:
        """The initial-pose rule, with the default resolved."""
        if self.initial is not None:
            return self.initial
        if self.list is not None and any(r.pose is not None for r in self.list):
            return ExplicitStart(type="explicit")
        return OnSlotsStart(type="on_slots")

    def listed_poses(self) -> tuple[tuple[float, float, float] | None, ...]:
        """The listed poses with theta in radians (None where a robot has none)."""
        if self.list is None:
            return ()
        return tuple(
            None if r.pose is None else (r.pose[0], r.pose[1], math.radians(r.pose[2]))
            for r in self.list
        )

    def robot_params(self) -> RobotParams:
        """RobotParams of the footprint with the limit fields."""
        return self.footprint.robot(**values(self, RobotParams))


if TYPE_CHECKING:
    RobotsSpec = _Robots
else:
    RobotsSpec = generated(
        "Robots",
        _Robots,
        "The fleet: count or list, footprint, limits and start poses.",
        param_fields(RobotParams, exclude=_FOOTPRINT_FIELDS),
    )
