"""The fleet step: the compiled composition of :mod:`formation_control.laws` and
:mod:`formation_control.rules`, for one fleet or for batched scenes.

Importing this package does not load the compiled step (a process that needs only
:mod:`.heap` stays light); its names load it on first use."""

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from formation_control.control.fleet import FleetController
    from formation_control.control.memory import ControllerMemory, Diagnostics

__all__ = ["ControllerMemory", "Diagnostics", "FleetController"]

_HOME = {
    "FleetController": "formation_control.control.fleet",
    "ControllerMemory": "formation_control.control.memory",
    "Diagnostics": "formation_control.control.memory",
}


def __getattr__(name: str) -> Any:
    if name in _HOME:
        import importlib

        return getattr(importlib.import_module(_HOME[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
