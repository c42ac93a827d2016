"""formation-control: the multi-input feedback formation controller of He & Lou.

>>> import formation_control as fc
>>> fc.run("entity", seed=0, duration=1.0).summary.collisions
0

The public names are listed in ``__all__`` (see :mod:`formation_control.api`);
everything else is internal.

Array convention (used everywhere, never squeezed): robots lie on the leading
axis; positions and vectors are ``(N, 2)`` in metres (or m/s, N) in the world
frame; headings ``(N,)`` in radians, counter-clockwise from +x.
"""

from typing import Any

from formation_control.model import ControllerParams, RobotParams, preset
from formation_control.model.state import FleetState, SlotTargets

__all__ = [
    "BatchResult",
    "Controller",
    "ControllerParams",
    "FleetState",
    "RobotParams",
    "RunResult",
    "ScenarioError",
    "Simulation",
    "SlotTargets",
    "Summary",
    "preset",
    "run",
    "run_batch",
]
__version__ = "0.1.0"

_API = {"BatchResult", "Controller", "RunResult", "ScenarioError", "Simulation", "Summary"}
_API |= {"run", "run_batch"}


def __getattr__(name: str) -> Any:
    # The running API (formation_control.api) loads the simulator and numba on first use,
    # so ``import formation_control`` stays light.
    if name in _API or name == "api":
        import importlib

        api = importlib.import_module("formation_control.api")
        return api if name == "api" else getattr(api, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
