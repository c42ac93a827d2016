"""The ``formation:`` section: the slots in the leader's frame and who takes which.

::

    formation: {type: triangle, side: 0.40}           # any shape of formation.SHAPES
    formation: {type: line, spacing: 0.5, assignment: nearest}
    formation: {type: custom, offsets: [[0.2, 0.2], [0.2, -0.2], [-0.35, 0.0]]}
    formation: {type: trail, spacing: 0.6}            # robot k at k * 0.6 m back along the path
    formation: {type: wedge, follow: path}            # offsets along and across the path

One model per shape of :data:`formation_control.formation.SHAPES`, its fields taken
from the shape function's keyword arguments and their defaults (``n`` is the robot
count).  ``assignment: nearest`` gives robot i the slot that minimises the total
distance from the robots' start poses to their slots (Hungarian method).
``follow: path`` measures each offset (along, across) along the path the leader drove
(:mod:`formation_control.formation.path`) instead of in the leader's frame; ``trail``
does so unless ``follow: frame``.
"""

from __future__ import annotations

import inspect
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from formation_control import formation
from formation_control.scenario.base import Point, Spec, generated
from formation_control.scenario.fields import field
from formation_control.scenario.limits import MAX_COORD
from formation_control.scenario.registry import Registry

Array = NDArray[np.float64]

FORMATIONS = Registry("formation")

# Unit, description and bounds of the shape functions' keyword arguments.
SHAPE_PARAMS: dict[str, tuple[str, str, dict[str, float]]] = {
    "side": ("m", "edge length of the triangle", {"gt": 0.0, "le": MAX_COORD}),
    "spacing": ("m", "distance between neighbouring slots", {"gt": 0.0, "le": MAX_COORD}),
    "radius": ("m", "radius of the circle the slots lie on", {"gt": 0.0, "le": MAX_COORD}),
    "angle_deg": ("deg", "angle of each arm of the V from the axis", {"gt": 0.0, "le": 90.0}),
}


class FormationBase(Spec):
    """Slots in the leader's frame (x forward, y left, m) and their assignment."""

    type: str
    assignment: Literal["fixed", "nearest"] = Field(
        default="fixed",
        description="fixed: robot i takes slot i; nearest: slots assigned to minimise the "
        "total distance from the start poses (only with initial poses not on the slots)",
    )
    follow: Literal["frame", "path"] | None = Field(
        default=None,
        description="frame: offsets (x forward, y left) in the leader's frame, rigid; path: "
        "offset x measured along the path the leader drove (behind it: x < 0) and y across "
        "it, so the formation bends with the path; null: path for trail, frame otherwise",
    )

    def follows_path(self) -> bool:
        """Whether the offsets are measured along the leader's driven path."""
        if self.follow is None:
            return self.type in formation.ALONG_PATH
        return self.follow == "path"

    def slot_offsets(self, n: int) -> Array:
        """(K, 2) offsets for a fleet of n robots (K may differ from n: a consistency
        error reported by the checks)."""
        raise NotImplementedError


class _Shape(FormationBase):
    def slot_offsets(self, n: int) -> Array:
        fn = formation.SHAPES[self.type]
        kwargs = {k: getattr(self, k) for k in _keywords(fn)}
        if "n" in inspect.signature(fn).parameters:
            return fn(n, **kwargs)
        return fn(**kwargs)


def _keywords(fn: Any) -> list[str]:
    """The shape function's parameters other than ``n``."""
    return [p for p in inspect.signature(fn).parameters if p != "n"]


def _shape_model(name: str, fn: Any) -> type[Spec]:
    fields: dict[str, Any] = {"type": (Literal[name], ...)}
    for p in _keywords(fn):
        default = inspect.signature(fn).parameters[p].default
        unit, text, bounds = SHAPE_PARAMS.get(p, ("", f"{name} parameter {p}", {}))
        fields[p] = (float, field(float(default), unit, text, **bounds))
    doc = (inspect.getdoc(fn) or name).split("\n\n")[0].replace("\n", " ")
    title = "".join(part.capitalize() for part in name.split("_")) + "Formation"
    return generated(title, _Shape, doc, fields)


for _name, _fn in formation.SHAPES.items():
    FORMATIONS.register(_shape_model(_name, _fn))


@FORMATIONS.register
class CustomFormation(FormationBase):
    """Slots given one by one: offsets [x, y] in the leader's frame, m."""

    type: Literal["custom"]
    offsets: list[Point] = Field(
        min_length=1, description="one [x, y] per robot, leader frame (x forward, y left) [m]"
    )

    def slot_offsets(self, n: int) -> Array:
        return formation.custom(self.offsets)


def nearest_assignment(start_xy: Array, slot_xy: Array) -> NDArray[np.intp]:
    """Slot index of each robot minimising the summed start-to-slot distance.

    start_xy (N, 2) and slot_xy (N, 2) in m; returns (N,) a permutation.
    """
    cost = np.linalg.norm(start_xy[:, None, :] - slot_xy[None, :, :], axis=2)
    from scipy.optimize import linear_sum_assignment  # scipy.optimize loads slowly

    rows, cols = linear_sum_assignment(cost)
    out = np.empty(len(rows), dtype=np.intp)
    out[rows] = cols
    return out
