"""``SwarmController``: the fleet controller as one compiled step, for large fleets.

Same ``initial_memory`` / ``step`` interface and memory as
:class:`formation_control.control.fleet.FleetController`, and the same results (to
floating-point round-off) for the parameters it supports: the ``paper`` preset and every
switch of the default that needs no robot footprint (attraction.vector_pd,
attraction.feedforward, attraction.limit, dynamics.exact_linearisation,
dynamics.damping, neighbours.rest_lengths, neighbours.repulsive_only, the gains). Eq. 3
(obstacles) is computed by the compiled laws (:mod:`formation_control.laws.obstacles`)
and passed into the kernel. The safety filter, slot relaxation, the tangential escape and
the contact barrier need footprints and are refused with a one-line error.

Memory semantics: the returned memory is a new :class:`ControllerMemory`, but its
deadlock window ``history`` is the same (W, N, 2) ring buffer as the input memory's,
updated in place (row ``head`` replaced by the measured positions) instead of copied.
An old memory must therefore not be stepped again; every other field is fresh.

``step_and_drive`` also steps the ideal plant in the same compiled call (for runs whose
measured pose is the true one). :func:`formation_control.swarm.make_controller` picks
this controller or the numpy one by fleet size.

The kernels are compiled on first use and cached on disk (numba ``cache=True``, in
``__pycache__`` next to the sources). numba checks only each function's own file: after
editing one module of this package by hand, delete ``swarm/__pycache__/*.nbi|*.nbc``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from formation_control import geometry
from formation_control.control.fleet import FleetController
from formation_control.control.memory import ControllerMemory, Diagnostics
from formation_control.laws.obstacles import obstacle_barrier, obstacle_force
from formation_control.model import ControllerParams, RobotParams
from formation_control.model.state import FleetState, SlotTargets, WheelCommand
from formation_control.rules.contacts import obstacle_clearance
from formation_control.swarm import kernel as K
from formation_control.swarm.cells import CELL_DIVISIONS
from formation_control.swarm.support import check_supported

Array = NDArray[np.float64]
Index = NDArray[np.intp]


def pack_params(params: ControllerParams, robot: RobotParams) -> tuple[Array, NDArray[np.int64]]:
    """The kernel's parameter vector (K.N_PRM,) and flag vector (K.N_FLAGS,)."""
    a, nb, d, c = params.attraction, params.neighbours, params.dynamics, params.conflict
    prm = np.zeros(K.N_PRM)
    prm[K.K_I1], prm[K.K_I2], prm[K.K_MU], prm[K.K_RHO] = a.I1, nb.I2, a.mu, nb.rho
    prm[K.K_L], prm[K.K_P], prm[K.K_DT], prm[K.K_MASS] = nb.L, nb.P, params.dt, d.mass
    prm[K.K_LEVER], prm[K.K_INERTIA], prm[K.K_TAU] = d.lever_arm, d.inertia, c.tau
    prm[K.K_KP], prm[K.K_AWAY] = c.kp, c.away
    prm[K.K_FORCE_EPS], prm[K.K_PROGRESS_EPS] = c.force, c.progress
    prm[K.K_HOLD], prm[K.K_DAMPING], prm[K.K_ATT_LIMIT] = c.hold, d.damping, a.limit
    prm[K.K_WHEEL_BASE], prm[K.K_SPEED_MAX] = robot.wheel_base, robot.speed_max
    prm[K.K_WHEEL_MAX], prm[K.K_ACCEL_MAX] = robot.wheel_speed_max, robot.accel_max
    prm[K.K_DIVISIONS] = CELL_DIVISIONS
    prm[K.K_AXLE] = robot.axle_offset
    flags = np.zeros(K.N_FLAGS, np.int64)
    flags[K.F_PD] = a.vector_pd
    flags[K.F_FEEDFORWARD] = a.feedforward
    flags[K.F_EXACT] = d.exact_linearisation
    flags[K.F_REST] = nb.rest_lengths
    flags[K.F_REP_ONLY] = nb.repulsive_only
    return prm, flags


_EMPTY = np.zeros(0)
"""exec_left / exec_right of a tick without the plant."""


def _c(a: np.ndarray, dtype: type = np.float64) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=dtype)


