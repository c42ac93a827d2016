"""The ``controller:`` section: a preset and any ControllerParams value to override.

::

    controller: {type: default}                 # or paper
    controller: {type: default, safety: {obstacle_reserve: 0.06}, reciprocal: {horizon: 2.0}}
    controller: {type: paper, dt: 0.04, conflict: {tau: 0.03}}

The keys are the parameter groups of :class:`~formation_control.model.ControllerParams`
(``attraction``, ``neighbours``, ..., see ``formation params``), each a mapping of that
group's fields, plus the control period ``dt``. A former flat key (``mu:``) is an error
that names its new path (the loader's message, from :data:`formation_control.model.MOVED`).

One model per preset of :data:`formation_control.model.PRESETS`, generated from the
group dataclasses with that preset's values as the defaults (so ``formation schema``
shows what each preset uses).
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from formation_control.model import GROUPS, PRESETS, ControllerParams, preset, summary
from formation_control.scenario.base import Spec, generated
from formation_control.scenario.fields import param_fields, values
from formation_control.scenario.registry import Registry

CONTROLLERS = Registry("controller")


class ControllerBase(Spec):
    """A controller preset with overrides."""

    type: str

    def params(self) -> ControllerParams:
        """``preset(type).replace(dt=..., group={...}, ...)``, validated by the dataclasses."""
        changes: dict[str, Any] = values(self, ControllerParams)
        for name, cls in GROUPS.items():
            changes[name] = values(getattr(self, name), cls)
        return preset(self.type).replace(**changes)


class ControllerGroup(Spec):
    """One parameter group of a controller preset."""


def _group_model(title: str, name: str, values_from: ControllerParams) -> type[Spec]:
    cls = GROUPS[name]
    fields = param_fields(cls, defaults_from=getattr(values_from, name))
    return generated(title + cls.__name__, ControllerGroup, summary(cls), fields)


def _preset_model(name: str, values_from: ControllerParams) -> type[Spec]:
    title = name.capitalize() + "Controller"
    fields: dict[str, Any] = {"type": (Literal[name], ...)}
    fields.update(param_fields(ControllerParams, defaults_from=values_from))
    for group in GROUPS:
        model = _group_model(title, group, values_from)
        fields[group] = (model, Field(default=model(), description=summary(GROUPS[group])))
    return generated(
        title, ControllerBase, f"The {name!r} preset; any parameter may be changed.", fields
    )


for _name, _params in PRESETS.items():
    CONTROLLERS.register(_preset_model(_name, _params))


def controller_spec(name: str, **overrides: Any) -> ControllerBase:
    """The model of preset ``name`` with ``overrides`` (validated), e.g.
    ``controller_spec("paper", dt=0.04, conflict={"tau": 0.0})``."""
    model = CONTROLLERS[name].model_validate({"type": name, **overrides})
    assert isinstance(model, ControllerBase)
    return model
