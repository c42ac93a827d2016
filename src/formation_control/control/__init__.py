"""The fleet step: the compiled composition of :mod:`formation_control.laws` and
:mod:`formation_control.rules`, for one fleet or for batched scenes."""

from formation_control.control.fleet import FleetController
from formation_control.control.memory import ControllerMemory, Diagnostics

__all__ = ["ControllerMemory", "Diagnostics", "FleetController"]
