"""The fleet controller (the paper's "upper computer"): one compiled step for all robots.

``FleetController.step(measured_state, slots, obstacles, memory, rng)`` returns wheel
commands, the new memory and diagnostics. Memory is explicit
(:class:`~formation_control.control.memory.ControllerMemory`), so a run can be recorded,
replayed and tested; the same object drives simulated or networked robots. The work is
done by the two compiled stages of :mod:`formation_control.control.step`; this class
holds the fleet's fixed data (slot offsets, formations, settings), draws eq. 9's
disturbance from the caller's Generator between the stages and keeps the detour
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
from formation_control.control.memory import ControllerMemory, Diagnostics
from formation_control.control.settings import as_record, settings
from formation_control.model import ControllerParams, RobotParams
from formation_control.model.state import FleetState, SlotTargets, WheelCommand
from formation_control.rules.roadmap import Roadmap, build_roadmap

Array = NDArray[np.float64]
Index = NDArray[np.intp]

Road = tuple[Array, NDArray[np.int32], Array, Array, Array, float]
"""A roadmap as the step takes it: origin, tile index, tiles, nodes, dist, clearance."""

_NO_ROADMAP: Road = (
    np.zeros(2),
    np.zeros((1, 1), dtype=np.int32),
    np.full((1, 1, 1), np.inf),
    np.zeros((0, 2)),
    np.zeros((0, 0)),
    0.0,
)


def random_disturbance(n: int, tau: float, rng: np.random.Generator) -> Array:
    """Eq. 9: F^y_i = tau * g(i), g(i) uniform on the unit circle; (n, 2), N. One angle
    per robot is drawn whenever any robot draws, so the stream depends on n only."""
    ang = rng.uniform(0.0, 2.0 * np.pi, size=n)
    return tau * np.stack([np.cos(ang), np.sin(ang)], axis=1)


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
    """

    params: ControllerParams
    robot: RobotParams
    offsets: Array
    group: Index = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    _settings: np.ndarray = field(init=False, repr=False, compare=False)
    _group: Index = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = self.offsets.shape[0]
        grp = np.ascontiguousarray(self.group, dtype=np.intp)
        if grp.shape[0] == 0:
            grp = np.zeros(n, np.intp)
        if grp.shape != (n,):
            raise ValueError(f"group: expected shape ({n},), got {self.group.shape}")
        object.__setattr__(self, "_settings", as_record(settings(self.params, self.robot)))
        object.__setattr__(self, "_group", grp)
        object.__setattr__(self, "offsets", np.ascontiguousarray(self.offsets, dtype=np.float64))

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
        p, rb = self.params, self.robot
        if not (p.detours.enabled and len(obstacles)):
            return None
        if memory.roadmap is not None and memory.roadmap_of is obstacles:
            return memory.roadmap
        return build_roadmap(
            obstacles,
            rb.half_diagonal + p.detour_clearance,
            rb.half_diagonal + p.detours.node_clearance,
        )

    def step(
        self,
        state: FleetState,
        slots: SlotTargets,
        obstacles: geometry.Shapes,
        memory: ControllerMemory,
        rng: np.random.Generator,
    ) -> tuple[WheelCommand, ControllerMemory, Diagnostics]:
        """One control tick for the whole fleet (:mod:`formation_control.control.step`)."""
        from formation_control.control import step as kernel

        s, p, n = self._settings, self.params, state.n
        rm = self._roadmap(obstacles, memory)
        road: Road = _NO_ROADMAP if rm is None or len(rm.nodes) == 0 else (
            rm.origin, rm.index, rm.tiles, rm.nodes, rm.dist, rm.clearance
        )  # fmt: skip
        assign_prev = np.arange(n) if memory.assign is None else memory.assign
        started = memory.est_xy is not None and memory.est_theta is not None
        est_xy = memory.est_xy if memory.est_xy is not None else state.xy
        est_th = memory.est_theta if memory.est_theta is not None else state.theta
        verts = np.ascontiguousarray(obstacles.vertices, dtype=np.float64)
        planned = kernel.plan(
            s,
            state.xy,
            state.theta,
            state.v,
            state.omega,
            slots.xy,
            slots.vel,
            slots.acc,
            slots.heading,
            verts,
            obstacles.radius,
            obstacles.centroid,
            *road,
            self.offsets,
            self._group,
            est_xy,
            est_th,
            started,
            assign_prev,
            memory.relax_side,
            memory.relax_offset,
            memory.side,
            memory.rep_prev,
            memory.history,
            memory.filled,
            memory.head,
            memory.hold,
            memory.disturbance,
        )
        (
            xy, theta, heading, vel, body, i, j, assign, slot_xy, relax_side, relax_offset,
            bi, bj, bclear, bnormal, bpi, bpj, oc, on, opa,
            f_att, f_nb, f_contact, f_obs, f_bar, f_vortex, f_fb, f_pass, fb_active, side,
            f_rep, base, stuck, hold, draw, disturbance,
        ) = planned  # fmt: skip
        if draw.any():  # eq. 9: fresh disturbances from the controller's stream
            fresh = random_disturbance(n, p.conflict.tau, rng)
            disturbance[draw] = fresh[draw]
            hold[draw] = p.conflict.hold
        backoff_prev = np.zeros(n) if memory.backoff is None else memory.backoff
        total, left, right, v, omega, governed, backoff = kernel.command(
            s,
            xy,
            theta,
            heading,
            vel,
            state.omega,
            body,
            i,
            j,
            slot_xy,
            self._group,
            bi,
            bj,
            bclear,
            bnormal,
            bpi,
            bpj,
            verts,
            obstacles.radius,
            oc,
            on,
            opa,
            base,
            disturbance,
            stuck,
            draw,
            memory.v,
            memory.omega,
            memory.left,
            memory.right,
            backoff_prev,
        )
        history = memory.history.copy()
        history[memory.head] = xy
        estimating = p.estimator.gain < 1.0
        new_memory = ControllerMemory(
            v=v,
            omega=omega,
            left=left,
            right=right,
            rep_prev=f_rep,
            history=history,
            filled=min(memory.filled + 1, history.shape[0]),
            head=(memory.head + 1) % history.shape[0],
            disturbance=disturbance,
            hold=hold,
            side=side,
            stuck=stuck,
            relax_side=relax_side,
            relax_offset=relax_offset,
            est_xy=xy if estimating else None,
            est_theta=theta if estimating else None,
            roadmap=rm,
            roadmap_of=obstacles if rm is not None else None,
            assign=assign if p.exchange.enabled else None,
            backoff=backoff if p.knot.speed != 0.0 else None,
        )
        diag = Diagnostics(
            attraction=f_att,
            neighbour=f_nb + f_contact + f_pass,
            obstacle=f_obs + f_bar + f_vortex,
            disturbance=disturbance,
            feedback=f_fb,
            total=total,
            deadlocked=stuck,
            new_deadlocks=stuck & ~memory.stuck,
            feedback_active=fb_active,
            governed=governed,
            slot_index=assign if p.exchange.enabled else None,
        )
        return WheelCommand(left, right, v, omega), new_memory, diag
