"""Parameter groups of the paper's equations: eq. 1 (attraction), eq. 2 (neighbours),
eq. 3 (obstacles), eqs. 5-8 (dynamics) and eqs. 9-10 (conflict)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from formation_control.model.declare import Group, param


@dataclass(frozen=True)
class Attraction(Group):
    """Eq. 1: each robot's pull towards its slot (the virtual robot)."""

    GROUP: ClassVar[str] = "attraction"

    I1: float = param(0.15, "N/m", "eq. 1 gain on the distance to the virtual robot", ge=0)
    mu: float = param(0.05, "N s/m", "eq. 1 velocity weight", ge=0)
    vector_pd: bool = param(
        False, "", "eq. 1 as a full 2-D PD (damp the whole velocity error, not its projection)"
    )
    feedforward: bool = param(False, "", "add M * slot acceleration to eq. 1")
    limit: float = param(
        0.0, "N", "saturate eq. 1's distance term at this force (0 = no limit)", ge=0
    )


@dataclass(frozen=True)
class Neighbours(Group):
    """Eq. 2: springs between neighbouring robots."""

    GROUP: ClassVar[str] = "neighbours"

    I2: float = param(0.15, "N/m", "eq. 2 spring gain between neighbours", ge=0)
    rho: float = param(0.05, "N s/m", "eq. 2 relative-velocity weight", ge=0)
    L: float = param(0.40, "m", "optimal distance between robots (eq. 2)", gt=0)
    P: float = param(2.1, "m", "neighbour threshold: j is a neighbour of i if d_ij < P", gt=0)
    rest_lengths: bool = param(
        False, "", "eq. 2 rest length of a pair = their slot distance, not one L for all"
    )
    repulsive_only: bool = param(
        False, "", "eq. 2 acts only when closer than the rest length (slots keep the shape)"
    )


@dataclass(frozen=True)
class Obstacles(Group):
    """Eq. 3: repulsion from obstacles."""

    GROUP: ClassVar[str] = "obstacles"

    I3: float = param(0.15, "N/m", "eq. 3 obstacle repulsion gain", ge=0)
    sigma: float = param(0.05, "N s/m", "eq. 3 approach-velocity weight", ge=0)
    influence: float = param(
        0.40, "m", "eq. 3 influence distance, measured from the robot's body", gt=0
    )


@dataclass(frozen=True)
class Dynamics(Group):
    """Eqs. 5-8: force to body velocities to wheel speeds."""

    GROUP: ClassVar[str] = "dynamics"

    mass: float = param(0.025, "kg", "virtual mass M of eqs. 5-6", gt=0)
    lever_arm: float = param(
        0.10, "m", "lever arm l of eq. 6: body centre ahead of the axle centre", gt=0
    )
    exact_linearisation: bool = param(
        False, "", "eqs. 5-6 plus the centripetal terms of the body centre (exact dynamics)"
    )
    damping: float = param(0.0, "N s/m", "virtual friction on the body centre's velocity", ge=0)

    @property
    def inertia(self) -> float:
        """Moment of inertia I = M l^2 of eq. 6, kg m^2 (see the module docstring)."""
        return self.mass * self.lever_arm**2


@dataclass(frozen=True)
class Conflict(Group):
    """Eqs. 9-10: deadlock disturbance and repulsion feedback."""

    GROUP: ClassVar[str] = "conflict"

    tau: float = param(0.02, "N", "eq. 9 magnitude of the random disturbance", ge=0)
    kp: float = param(2.0, "1", "eq. 10 proportional factor of the repulsion feedback", ge=0)
    window: float = param(2.0, "s", "eq. 9: window over which progress is measured", gt=0, le=600.0)
    progress: float = param(
        0.05, "m", "eq. 9: a robot moving less than this over the window is stuck", ge=0
    )
    force: float = param(0.003, "N", "eq. 9: a resultant below this is 'near zero'", ge=0)
    away: float = param(
        0.10, "m", "eq. 9: only robots at least this far from their slot can be stuck", ge=0
    )
    hold: float = param(1.0, "s", "eq. 9: how long one random draw is applied", gt=0)
