"""Large fleets: a compiled (numba) fused controller step, a cell list and a batched mode.

:class:`SwarmController` computes what :class:`formation_control.controller.FleetController`
computes (for the parameters it supports) in one compiled call; :func:`make_controller`
chooses between them by fleet size; :mod:`.batch` steps many independent scenarios at once.
"""

from formation_control.swarm.controller import (
    COMPILED_MIN_ROBOTS,
    SwarmController,
    check_supported,
    make_controller,
    unsupported,
)

__all__ = [
    "COMPILED_MIN_ROBOTS",
    "SwarmController",
    "check_supported",
    "make_controller",
    "unsupported",
]
