"""Scale benchmark: the full step (controller, conflict handling, plant) on large fleets.

Many small formations (triangles and quadrilaterals, each with its own virtual
leader driving straight ahead) are laid on a square field, at the paper's density
(robots 0.40 m apart inside a formation, formations 1.2 m apart: about 25
neighbours inside P = 2.1 m) or a sparse one (formations 3 m apart). Every step
runs the whole controller (neighbours, forces, eq. 9/10, safety filter) and the
plant, rendering off, one process. The median wall time per step after a warm-up
gives ms/step, robot-steps per second and the real-time factor at 20 Hz; peak
memory is the process's maximum resident set size. After every step (outside the
timing) the exact footprint clearances of close pairs count the steps with a
robot-robot overlap and give the smallest clearance.
"""

from __future__ import annotations

import csv
import resource
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from formation_control import formation, geometry
from formation_control.control.fleet import FleetController
from formation_control.control.pairs import neighbour_pairs
from formation_control.formation.leader import LeaderSet, PolylineLeader, slot_targets
from formation_control.model import RobotParams, preset
from formation_control.model.state import FleetState
from formation_control.outputs import atomic
from formation_control.sim.noise import IDEAL
from formation_control.sim.plant import DiffDrivePlant

Array = NDArray[np.float64]

SPACING = {"paper": 1.2, "sparse": 3.0}
"""Distance between formation centres, m, per density."""


@dataclass(frozen=True)
class ScaleRow:
    """One measurement: n robots (x batch copies), median ms per step and derived rates,
    and the safety over the steps run: steps with a robot-robot footprint overlap and the
    smallest footprint clearance (m)."""

    n: int
    batch: int
    controller: str
    density: str
    ms_per_step: float
    robot_steps_per_s: float
    realtime_factor: float
    peak_mem_mb: float
    collision_steps: int
    min_clearance_m: float


def field(n: int, density: str) -> tuple[Array, NDArray[np.intp], list[PolylineLeader]]:
    """Offsets (n, 2), formation index (n,) and leaders of n robots in small formations.

    Formations alternate triangle (3) and quadrilateral corners (4), centres on a square
    grid ``SPACING[density]`` apart; each leader drives 100 m along +x at 0.1 m/s.
    """
    if density not in SPACING:
        raise ValueError(f"density: expected one of {', '.join(SPACING)}, got {density!r}")
    tri = formation.triangle(0.40)
    quad = formation.quadrilateral(0.40)[:4]
    shapes = [tri, quad]
    sizes = np.resize(np.array([3, 4]), n)  # enough formations to hold n robots
    count = int(np.searchsorted(np.cumsum(sizes), n) + 1)
    side = int(np.ceil(np.sqrt(count)))
    gx, gy = np.meshgrid(np.arange(side), np.arange(side))
    centres = np.stack([gx.ravel(), gy.ravel()], axis=1)[:count] * SPACING[density]
    offsets = np.concatenate([shapes[g % 2] for g in range(count)])[:n]
    group = np.concatenate([np.full(len(shapes[g % 2]), g) for g in range(count)])[:n]
    leaders = [
        PolylineLeader([c, c + np.array([100.0, 0.0])], speed=0.1, accel=0.1, stop_at_end=False)
        for c in centres
    ]
    return offsets, group.astype(np.intp), leaders


def _stepper(
    n: int, controller: str, density: str, batch: int
) -> tuple[Callable[[int], None], Callable[[], FleetState], float]:
    """Build one full step (slot targets, controller, plant) for ``batch`` copies of the
    field of n robots, side by side in one fleet and far enough apart never to meet;
    returns (step(k), the current state, dt)."""
    offsets, group, leaders = field(n, density)
    robot = RobotParams()
    params = preset(controller)
    if batch > 1:
        width = (np.max(offsets[:, 0]) + 200.0) if len(offsets) else 200.0
        shift = [np.array([k * (width + 300.0), 0.0]) for k in range(batch)]
        leaders = [
            PolylineLeader(ld.waypoints + s, 0.1, 0.1, stop_at_end=False)
            for s in shift
            for ld in leaders
        ]
        group = np.concatenate([group + k * (int(group.max()) + 1) for k in range(batch)])
        offsets = np.tile(offsets, (batch, 1))
    leader_set = LeaderSet(leaders)
    ctrl = FleetController(params, robot, offsets, group)
    rng = np.random.default_rng(0)
    plant = DiffDrivePlant(robot, IDEAL)
    plant_rng = np.random.default_rng(1)
    slots0 = slot_targets(leader_set, group, offsets, 0.0)
    box: dict[str, Any] = {"state": FleetState.at_rest(slots0.xy, slots0.heading)}
    box["memory"] = ctrl.initial_memory(box["state"])
    box["left"] = box["right"] = np.zeros(box["state"].n)
    obstacles = geometry.empty_shapes()

    def step(k: int) -> None:
        slots = slot_targets(leader_set, group, offsets, k * params.dt)
        cmd, box["memory"], _ = ctrl.step(box["state"], slots, obstacles, box["memory"], rng)
        box["state"], box["left"], box["right"] = plant.step(
            box["state"], cmd.left, cmd.right, box["left"], box["right"], params.dt, plant_rng
        )

    return step, lambda: box["state"], params.dt


CLEARANCE_REACH = 0.5
"""m: :func:`footprint_clearance` measures gaps up to this exactly (larger ones are +inf)."""


