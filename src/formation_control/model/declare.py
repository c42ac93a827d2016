"""Declaring parameters once: :func:`param` (default, unit, description, bounds),
:func:`check_bounds`, the limits every robot and rule shares, and the base of a
controller parameter group."""

from __future__ import annotations

import dataclasses
import math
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
    choices: tuple[str, ...] | None = None,
) -> Any:
    """Declare a parameter once: default, unit, description and bounds (or, for a
    string, its ``choices``)."""
    meta: dict[str, Any] = {"unit": unit, "description": description}
    meta.update(ge=ge, gt=gt, le=le, lt=lt)
    if choices is not None:
        meta["choices"] = choices
    return field(default=default, metadata=meta)


def check_bounds(obj: Any, name: str | None = None) -> None:
    """Check every declared field of ``obj``; messages start ``name.field:`` (default:
    the class name)."""
    name = name or type(obj).__name__
    for f in fields(obj):
        value = getattr(obj, f.name)
        meta = f.metadata
        if not meta or "unit" not in meta:
            continue
        choices = meta.get("choices")
        if choices is not None and value not in choices:
            raise ValueError(
                f"{name}.{f.name}: expected one of {', '.join(choices)}, got {value!r}"
            )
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
class Group:
    """Base of a controller parameter group: its path in ControllerParams is ``GROUP``."""

    GROUP: ClassVar[str] = ""

    def __post_init__(self) -> None:
        check_bounds(self, f"ControllerParams.{self.GROUP}")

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
