"""The simulation loop: sense -> controller -> (latency) -> plant -> record.

The loop never draws and never sleeps; it writes preallocated (T, N, ...) arrays.
Randomness: one ``numpy.random.SeedSequence(seed)`` is split into independent
streams for the controller (eq. 9), the sensors and the actuators, so two
simulations never share state and a change in one stream leaves the others alone.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from formation_control.control.fleet import FleetController
from formation_control.control.memory import Diagnostics
from formation_control.geometry import Shapes
from formation_control.model import ControllerParams
from formation_control.model.state import FleetState, SlotTargets, WheelCommand
from formation_control.sim.plant import DiffDrivePlant
from formation_control.sim.sensing import Sensing
from formation_control.sim.sensors import beam_angles
from formation_control.sim.setup import Setup

Array = NDArray[np.float64]
Index = NDArray[np.intp]


@dataclass(frozen=True)
class SimResult:
    """Recorded run. Time axis first: T+1 samples at t = k dt, k = 0..T.

    Commands and forces at sample k were computed from the measurement at t_k; the
    last sample repeats the previous command (no step follows it).
    """

    t: Array  # (T+1,)
    xy: Array  # (T+1, N, 2) true positions
    theta: Array  # (T+1, N)
    v: Array  # (T+1, N) executed linear speed
    omega: Array  # (T+1, N)
    left: Array  # (T+1, N) commanded wheel speeds
    right: Array  # (T+1, N)
    slot_xy: Array  # (T+1, N, 2)
    f_attraction: Array  # (T+1, N, 2)
    f_neighbour: Array
    f_obstacle: Array
    f_disturbance: Array
    f_feedback: Array
    f_total: Array
    deadlocked: NDArray[np.bool_]  # (T+1, N)
    new_deadlocks: NDArray[np.bool_]
    feedback_active: NDArray[np.bool_]
    governed: NDArray[np.bool_]
    sonar_ranges: Array | None = None  # (T+1, N, S) m, when sonars are simulated
    sonar_angles: Array | None = None  # (S,) rad, beam directions relative to the heading
    measured_xy: Array | None = None  # (T+1, N, 2) the pose the controller saw
    measured_theta: Array | None = None  # (T+1, N) the heading the controller saw

    @property
    def error(self) -> Array:
        """(T+1, N) tracking error e = ||p_i - p_i*||, m (the paper's definition)."""
        return np.asarray(np.linalg.norm(self.xy - self.slot_xy, axis=2))

    def arrays(self) -> dict[str, np.ndarray]:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        return {k: v for k, v in out.items() if v is not None}


class Controller(Protocol):
    """What the loop needs of a controller: the fleet controller, or a reference one
    (e.g. ORCA) driving the same robots through the same wheel limits."""

    def initial_memory(self, state: FleetState) -> Any: ...

    def step(
        self,
        state: FleetState,
        slots: SlotTargets,
        obstacles: Shapes,
        memory: Any,
        rng: np.random.Generator,
    ) -> tuple[WheelCommand, Any, Diagnostics]: ...


def tick_count(duration: float, dt: float) -> int:
    """Control ticks of a run of ``duration`` s at period ``dt`` s (T; T + 1 samples)."""
    return int(round(duration / dt))


class Simulation:
    """A run that advances one tick at a time: ``reset(seed)``, then ``step()`` until
    ``done``, then ``result()``. What :func:`simulate` does in one call, for users who
    put their own logic between ticks or read the fleet as it goes.

    ``state`` is the true fleet state at the current sample ``k`` (time ``t = k dt``);
    ``measured`` the state the controller saw there, ``command`` the last wheel
    command and ``memory`` the controller's memory. ``controller`` replaces the fleet
    controller built from ``params`` (anything with the :class:`Controller` methods).
    """

    def __init__(
        self, setup: Setup, params: ControllerParams, controller: Controller | None = None
    ) -> None:
        self.setup, self.params = setup, params
        self.controller: Controller = controller or FleetController(
            params, setup.robot, setup.offsets, setup.group, setup.keeps
        )
        self.dt = params.dt
        self.steps = tick_count(setup.duration, self.dt)
        self._rec: dict[str, np.ndarray] | None = None

    # -- state ------------------------------------------------------------------------
    @property
    def k(self) -> int:
        """Index of the current sample (0 .. steps)."""
        return self._k

    @property
    def t(self) -> float:
        """Time of the current sample, s."""
        return self._k * self.dt

    @property
    def done(self) -> bool:
        """True once the last sample (t = duration) is reached."""
        return self._k >= self.steps

    def reset(self, seed: int = 0) -> FleetState:
        """Start again from the set-up's initial state with ``seed``; the initial state.

        One ``numpy.random.SeedSequence(seed)`` is split into the streams of the
        controller (eq. 9), the sensors and the actuators (see the module docstring)."""
        setup, n, steps = self.setup, self.setup.n, self.steps
        ss = np.random.SeedSequence(seed)
        self._rng_ctrl, self._rng_sense, self._rng_act = (
            np.random.default_rng(s) for s in ss.spawn(3)
        )
        self._plant = DiffDrivePlant(setup.robot, setup.noise)
        self._sensing = Sensing(setup, self._plant, self.dt)
        self.state: FleetState = setup.initial
        self.memory: Any = self.controller.initial_memory(self.state)
        zeros = np.zeros(n)
        self._queue: deque[tuple[Array, Array]] = deque(
            [(zeros, zeros)] * setup.noise.latency_ticks
        )
        self._exec = (zeros.copy(), zeros.copy())
        self.command: WheelCommand | None = None
        rec: dict[str, np.ndarray] = {
            "xy": np.empty((steps + 1, n, 2)),
            "theta": np.empty((steps + 1, n)),
            "v": np.empty((steps + 1, n)),
            "omega": np.empty((steps + 1, n)),
            "left": np.empty((steps + 1, n)),
            "right": np.empty((steps + 1, n)),
            "slot_xy": np.empty((steps + 1, n, 2)),
            "measured_xy": np.empty((steps + 1, n, 2)),
            "measured_theta": np.empty((steps + 1, n)),
        }
        for name in _FORCES:
            rec["f_" + name] = np.zeros((steps + 1, n, 2))
        for name in _FLAGS:
            rec[name] = np.zeros((steps + 1, n), dtype=bool)
        ring = self._sensing.ring
        self._sonar = np.zeros((steps + 1, n, ring.count)) if ring is not None else None
        self._rec = rec
        self._slot_index: Index | None = None  # the slot each robot tracks (reassignment)
        # robot leaders: what the recorded slots (true poses) and the controller
        # (measured poses) remember of each leader's heading and path
        self._track_true, self._track_seen = setup.new_track(), setup.new_track()
        self._k = 0
        self._sample()
        return self.state

    def _sample(self) -> None:
        """Record sample k: the true state, the slots and what the sensors see."""
        rec, k, state = self._require(), self._k, self.state
        self._nominal = slots = self.setup.slots(k * self.dt, state, self._track_true)
        rec["xy"][k] = state.xy
        rec["theta"][k] = state.theta
        rec["v"][k] = state.v
        rec["omega"][k] = state.omega
        rec["slot_xy"][k] = slots.xy if self._slot_index is None else slots.xy[self._slot_index]
        measured, self._seen, ranges = self._sensing.observe(k, state, self._rng_sense)
        self.measured = measured
        rec["measured_xy"][k] = measured.xy
        rec["measured_theta"][k] = measured.theta
        if self._sonar is not None and ranges is not None:
            self._sonar[k] = ranges
        if k == self.steps:  # no step follows the last sample: it repeats the last command
            rec["left"][k] = rec["left"][k - 1] if k else 0.0
            rec["right"][k] = rec["right"][k - 1] if k else 0.0

    def _require(self) -> dict[str, np.ndarray]:
        if self._rec is None:
            raise RuntimeError("Simulation: call reset(seed) before step() or result()")
        return self._rec

    def step(self) -> FleetState:
        """One tick: sense at t_k, control, (latency), plant; returns the state at
        t_(k+1). RuntimeError when the run is done or was never reset."""
        rec = self._require()
        if self.done:
            raise RuntimeError(f"Simulation: the run ended at t = {self.t:g} s (reset() again)")
        k, dt = self._k, self.dt
        slots = self._nominal
        if self.setup.leader_robots:  # the controller only knows the measured leader pose
            slots = self.setup.slots(k * dt, self.measured, self._track_seen)
        cmd, self.memory, diag = self.controller.step(
            self.measured, slots, self._seen, self.memory, self._rng_ctrl
        )
        self.command = cmd
        self._slot_index = diag.slot_index
        if self._slot_index is not None:
            rec["slot_xy"][k] = self._nominal.xy[self._slot_index]
        rec["left"][k] = cmd.left
        rec["right"][k] = cmd.right
        for name in _FORCES:
            rec["f_" + name][k] = getattr(diag, name)
        for name in _FLAGS:
            rec[name][k] = getattr(diag, name)
        self._queue.append((cmd.left, cmd.right))
        apply_l, apply_r = self._queue.popleft()
        self.state, *exec_lr = self._plant.step(
            self.state, apply_l, apply_r, *self._exec, dt, self._rng_act
        )
        self._exec = (exec_lr[0], exec_lr[1])
        self._sensing.after_step(self.state, self._rng_sense)
        self._k = k + 1
        self._sample()
        return self.state

    def result(self) -> SimResult:
        """The samples recorded so far (0 .. k; all T+1 once ``done``), as a SimResult."""
        rec = self._require()
        m = self._k + 1
        ring = self._sensing.ring
        measured = ("measured_xy", "measured_theta")
        data = {name: rec[name][:m] for name in rec if name not in measured}
        return SimResult(
            t=np.arange(m, dtype=np.float64) * self.dt,
            **data,
            sonar_ranges=None if self._sonar is None else self._sonar[:m],
            sonar_angles=beam_angles(ring) if ring is not None else None,
            measured_xy=rec["measured_xy"][:m],
            measured_theta=rec["measured_theta"][:m],
        )


_FORCES = ("attraction", "neighbour", "obstacle", "disturbance", "feedback", "total")
"""Force components recorded as ``f_<name>`` (the Diagnostics fields of the same name)."""
_FLAGS = ("deadlocked", "new_deadlocks", "feedback_active", "governed")
"""Per-robot flags recorded each tick (the Diagnostics fields of the same name)."""


def simulate(
    setup: Setup,
    params: ControllerParams,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    controller: Controller | None = None,
) -> SimResult:
    """Run ``setup`` with controller ``params`` (its dt is the tick); deterministic for a
    given seed. ``controller`` replaces the fleet controller built from ``params``
    (by default the compiled :class:`formation_control.control.FleetController`).

    The same run as stepping a :class:`Simulation` to the end, bit for bit: with the
    fleet controller and a set-up the compiled loop models
    (:func:`formation_control.sim.batch.batchable`), the ticks run in
    :func:`formation_control.sim.batch.simulate_batch` (a scene of one), else in
    :func:`simulate_loop`."""
    from formation_control.sim import batch

    if controller is None and not batch.batchable([setup]):
        return batch.simulate_batch([setup], params, [seed], progress)[0]
    return simulate_loop(setup, params, seed, progress, controller)


def simulate_loop(
    setup: Setup,
    params: ControllerParams,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    controller: Controller | None = None,
) -> SimResult:
    """:func:`simulate` by stepping a :class:`Simulation` (every tick through Python)."""
    sim = Simulation(setup, params, controller)
    sim.reset(seed)
    while not sim.done:
        sim.step()
        if progress is not None:
            progress(sim.k, sim.steps)
    return sim.result()
