"""The fleet controller (the paper's "upper computer"): one compiled step for all robots.

``FleetController.step(measured_state, slots, obstacles, memory, rng)`` returns wheel
commands, the new memory and diagnostics. Memory is explicit
(:class:`~formation_control.control.memory.ControllerMemory`), so a run can be recorded,
replayed and tested; the same object drives simulated or networked robots. The work is
done in one compiled call a tick (:func:`formation_control.control.tick.control_tick`,
the two stages of :mod:`formation_control.control.step`); this class holds the fleet's
fixed data (slot offsets, formations, settings), passes the caller's Generator into the
compiled tick (eq. 9's angles are drawn there, when a robot draws) and keeps the detour
roadmap of the obstacle set it last saw.
For large fleets, :func:`formation_control.control.heap.keep_freed_memory` (a
process-wide malloc setting, made by the ``formation`` command and the benchmarks, not
by this class) lets a tick's arrays reuse the pages of the last tick's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from formation_control import geometry
from formation_control.control.memory import (
    ControllerMemory,
    Diagnostics,
    PairList,
    advance_history,
    packed,
)
from formation_control.control.pairs import LIST_FLEET
from formation_control.control.settings import as_record, settings
from formation_control.model import ControllerParams, RobotParams
from formation_control.model.state import FleetState, SlotTargets, WheelCommand
from formation_control.rules.roadmap import Roadmap, build_roadmap

Array = NDArray[np.float64]
Index = NDArray[np.intp]

Road = tuple[Array, NDArray[np.int64], Array, Array, Array, float]
"""A roadmap as the step takes it: origin, tile table, tiles, nodes, dist, clearance."""

_NO_ROADMAP: Road = (
    np.zeros(2),
    np.full((1, 3), -1, dtype=np.int64),  # a tile table with no tile
    np.full((1, 1, 1), np.inf),
    np.zeros((0, 2)),
    np.zeros((0, 0)),
    0.0,
)

_NO_LIST: PairList = (np.zeros((2, 0), np.intp), np.zeros((0, 2)))
"""The neighbour list of a fleet that keeps none (fewer than ``LIST_FLEET`` robots)."""
LIST_PAIRS = 20
"""Pairs a robot the neighbour list has room for at first (it grows when a tick needs
more)."""


def pair_list(memory: ControllerMemory, n: int) -> PairList:
    """The neighbour list a tick of n robots from ``memory`` keeps: none below
    ``LIST_FLEET`` robots, else memory's, grown to 1.25 times the pairs its last search
    found when they did not fit, or a new one."""
    if n < LIST_FLEET:
        return _NO_LIST
    pl = memory.pairs
    if pl is not None and pl[1].shape[0] == n + 1:
        buf, at = pl
        if buf[0, 0] >= 0 or buf[1, 0] <= buf.shape[1] - 1:
            return pl
        cap = int(1.25 * buf[1, 0]) + 1
    else:
        cap, at = LIST_PAIRS * n, np.zeros((n + 1, 2))
    buf = np.zeros((2, cap + 1), np.intp)
    buf[0, 0] = -1
    return buf, at


@dataclass(frozen=True)
class FleetController:
    """The multi-input feedback controller for N robots (compiled).

    Parameters
    ----------
    params : gains and switches (presets ``paper`` and ``default``).
    robot : footprint and limits of the robots.
    offsets : (N, 2) each robot's slot offset in its leader's frame, m (gives the
        per-pair rest lengths of the default controller).
    group : (N,) formation index of each robot (pairs across formations use L); empty:
        one formation.
    keeps : robots that keep their own slot (the leading robots of robot-led
        formations, whose pose carries the formation): slot exchange leaves them out.
    """

    params: ControllerParams
    robot: RobotParams
    offsets: Array
    group: Index = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    keeps: tuple[int, ...] = ()
    _settings: np.ndarray = field(init=False, repr=False, compare=False)
    _group: Index = field(init=False, repr=False, compare=False)
    _keeps: NDArray[np.bool_] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = self.offsets.shape[0]
        grp = np.ascontiguousarray(self.group, dtype=np.intp)
        if grp.shape[0] == 0:
            grp = np.zeros(n, np.intp)
        if grp.shape != (n,):
            raise ValueError(f"group: expected shape ({n},), got {self.group.shape}")
        object.__setattr__(self, "_settings", as_record(settings(self.params, self.robot)))
        object.__setattr__(self, "_group", grp)
        keeps = np.zeros(n, np.bool_)
        for r in self.keeps:
            if not 0 <= r < n:
                raise ValueError(f"keeps: expected robot indices in 0..{n - 1}, got {r}")
            keeps[r] = True
        object.__setattr__(self, "_keeps", keeps)
        object.__setattr__(self, "offsets", np.ascontiguousarray(self.offsets, dtype=np.float64))

    @property
    def settings_record(self) -> np.ndarray:
        """The step's settings record (:func:`~formation_control.control.settings.as_record`,
        shape (1,)), as the compiled loops take it."""
        return self._settings

    @property
    def group_index(self) -> Index:
        """(N,) formation index of each robot, as the compiled loops take it."""
        return self._group

    @property
    def keeps_mask(self) -> NDArray[np.bool_]:
        """(N,) bool, the robots slot exchange leaves out, as the compiled loops take it."""
        return self._keeps

    def initial_memory(self, state: FleetState) -> ControllerMemory:
        n = state.n
        w = self.params.window_steps
        return ControllerMemory(
            v=state.v.copy(),
            omega=state.omega.copy(),
            left=state.v - 0.5 * self.robot.wheel_base * state.omega,
            right=state.v + 0.5 * self.robot.wheel_base * state.omega,
            rep_prev=np.zeros((n, 2)),
            history=np.repeat(state.xy[None], w, axis=0),
            filled=0,
            head=0,
            disturbance=np.zeros((n, 2)),
            hold=np.zeros(n),
            side=np.zeros(n, dtype=np.int8),
            stuck=np.zeros(n, dtype=np.bool_),
            relax_side=np.zeros(n, dtype=np.int8),
            relax_offset=np.zeros((n, 2)),
        )

    def _roadmap(self, obstacles: geometry.Shapes, memory: ControllerMemory) -> Roadmap | None:
        """The detour roadmap of this obstacle set (built once per set; None when off)."""
        if memory.roadmap is not None and memory.roadmap_of is obstacles:
            return memory.roadmap
        return self.build_roadmap(obstacles)

    def build_roadmap(self, obstacles: geometry.Shapes) -> Roadmap | None:
        """The detour roadmap over ``obstacles`` (None when detours are off or there are
        no obstacles)."""
        p, rb = self.params, self.robot
        if not (p.detours.enabled and len(obstacles)):
            return None
        return build_roadmap(
            obstacles,
            rb.half_diagonal + p.detour_clearance,
            rb.half_diagonal + p.detours.node_clearance,
        )

    def road_tables(self, obstacles: geometry.Shapes) -> Road:
        """The roadmap tables the compiled step takes for ``obstacles`` (writable
        C arrays, the same types whether detours run or not)."""
        rm = self.build_roadmap(obstacles)
        if rm is None or len(rm.nodes) == 0:
            return tuple(np.array(x) for x in _NO_ROADMAP[:5]) + (0.0,)  # type: ignore[return-value]
        return (
            np.array(rm.origin, np.float64),
            np.array(rm.index, np.int64),
            np.array(rm.tiles, np.float64),
            np.array(rm.nodes, np.float64),
            np.array(rm.dist, np.float64),
            float(rm.clearance),
        )

    def step(
        self,
        state: FleetState,
        slots: SlotTargets,
        obstacles: geometry.Shapes,
        memory: ControllerMemory,
        rng: np.random.Generator,
    ) -> tuple[WheelCommand, ControllerMemory, Diagnostics]:
        """One control tick for the whole fleet (:func:`formation_control.control.tick.
        control_tick`); eq. 9's angles come from ``rng`` (N uniform draws on [0, 2 pi)
        whenever a robot draws)."""
        from formation_control.control import tick

        p, n = self.params, state.n
        rm = self._roadmap(obstacles, memory)
        road: Road = _NO_ROADMAP if rm is None or len(rm.nodes) == 0 else (
            rm.origin, rm.index, rm.tiles, rm.nodes, rm.dist, rm.clearance
        )  # fmt: skip
        m1, m2, mi8, mb, assign_prev = packed(memory)
        hist = memory.history
        out1, out2 = np.empty((8, n)), np.empty((9, n, 2))
        out_i8, out_b = np.empty((2, n), np.int8), np.empty((4, n), np.bool_)
        out_assign = np.empty(n, np.intp)
        args = (
            self._settings, state.xy, state.theta, state.v, state.omega,
            slots.xy, slots.vel, slots.acc, slots.heading,
            np.ascontiguousarray(obstacles.vertices, dtype=np.float64), obstacles.radius,
            obstacles.centroid, *road, self.offsets, self._group, self._keeps,
            m1, m2, mi8, mb, assign_prev, hist, memory.filled, memory.head,
            memory.est_xy is not None and memory.est_theta is not None,
        )  # fmt: skip
        outs = (out1, out2, out_i8, out_b, out_assign)
        pairs = pair_list(memory, n)
        tick.control_tick(*args, rng, pairs[0], pairs[1], *outs)
        out_hist, window = advance_history(memory, out2[3])
        estimating = p.estimator.gain < 1.0
        new_memory = ControllerMemory(
            v=out1[0],
            omega=out1[1],
            left=out1[2],
            right=out1[3],
            rep_prev=out2[0],
            history=out_hist,
            filled=min(memory.filled + 1, hist.shape[0]),
            head=0,
            disturbance=out2[1],
            hold=out1[4],
            side=out_i8[0],
            stuck=out_b[0],
            relax_side=out_i8[1],
            relax_offset=out2[2],
            est_xy=out2[3] if estimating else None,
            est_theta=out1[6] if estimating else None,
            roadmap=rm,
            roadmap_of=obstacles if rm is not None else None,
            assign=out_assign if p.exchange.enabled else None,
            backoff=out1[5] if p.knot.speed != 0.0 else None,
            escape=out1[7] if p.pin.speed != 0.0 else None,
            packed=(out1, out2, out_i8, out_b, out_assign),
            window=window,
            pairs=pairs if pairs is not _NO_LIST else None,
        )
        diag = Diagnostics(
            attraction=out2[4],
            neighbour=out2[5],
            obstacle=out2[6],
            disturbance=out2[1],
            feedback=out2[7],
            total=out2[8],
            deadlocked=out_b[0],
            new_deadlocks=out_b[1],
            feedback_active=out_b[2],
            governed=out_b[3],
            slot_index=out_assign if p.exchange.enabled else None,
        )
        return WheelCommand(out1[2], out1[3], out1[0], out1[1]), new_memory, diag
