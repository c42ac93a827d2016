"""The controller for a fleet, chosen by size: the fleet step (every rule) below a few dozen
robots or when the parameters need more than the paper's equations, the paper-only swarm
kernel above."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from formation_control.control.fleet import FleetController
from formation_control.model import ControllerParams, RobotParams
from formation_control.swarm.support import choose_backend

if TYPE_CHECKING:
    from formation_control.swarm.controller import SwarmController

Array = NDArray[np.float64]
Index = NDArray[np.intp]


def make_controller(
    params: ControllerParams,
    robot: RobotParams,
    offsets: Array,
    group: Index | None = None,
    backend: str = "auto",
) -> FleetController | SwarmController:
    """The controller for a fleet: ``"fleet"`` (FleetController), ``"swarm"``
    (SwarmController; ValueError if the parameters need a rule it lacks) or ``"auto"``:
    the swarm kernel for at least :data:`COMPILED_MIN_ROBOTS` robots when the parameters
    allow."""
    grp = np.zeros(0, np.intp) if group is None else group
    if choose_backend(params, offsets.shape[0], backend) == "swarm":
        from formation_control.swarm.controller import SwarmController

        return SwarmController(params, robot, offsets, grp)
    return FleetController(params, robot, offsets, grp)
