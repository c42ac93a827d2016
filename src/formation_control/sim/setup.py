"""What one simulation needs: robots, formation, leaders, obstacles, noise, timing."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from formation_control.formation.leader import LeaderSet, PolylineLeader, slot_targets
from formation_control.geometry import Shapes
from formation_control.model import RobotParams
from formation_control.model.state import FleetState, SlotTargets
from formation_control.sim.noise import NoiseModel
from formation_control.sim.sensors import GROUND_TRUTH, SensorSuite

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Setup:
    """A complete simulation set-up (built in code today, from scenario files later).

    offsets (N, 2) slot offsets in the leader frame; group (N,) leader index of each
    robot; steady_windows are (start, end) times in s over which the steady-state
    error is averaged; recovery_threshold is the error (m) under which a formation
    counts as restored after the obstacle; arrival_tolerance is the distance (m) from
    its slot within which a robot has arrived (:mod:`formation_control.sim.arrival`).
    """

    name: str
    description: str
    robot: RobotParams
    offsets: Array
    group: NDArray[np.intp]
    leaders: list[PolylineLeader]
    obstacles: Shapes
    initial: FleetState
    duration: float
    noise: NoiseModel
    steady_windows: tuple[tuple[float, float], ...] = ()
    recovery_threshold: float = 0.05
    passing_radius: float = 0.30
    arrival_tolerance: float = 0.05
    table_times: tuple[float, ...] = ()
    paper_table: dict[str, list[float]] = field(default_factory=dict)
    leader_robots: tuple[int, ...] = ()
    sensors: SensorSuite = GROUND_TRUTH

    @property
    def n(self) -> int:
        return int(self.offsets.shape[0])

    @cached_property
    def leader_set(self) -> LeaderSet:
        """All leaders as one :class:`LeaderSet` (sampled without a loop over leaders)."""
        return LeaderSet(self.leaders)

    def slots(self, t: float, state: FleetState | None = None) -> SlotTargets:
        """Slots at time t, (N, ...) arrays.

        With ``leader_robots`` (one robot index per leader, -1 for a purely virtual
        leader) the leading robot tracks its own slot on the virtual leader, and the rest
        of its formation rides on that robot's actual pose (from ``state``), at their
        offsets relative to the leading robot's offset: the formation follows a real robot.
        """
        base = slot_targets(self.leader_set, self.group, self.offsets, t)
        if not self.leader_robots or state is None:
            return base
        xy, vel, acc = base.xy.copy(), base.vel.copy(), base.acc.copy()
        heading, rate = base.heading.copy(), base.rate.copy()
        for g, lead in enumerate(self.leader_robots):
            if lead < 0:
                continue
            members = np.flatnonzero((self.group == g) & (np.arange(self.n) != lead))
            rel = self.offsets[members] - self.offsets[lead]
            th, w = float(state.theta[lead]), float(state.omega[lead])
            c, s_ = np.cos(th), np.sin(th)
            ro = np.stack([c * rel[:, 0] - s_ * rel[:, 1], s_ * rel[:, 0] + c * rel[:, 1]], 1)
            jro = np.stack([-ro[:, 1], ro[:, 0]], axis=1)
            xy[members] = state.xy[lead] + ro
            vel[members] = float(state.v[lead]) * np.array([c, s_]) + w * jro
            acc[members] = -(w**2) * ro
            heading[members] = th
            rate[members] = w
        return SlotTargets(xy=xy, vel=vel, acc=acc, heading=heading, rate=rate)
