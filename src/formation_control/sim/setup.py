"""What one simulation needs: robots, formation, leaders, obstacles, noise, timing."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from formation_control.formation.leader import LeaderSet, PolylineLeader, slot_targets
from formation_control.formation.track import HeadingFilter, LeaderTrack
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
    its slot within which a robot has arrived (:mod:`formation_control.sim.arrival`);
    follow (N,) bool: robots whose offset (along, across) is measured along their
    leader's driven path (None: none); heading_filters: one per leader, the filter of
    a robot leader's path heading (:mod:`formation_control.formation.track`; empty:
    the defaults).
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
    follow: NDArray[np.bool_] | None = None
    heading_filters: tuple[HeadingFilter, ...] = ()

    @property
    def n(self) -> int:
        return int(self.offsets.shape[0])

    @cached_property
    def leader_set(self) -> LeaderSet:
        """All leaders as one :class:`LeaderSet` (sampled without a loop over leaders)."""
        return LeaderSet(self.leaders)

    @cached_property
    def follow_mask(self) -> NDArray[np.bool_]:
        """(N,) bool: ``follow``, all False when None."""
        if self.follow is None:
            return np.zeros(self.n, np.bool_)
        return np.ascontiguousarray(self.follow, dtype=np.bool_)

    @property
    def keeps(self) -> tuple[int, ...]:
        """The robots that keep their own slot: the leading robots (``leader_robots``
        without the -1 of virtual leaders); ``FleetController.keeps``."""
        return tuple(r for r in self.leader_robots if r >= 0)

    def new_track(self) -> LeaderTrack | None:
        """A fresh :class:`LeaderTrack` of the robot leaders (None without any): what
        :meth:`slots` remembers from tick to tick."""
        if not self.leader_robots:
            return None
        g_n = len(self.leader_robots)
        filters = self.heading_filters or (HeadingFilter(),) * g_n
        depth = []
        for g, lead in enumerate(self.leader_robots):
            mine = (self.group == g) & self.follow_mask
            rel = self.offsets[mine, 0] - (self.offsets[lead, 0] if lead >= 0 else 0.0)
            depth.append(float(max(-rel.min(), 0.0)) if rel.size else 0.0)
        return LeaderTrack(
            self.leader_robots, filters, tuple(depth), self.initial.xy, self.initial.theta
        )

    def slots(
        self, t: float, state: FleetState | None = None, track: LeaderTrack | None = None
    ) -> SlotTargets:
        """Slots at time t, (N, ...) arrays.

        With ``leader_robots`` (one robot index per leader, -1 for a purely virtual
        leader) the leading robot tracks its own slot on the virtual leader, and the rest
        of its formation rides on that robot's actual pose (from ``state``), at their
        offsets relative to the leading robot's offset: the formation follows a real robot.
        With a ``track`` (:meth:`new_track`, fed here with ``state`` at t) the formation's
        frame is the leader's filtered path heading and slots that ``follow`` sit on its
        driven path; without one, the frame is the leader's heading in ``state`` (and
        ``follow`` is ignored for robot-led formations).
        """
        base = slot_targets(self.leader_set, self.group, self.offsets, t, self.follow_mask)
        if not self.leader_robots or state is None:
            return base
        if track is not None:
            return self._tracked(base, t, state, track)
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

    def _tracked(
        self, base: SlotTargets, t: float, state: FleetState, track: LeaderTrack
    ) -> SlotTargets:
        """:meth:`slots` of robot-led formations from the leader's filtered heading,
        filtered position and driven path (``track``, fed with ``state`` at t)."""
        track.observe(t, state.xy, state.theta, state.v)
        xy, vel, acc = base.xy.copy(), base.vel.copy(), base.acc.copy()
        heading, rate = base.heading.copy(), base.rate.copy()
        for g, lead in enumerate(self.leader_robots):  # one leader per formation
            if lead < 0:
                continue
            others = (self.group == g) & (np.arange(self.n) != lead)
            rel = self.offsets - self.offsets[lead]
            psi, w = float(track.heading[g]), float(track.rate[g])
            th, spd = float(state.theta[lead]), float(state.v[lead])
            rigid = np.flatnonzero(others & ~self.follow_mask)
            c, s_ = np.cos(psi), np.sin(psi)
            r = rel[rigid]
            ro = np.stack([c * r[:, 0] - s_ * r[:, 1], s_ * r[:, 0] + c * r[:, 1]], 1)
            xy[rigid] = track.position[g] + ro
            vel[rigid] = spd * np.array([np.cos(th), np.sin(th)]) + w * np.stack(
                [-ro[:, 1], ro[:, 0]], axis=1
            )
            acc[rigid] = -(w**2) * ro
            heading[rigid], rate[rigid] = psi, w
            along = np.flatnonzero(others & self.follow_mask)
            if along.size:
                p, v, tangent = track.path_slots(
                    g, track.position[g], rel[along, 0], rel[along, 1], spd
                )
                xy[along], vel[along], acc[along] = p, v, 0.0
                heading[along] = np.arctan2(tangent[:, 1], tangent[:, 0])
                rate[along] = 0.0
        return SlotTargets(xy=xy, vel=vel, acc=acc, heading=heading, rate=rate)
