"""The ``obstacles:`` list: static convex shapes (see :mod:`formation_control.geometry`).

::

    obstacles:
      - {type: circle, center: [3.0, 2.5], radius: 0.25}
      - {type: rectangle, center: [4.0, 0.0], length: 0.30, width: 0.40, angle_deg: 0}
      - {type: polygon, vertices: [[1, 1], [2, 1], [1.5, 2]]}
      - {type: wall, a: [0, 1], b: [5, 1], thickness: 0.05}
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, field_validator, model_validator

from formation_control import geometry
from formation_control.scenario.base import Point, Spec
from formation_control.scenario.fields import field
from formation_control.scenario.limits import MAX_COORD
from formation_control.scenario.registry import Registry

OBSTACLES = Registry("obstacle")


class ObstacleBase(Spec):
    """One obstacle; :meth:`shapes` gives it as a one-shape :class:`geometry.Shapes`."""

    type: str

    def shapes(self) -> geometry.Shapes:
        raise NotImplementedError


@OBSTACLES.register
class CircleObstacle(ObstacleBase):
    """A disc."""

    type: Literal["circle"]
    center: Point = Field(description="centre [x, y] [m]")
    radius: float = field(..., "m", "radius", gt=0, le=MAX_COORD)

    def shapes(self) -> geometry.Shapes:
        return geometry.circle(self.center, self.radius)


@OBSTACLES.register
class RectangleObstacle(ObstacleBase):
    """A rectangle, rotated by ``angle_deg`` about its centre."""

    type: Literal["rectangle"]
    center: Point = Field(description="centre [x, y] [m]")
    length: float = field(..., "m", "extent along its own x axis", gt=0, le=MAX_COORD)
    width: float = field(..., "m", "extent along its own y axis", gt=0, le=MAX_COORD)
    angle_deg: float = field(0.0, "deg", "rotation of its x axis from +x, counter-clockwise")

    def shapes(self) -> geometry.Shapes:
        return geometry.rectangle(
            self.center, self.length, self.width, math.radians(self.angle_deg)
        )


@OBSTACLES.register
class PolygonObstacle(ObstacleBase):
    """A convex polygon, corners in order (either direction)."""

    type: Literal["polygon"]
    vertices: list[Point] = Field(
        min_length=3, description="corners [x, y] in order, not repeating the first [m]"
    )

    @field_validator("vertices")
    @classmethod
    def _convex(cls, vertices: list[list[float]]) -> list[list[float]]:
        try:
            geometry.polygon(vertices)
        except ValueError as exc:
            raise ValueError(f"expected a convex polygon, got one that {_reason(exc)}") from None
        return vertices

    def shapes(self) -> geometry.Shapes:
        return geometry.polygon(self.vertices)


@OBSTACLES.register
class WallObstacle(ObstacleBase):
    """A straight wall from ``a`` to ``b`` with round ends."""

    type: Literal["wall"]
    a: Point = Field(description="one end [x, y] [m]")
    b: Point = Field(description="the other end [x, y] [m]")
    thickness: float = field(..., "m", "wall thickness", gt=0, le=MAX_COORD)

    @model_validator(mode="after")
    def _ends(self) -> WallObstacle:
        if math.dist(self.a, self.b) < 1e-9:
            raise ValueError(f"expected two distinct ends a and b, got both at {self.a}")
        return self

    def shapes(self) -> geometry.Shapes:
        return geometry.wall(self.a, self.b, self.thickness)


def _reason(exc: ValueError) -> str:
    """geometry.polygon's message as a clause: "polygon is not convex ..." -> "is not ..."."""
    text = str(exc)
    for prefix in ("polygon has ", "polygon is ", "polygon folds ", "polygon needs "):
        if text.startswith(prefix):
            return text[len("polygon ") :]
    return text
