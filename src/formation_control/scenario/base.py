"""Common ground of every scenario model: strict validation, no unknown keys."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, create_model

from formation_control.scenario.limits import MAX_COORD

STRICT = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


class Spec(BaseModel):
    """Base of every scenario model: unknown keys are errors, values are not coerced
    (``"3"`` is not a number, ``1`` is not ``true``), floats must be finite."""

    model_config = STRICT


Coordinate = Annotated[float, Field(ge=-MAX_COORD, le=MAX_COORD)]
"""A coordinate in metres (or an angle in degrees), at most ``MAX_COORD`` in size."""

Point = Annotated[list[Coordinate], Field(min_length=2, max_length=2)]
"""``[x, y]`` in metres."""

Pose = Annotated[list[Coordinate], Field(min_length=3, max_length=3)]
"""``[x, y, theta_deg]``: metres and degrees (counter-clockwise from +x)."""

Box = Annotated[list[Coordinate], Field(min_length=4, max_length=4)]
"""``[xmin, ymin, xmax, ymax]`` in metres."""


def generated(name: str, base: type[Spec], doc: str, fields: dict[str, Any]) -> type[Spec]:
    """``pydantic.create_model`` of a model ``name`` on ``base`` with extra ``fields``
    (``{name: (type, Field(...))}``, see :func:`.fields.param_fields`)."""
    model: type[Spec] = create_model(name, __base__=base, __doc__=doc, **fields)
    return model
