"""Large fleets: a compiled (numba) fused controller step, a cell list and a batched mode.

:class:`formation_control.swarm.controller.SwarmController` computes what
:class:`formation_control.control.fleet.FleetController` computes (for the parameters it
supports) in one compiled call; :func:`make_controller` chooses between them by fleet
size; :mod:`.batch` steps many independent scenarios at once. Importing this package does
not load numba; the compiled modules do.
"""

from formation_control.swarm.factory import make_controller
from formation_control.swarm.support import (
    COMPILED_MIN_ROBOTS,
    check_supported,
    choose_backend,
    unsupported,
)

__all__ = [
    "COMPILED_MIN_ROBOTS",
    "check_supported",
    "choose_backend",
    "make_controller",
    "unsupported",
]
