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
from formation_control.params import ControllerParams
from formation_control.sim.plant import DiffDrivePlant
from formation_control.sim.sensing import Sensing
from formation_control.sim.sensors import beam_angles
from formation_control.sim.setup import Setup
from formation_control.state import FleetState, SlotTargets, WheelCommand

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


def simulate(
    setup: Setup,
    params: ControllerParams,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    controller: Controller | None = None,
) -> SimResult:
    """Run ``setup`` with controller ``params`` (its dt is the tick); deterministic for a
    given seed. ``controller`` replaces the fleet controller built from ``params``
    (by default the compiled :class:`formation_control.control.FleetController`)."""
    dt = params.dt
    steps = tick_count(setup.duration, dt)
    n = setup.n
    ss = np.random.SeedSequence(seed)
    rng_ctrl, rng_sense, rng_act = (np.random.default_rng(s) for s in ss.spawn(3))
    ctrl: Controller = controller or FleetController(
        params, setup.robot, setup.offsets, setup.group
    )
    plant = DiffDrivePlant(setup.robot, setup.noise)
    sensing = Sensing(setup, plant, dt)
    state = setup.initial
    memory = ctrl.initial_memory(state)
    zeros = np.zeros(n)
    queue: deque[tuple[Array, Array]] = deque([(zeros, zeros)] * setup.noise.latency_ticks)
    exec_l, exec_r = zeros.copy(), zeros.copy()

    rec: dict[str, np.ndarray] = {
        "xy": np.empty((steps + 1, n, 2)),
        "theta": np.empty((steps + 1, n)),
        "v": np.empty((steps + 1, n)),
        "omega": np.empty((steps + 1, n)),
        "left": np.empty((steps + 1, n)),
        "right": np.empty((steps + 1, n)),
        "slot_xy": np.empty((steps + 1, n, 2)),
    }
    for name in ("attraction", "neighbour", "obstacle", "disturbance", "feedback", "total"):
        rec["f_" + name] = np.zeros((steps + 1, n, 2))
    for name in ("deadlocked", "new_deadlocks", "feedback_active", "governed"):
        rec[name] = np.zeros((steps + 1, n), dtype=bool)
    sonar = np.zeros((steps + 1, n, sensing.ring.count)) if sensing.ring is not None else None
    measured_xy = np.empty((steps + 1, n, 2))

    slot_index: Index | None = None  # the slot each robot tracks (slot reassignment)
    for k in range(steps + 1):
        t = k * dt
        nominal = slots = setup.slots(t, state)
        rec["xy"][k] = state.xy
        rec["theta"][k] = state.theta
        rec["v"][k] = state.v
        rec["omega"][k] = state.omega
        rec["slot_xy"][k] = slots.xy if slot_index is None else slots.xy[slot_index]
        measured, seen, ranges = sensing.observe(k, state, rng_sense)
        measured_xy[k] = measured.xy
        if sonar is not None and ranges is not None:
            sonar[k] = ranges
        if k == steps:
            rec["left"][k] = rec["left"][k - 1] if k else 0.0
            rec["right"][k] = rec["right"][k - 1] if k else 0.0
            break
        if setup.leader_robots:  # the controller only knows the measured leader pose
            slots = setup.slots(t, measured)
        cmd, memory, diag = ctrl.step(measured, slots, seen, memory, rng_ctrl)
        slot_index = diag.slot_index
        if slot_index is not None:
            rec["slot_xy"][k] = nominal.xy[slot_index]
        rec["left"][k] = cmd.left
        rec["right"][k] = cmd.right
        rec["f_attraction"][k] = diag.attraction
        rec["f_neighbour"][k] = diag.neighbour
        rec["f_obstacle"][k] = diag.obstacle
        rec["f_disturbance"][k] = diag.disturbance
        rec["f_feedback"][k] = diag.feedback
        rec["f_total"][k] = diag.total
        rec["deadlocked"][k] = diag.deadlocked
        rec["new_deadlocks"][k] = diag.new_deadlocks
        rec["feedback_active"][k] = diag.feedback_active
        rec["governed"][k] = diag.governed
        queue.append((cmd.left, cmd.right))
        apply_l, apply_r = queue.popleft()
        state, exec_l, exec_r = plant.step(state, apply_l, apply_r, exec_l, exec_r, dt, rng_act)
        sensing.after_step(state, rng_sense)
        if progress is not None:
            progress(k + 1, steps)
    angles = beam_angles(sensing.ring) if sensing.ring is not None else None
    return SimResult(
        t=np.arange(steps + 1, dtype=np.float64) * dt,
        **rec,
        sonar_ranges=sonar,
        sonar_angles=angles,
        measured_xy=measured_xy,
    )