def _frozen(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a``."""
    view = a.view()
    view.flags.writeable = False
    return view


_T = TypeVar("_T")


def _plain(cls: type) -> bool:
    """Whether instances of the dataclass ``cls`` are fully described by their
    ``__dict__`` (no __slots__, no __post_init__), so :func:`_build` may skip __init__."""
    return (
        dataclasses.is_dataclass(cls)
        and not hasattr(cls, "__post_init__")
        and ("__slots__" not in cls.__dict__)
    )


def _build(cls: type[_T], values: dict[str, object]) -> _T:
    """``cls(**values)`` for a frozen dataclass without running its __init__, which sets
    each field through ``object.__setattr__`` (several microseconds a tick for the
    outputs of a step); ``values`` must name every field. Falls back to ``cls(**values)``
    for a class that is not :func:`_plain`."""
    if not _PLAIN.get(cls, False):
        return cls(**values)
    obj = object.__new__(cls)
    obj.__dict__.update(values)
    return obj


def _evolve(obj: _T, changes: dict[str, object]) -> _T:
    """``dataclasses.replace(obj, **changes)`` through :func:`_build`."""
    cls = type(obj)
    if not _PLAIN.get(cls, False):
        return replace(obj, **changes)  # type: ignore[type-var]
    new = object.__new__(cls)
    new.__dict__.update(obj.__dict__)
    new.__dict__.update(changes)
    return new


_PLAIN: dict[type, bool] = {
    cls: _plain(cls) for cls in (WheelCommand, ControllerMemory, Diagnostics, FleetState)
}


@dataclass(frozen=True)
class SwarmController:
    """The multi-input feedback controller for N robots as one compiled step.

    Parameters as :class:`formation_control.control.fleet.FleetController`, plus
    ``scene`` (N,): scenario index of each robot for batched runs (robots of different
    scenes never interact; see :mod:`formation_control.swarm.batch`), non-decreasing;
    empty = one scene. With several scenes ``step`` takes one numpy Generator per scene.
    """

    params: ControllerParams
    robot: RobotParams
    offsets: Array
    group: Index = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    scene: Index = field(default_factory=lambda: np.zeros(0, dtype=np.intp))

    def __post_init__(self) -> None:
        check_supported(self.params)
        n = self.offsets.shape[0]
        prm, flags = pack_params(self.params, self.robot)
        group = self.group if len(self.group) else np.zeros(n, np.intp)
        scene = self.scene if len(self.scene) else np.zeros(n, np.intp)
        if len(group) != n or len(scene) != n:
            raise ValueError(f"SwarmController: offsets, group and scene need {n} rows each")
        if n and (np.any(np.diff(scene) < 0) or scene[0] < 0):
            raise ValueError("SwarmController.scene: expected non-decreasing indices >= 0")
        n_scene = int(scene[-1]) + 1 if n else 1
        bounds = np.searchsorted(scene, np.arange(n_scene + 1))
        object.__setattr__(self, "_prm", prm)
        object.__setattr__(self, "_flags", flags)
        object.__setattr__(self, "_group", _c(group, np.intp))
        object.__setattr__(self, "_scene", _c(scene, np.intp))
        object.__setattr__(self, "_offsets", _c(self.offsets))
        object.__setattr__(self, "_n_scene", n_scene)
        object.__setattr__(self, "_bounds", bounds)

    @property
    def n_scene(self) -> int:
        """Number of independent scenes."""
        return int(self._n_scene)  # type: ignore[attr-defined]

    def initial_memory(self, state: FleetState) -> ControllerMemory:
        """As :meth:`FleetController.initial_memory` (the same fields and values)."""
        return FleetController(self.params, self.robot, self.offsets).initial_memory(state)

    def step(
        self,
        state: FleetState,
        slots: SlotTargets,
        obstacles: geometry.Shapes,
        memory: ControllerMemory,
        rng: np.random.Generator | Sequence[np.random.Generator],
    ) -> tuple[WheelCommand, ControllerMemory, Diagnostics]:
        """One control tick for the whole fleet (or every scene of a batch)."""
        cmd, new_memory, diag, _ = self._tick(state, slots, obstacles, memory, rng, _EMPTY, _EMPTY)
        return cmd, new_memory, diag

    def step_and_drive(
        self,
        state: FleetState,
        slots: SlotTargets,
        obstacles: geometry.Shapes,
        memory: ControllerMemory,
        rng: np.random.Generator | Sequence[np.random.Generator],
        exec_left: Array,
        exec_right: Array,
    ) -> tuple[WheelCommand, ControllerMemory, Diagnostics, FleetState, Array, Array]:
        """:meth:`step` and then the ideal plant in the same compiled call (each robot's
        plant right after its command): for runs whose measured pose is the true pose and
        whose drivers add no noise or latency. Equals ``step`` followed by
        :func:`formation_control.swarm.plant.plant_step` (or ``DiffDrivePlant`` with
        ``IDEAL`` noise). exec_left / exec_right (N,): the wheel speeds executed last
        tick. Returns (cmd, memory, diagnostics, new true state, executed left, right)."""
        n = state.xy.shape[0]
        if exec_left.shape != (n,) or exec_right.shape != (n,):
            raise ValueError(f"SwarmController.step_and_drive: exec_left/right need shape ({n},)")
        cmd, new_memory, diag, (xy, plant) = self._tick(
            state, slots, obstacles, memory, rng, _c(exec_left), _c(exec_right)
        )
        theta, v, omega, left, right = plant
        new_state = _build(FleetState, {"xy": xy, "theta": theta, "v": v, "omega": omega})
        return cmd, new_memory, diag, new_state, left, right

    def _tick(
        self,
        state: FleetState,
        slots: SlotTargets,
        obstacles: geometry.Shapes,
        memory: ControllerMemory,
        rng: np.random.Generator | Sequence[np.random.Generator],
        exec_left: Array,
        exec_right: Array,
    ) -> tuple[WheelCommand, ControllerMemory, Diagnostics, tuple[Array, Array]]:
        # a few microseconds of Python per tick matter at N = 1000 (a tick is ~0.3 ms):
        # cached attributes, no dataclass __init__ (see _build), cached read-only views
        n = state.xy.shape[0]
        n_scene = self._n_scene  # type: ignore[attr-defined]
        if n != self._offsets.shape[0]:  # type: ignore[attr-defined]
            raise ValueError(
                f"SwarmController.step: state has {n} robots, expected {self.offsets.shape[0]}"
            )
        single = isinstance(rng, np.random.Generator)
        n_rng = 1 if single else len(rng)  # type: ignore[arg-type]
        if n_rng != n_scene:
            raise ValueError(
                f"SwarmController.step: {n_scene} scene(s) need as many Generators, got {n_rng}"
            )
        xy, theta = _c(state.xy), _c(state.theta)
        f_obs, f_obs_view = self._obstacle_force(state, obstacles)
        history = memory.history
        if not (history.flags.c_contiguous and history.flags.writeable):
            raise ValueError("SwarmController: memory.history must be a writable C array")
        ws = self._workspace(n)
        draws, frc, cmds, masks, plant_xy, plant = K.forces_and_commands(
            xy,
            theta,
            _c(state.v),
            _c(state.omega),
            _c(slots.xy),
            _c(slots.vel),
            _c(slots.acc),
            self._offsets,  # type: ignore[attr-defined]
            self._group,  # type: ignore[attr-defined]
            self._scene,  # type: ignore[attr-defined]
            n_scene,
            f_obs,
            _c(memory.v),
            _c(memory.omega),
            _c(memory.left),
            _c(memory.right),
            _c(memory.rep_prev),
            history,
            memory.head,
            memory.filled >= history.shape[0],
            _c(memory.disturbance),
            _c(memory.hold),
            _c(memory.stuck, np.bool_),
            self._prm,  # type: ignore[attr-defined]
            self._flags,  # type: ignore[attr-defined]
            ws[0],
            ws[1],
            ws[2],
            ws[3],
            ws[4],
            exec_left,
            exec_right,
        )
        if draws < 0:
            raise ValueError("SwarmController.step: measured positions must be finite")
        att, nb, rep, fb, base, dist, total = frc
        hold, left, right, v, omega = cmds
        stuck, new, active, draw = masks
        if draws:
            rngs: list[np.random.Generator] = (
                [rng] if isinstance(rng, np.random.Generator) else list(rng)
            )
            outs = (base, dist, total, cmds, plant_xy, plant)
            self._draw(draw, xy, theta, memory, rngs, exec_left, exec_right, outs)
        cmd = _build(WheelCommand, {"left": left, "right": right, "v": v, "omega": omega})
        # every field of the old memory is carried over (fields the numpy controller may
        # add later too), then the ones this controller updates
        new_memory = _evolve(
            memory,
            {
                "v": v,
                "omega": omega,
                "left": left,
                "right": right,
                "rep_prev": rep,
                "history": history,
                "filled": min(memory.filled + 1, history.shape[0]),
                "head": (memory.head + 1) % history.shape[0],
                "disturbance": dist,
                "hold": hold,
                "stuck": stuck,
            },
        )
        diag = _build(
            Diagnostics,
            {
                "attraction": att,
                "neighbour": nb,
                "obstacle": f_obs_view,
                "disturbance": dist,
                "feedback": fb,
                "total": total,
                "deadlocked": stuck,
                "new_deadlocks": new,
                "feedback_active": active,
                "governed": self._constant_zeros("governed", (n,), np.bool_)[1],
            },
        )
        return cmd, new_memory, diag, (plant_xy, plant)

    def _constant_zeros(
        self, name: str, shape: tuple[int, ...], dtype: type
    ) -> tuple[np.ndarray, np.ndarray]:
        """Zeros kept between ticks (terms that are always zero here, e.g. ``governed``),
        never written, and a read-only view of them (:func:`_frozen`) for step outputs."""
        cache = getattr(self, "_zeros", None)
        if cache is None:
            cache = {}
            object.__setattr__(self, "_zeros", cache)
        pair = cache.get(name)
        if pair is None or pair[0].shape != shape:
            arr: np.ndarray = np.zeros(shape, dtype)
            pair = (arr, _frozen(arr))
            cache[name] = pair
        return pair

    def _workspace(self, n: int) -> tuple[Array, Index, Array, Array, Array]:
        """The kernel's scratch arrays, kept from tick to tick (private to this object)."""
        ws = getattr(self, "_ws", None)
        if ws is None or ws[2].shape[0] != n:
            ws = K.workspace(n)
            object.__setattr__(self, "_ws", ws)
        return ws

    def _draw(
        self,
        draw: NDArray[np.bool_],
        xy: Array,
        theta: Array,
        memory: ControllerMemory,
        rngs: list[np.random.Generator],
        exec_left: Array,
        exec_right: Array,
        outs: tuple[Array, Array, Array, Array, Array, Array],
    ) -> None:
        """Eq. 9 draws: every scene with a robot to draw takes one uniform angle per robot
        of the scene from its Generator (the call FleetController makes), then the drawing
        robots' commands are recomputed."""
        bounds = self._bounds  # type: ignore[attr-defined]
        if len(rngs) == 1:
            angle = rngs[0].uniform(0.0, 2.0 * np.pi, size=len(draw))
        else:
            angle = np.zeros(len(draw))
            scene = self._scene  # type: ignore[attr-defined]
            per_scene = np.bincount(scene[draw], minlength=len(rngs))
            for s in np.flatnonzero(per_scene):  # only scenes with a stuck robot
                lo, hi = bounds[s], bounds[s + 1]
                angle[lo:hi] = rngs[s].uniform(0.0, 2.0 * np.pi, size=hi - lo)
        who = np.flatnonzero(draw).astype(np.intp)
        K.redo_drawn(
            who,
            angle,
            theta,
            _c(memory.v),
            _c(memory.omega),
            _c(memory.left),
            _c(memory.right),
            self._prm,  # type: ignore[attr-defined]
            self._flags,  # type: ignore[attr-defined]
            *outs[:4],
            xy,
            exec_left,
            exec_right,
            *outs[4:],
            self._workspace(len(draw))[4],
        )

    def _obstacle_force(self, state: FleetState, obstacles: geometry.Shapes) -> tuple[Array, Array]:
        """Eq. 3 (plus the obstacle barrier, zero here) through the numpy functions, (N, 2),
        and a read-only view of it for the diagnostics."""
        n = state.n
        if len(obstacles) == 0:
            return self._constant_zeros("no_obstacles", (n, 2), np.float64)
        p, rb = self.params, self.robot
        heading = state.heading
        jh = np.stack([-heading[:, 1], heading[:, 0]], axis=1)
        vel = state.v[:, None] * heading + (p.dynamics.lever_arm * state.omega)[:, None] * jh
        body = geometry.rect_vertices(state.xy, state.theta, rb.length, rb.width)
        oc, on, _ = obstacle_clearance(
            body, np.ascontiguousarray(obstacles.vertices), obstacles.radius, rb.radius
        )
        ob = p.obstacles
        f_obs = obstacle_force(oc, on, vel, ob.I3, ob.sigma, ob.influence)
        f_bar = obstacle_barrier(oc, on, p.contact.gain, p.contact.distance)
        f = _c(f_obs + f_bar)
        return f, _frozen(f)