def footprint_clearance(state: FleetState, robot: RobotParams) -> float:
    """The smallest footprint clearance between two robots of ``state`` (m; <= 0: an
    overlap; +inf when every gap exceeds :data:`CLEARANCE_REACH`): exact rectangle
    clearances (:func:`geometry.clearance`) over the pairs whose centres are closer than
    twice the footprint's enclosing radius plus that reach
    (:func:`~formation_control.control.pairs.neighbour_pairs`)."""
    i, j = neighbour_pairs(state.xy, 2.0 * robot.half_diagonal + CLEARANCE_REACH)
    if i.shape[0] == 0:
        return float("inf")
    va = geometry.rect_vertices(state.xy[i], state.theta[i], robot.length, robot.width)
    vb = geometry.rect_vertices(state.xy[j], state.theta[j], robot.length, robot.width)
    return float(geometry.clearance(va, robot.radius, vb, robot.radius)[0].min())


def measure(
    n: int,
    controller: str = "default",
    density: str = "paper",
    batch: int = 1,
    steps: int = 10,
    warmup: int = 2,
) -> ScaleRow:
    """Median wall time of one full step (slot targets, the one controller step
    :class:`~formation_control.control.FleetController`, the plant) for ``batch`` copies
    of the field of ``n`` robots, side by side in one fleet. After every step, outside the
    timed region, :func:`footprint_clearance` checks the footprints. Peak memory is the
    process's maximum resident set size so far (run each size in a fresh process, as
    :func:`run_scale` does, for a per-size figure)."""
    from formation_control.control.heap import keep_freed_memory

    keep_freed_memory()  # as the formation command does (control.heap)
    step, state, dt = _stepper(n, controller, density, batch)
    robot = RobotParams()
    times = []
    lowest, collided = float("inf"), 0
    for k in range(warmup + steps):
        t0 = time.perf_counter()
        step(k)
        if k >= warmup:
            times.append(time.perf_counter() - t0)
        clear = footprint_clearance(state(), robot)
        lowest = min(lowest, clear)
        collided += int(not clear > 0.0)
    ms = 1000.0 * float(np.median(times))
    total = n * batch
    rss_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return ScaleRow(
        n=n,
        batch=batch,
        controller=controller,
        density=density,
        ms_per_step=ms,
        robot_steps_per_s=total / (ms / 1000.0),
        realtime_factor=(dt * 1000.0) / ms,
        peak_mem_mb=rss_kb / 1024.0,
        collision_steps=collided,
        min_clearance_m=lowest,
    )


def write_csv(rows: list[ScaleRow], path: Path) -> Path:
    """``scale.csv`` with the columns n, batch, controller, density, ms_per_step,
    robot_steps_per_s, realtime_factor, peak_mem_mb, collision_steps, min_clearance_m."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic.replacing(path) as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(list(ScaleRow.__dataclass_fields__))
        for r in rows:
            w.writerow(
                [
                    r.n,
                    r.batch,
                    r.controller,
                    r.density,
                    f"{r.ms_per_step:.3f}",
                    f"{r.robot_steps_per_s:.0f}",
                    f"{r.realtime_factor:.4f}",
                    f"{r.peak_mem_mb:.1f}",
                    r.collision_steps,
                    f"{r.min_clearance_m:.4f}",
                ]
            )
    return path


def _label(r: ScaleRow) -> str:
    return r.controller + (f", batches of {r.n}" if r.batch > 1 else "")


def plot(rows: list[ScaleRow], path: Path) -> Path:
    """Log-log plot of robot-steps per second against the robots stepped together
    (n x batch), one line per controller / scene size, with the real-time
    line at 20 Hz."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 4.2))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for name in sorted({_label(r) for r in rows}):
        sel = sorted((r for r in rows if _label(r) == name), key=lambda r: r.n * r.batch)
        ns = [r.n * r.batch for r in sel]
        ax.plot(ns, [r.robot_steps_per_s for r in sel], "o-", label=name)
    ns_all = sorted({r.n * r.batch for r in rows})
    ax.plot(ns_all, [20.0 * n for n in ns_all], "k:", label="real time at 20 Hz")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("robots stepped together")
    ax.set_ylabel("robot-steps per second")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic.replacing(path) as tmp:
        fig.savefig(tmp, dpi=120)
    return path


def _measure_in_fresh_process(*args: Any) -> ScaleRow:
    """:func:`measure` in a new interpreter, so that its peak memory is its own."""
    with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as pool:
        return pool.submit(measure, *args).result()


def run_scale(
    ns: list[int],
    out_dir: Path,
    controllers: tuple[str, ...] = ("default", "paper"),
    density: str = "paper",
    batch: int = 1,
    steps: int = 10,
    progress: bool = False,
    isolate: bool = True,
) -> list[ScaleRow]:
    """Measure every (n, controller) and write ``scale.csv`` and ``scale.png`` into
    out_dir. ``isolate``: each measurement in a fresh process (its own peak memory);
    ``progress``: a progress bar on stderr."""
    from tqdm import tqdm

    jobs = [(n, name) for n in ns for name in controllers]
    rows = []
    bar = tqdm(jobs, desc="bench scale", unit="run", disable=not progress, leave=False)
    for n, name in bar:
        bar.set_postfix_str(f"n={n} x {batch} {name}")
        args = (n, name, density, batch, steps, 2)
        rows.append(_measure_in_fresh_process(*args) if isolate else measure(*args))
        write_csv(rows, out_dir / "scale.csv")  # nothing measured is lost
    plot(rows, out_dir / "scale.png")
    return rows
