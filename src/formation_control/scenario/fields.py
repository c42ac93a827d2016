"""Pydantic fields generated from the core parameter dataclasses.

The core declares every parameter once, with :func:`formation_control.model.param`
(default, unit, description, bounds).  :func:`param_fields` turns those declarations
into ``pydantic.Field`` definitions, so the scenario schema, its documentation and
its defaults follow the dataclasses and cannot drift from them::

    Field(default=..., description="<description> [<unit>]", ge=..., gt=..., le=..., lt=...)

The unit is also kept in ``json_schema_extra["unit"]`` for error messages.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Iterable
from typing import Any

from pydantic import Field
from pydantic.fields import FieldInfo

BOUNDS = ("ge", "gt", "le", "lt")


def describe(description: str, unit: str) -> str:
    """``"description [unit]"``, or just the description for unitless switches."""
    return f"{description} [{unit}]" if unit else description


def unit_of(info: FieldInfo | None) -> str:
    """The unit recorded on a generated field ("" when none)."""
    extra = info.json_schema_extra if info is not None else None
    if isinstance(extra, dict):
        unit = extra.get("unit", "")
        return unit if isinstance(unit, str) else ""
    return ""


def field(default: Any, unit: str, description: str, **bounds: float | None) -> Any:
    """A pydantic ``Field`` in the core's style: default, unit, description, bounds."""
    return Field(
        default=default,
        description=describe(description, unit),
        json_schema_extra={"unit": unit},
        ge=bounds.get("ge"),
        gt=bounds.get("gt"),
        le=bounds.get("le"),
        lt=bounds.get("lt"),
    )


def param_fields(
    cls: type,
    *,
    defaults_from: object | None = None,
    include: Iterable[str] | None = None,
    exclude: Iterable[str] = (),
    bounds: dict[str, dict[str, float | None]] | None = None,
    required: Iterable[str] = (),
) -> dict[str, tuple[Any, Any]]:
    """``{name: (type, Field(...))}`` for ``pydantic.create_model`` from a dataclass.

    Parameters
    ----------
    cls : a dataclass whose fields were declared with ``params.param`` (other fields,
        e.g. a ``name`` or ControllerParams' groups, are skipped).
    defaults_from : an instance whose values become the defaults (e.g. a controller
        preset); default: the dataclass defaults.
    include, exclude : which field names to take.
    bounds : per-field bound overrides, e.g. ``{"length": {"ge": None, "gt": 0.0}}``.
    required : fields that get no default (the file must give them).
    """
    hints = typing.get_type_hints(cls)
    wanted = set(include) if include is not None else None
    skip = set(exclude)
    needed = set(required)
    out: dict[str, tuple[Any, Any]] = {}
    for f in dataclasses.fields(cls):
        if not _declared(f) or f.name in skip or (wanted is not None and f.name not in wanted):
            continue
        meta = dict(f.metadata)
        limits = {k: meta.get(k) for k in BOUNDS}
        limits.update((bounds or {}).get(f.name, {}))
        default = getattr(defaults_from, f.name) if defaults_from is not None else f.default
        if f.name in needed:
            default = ...
        spec = field(default, meta.get("unit", ""), meta.get("description", ""), **limits)
        out[f.name] = (hints[f.name], spec)
    return out


def _declared(f: dataclasses.Field[Any]) -> bool:
    """Whether a dataclass field was declared with ``params.param`` (it has a unit)."""
    return "unit" in f.metadata


def values(model: object, cls: type) -> dict[str, Any]:
    """The values of ``cls``'s parameter fields held by a generated ``model``."""
    names = [f.name for f in dataclasses.fields(cls) if _declared(f)]
    return {n: getattr(model, n) for n in names if hasattr(model, n)}
