"""The Python API: run a scenario, step through one, run many seeds.

>>> import formation_control as fc
>>> result = fc.run("entity", seed=0, duration=2.0)
>>> result.summary.collisions
0
>>> result.xy.shape  # (T+1, N, 2) m
(41, 3, 2)

``run`` takes a built-in scenario's name (``formation scenarios`` lists them), a path
to a scenario file or a validated :class:`~formation_control.scenario.Scenario`;
keyword overrides replace top-level keys of the file (``duration=``, ``noise=``, ...)
and are validated like the file. :class:`Simulation` advances one tick at a time and
takes any controller that has the :class:`Controller` methods; :func:`run_batch` runs
one scenario over many seeds and keeps the summaries.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from formation_control.model import ControllerParams, preset
from formation_control.scenario import Scenario, ScenarioError
from formation_control.sim import simulator
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import Controller, SimResult

UNITS: dict[str, str] = {
    "t": "s",
    "xy": "m",
    "theta": "rad",
    "v": "m/s",
    "omega": "rad/s",
    "left": "m/s",
    "right": "m/s",
    "slot_xy": "m",
    "f_attraction": "N",
    "f_neighbour": "N",
    "f_obstacle": "N",
    "f_disturbance": "N",
    "f_feedback": "N",
    "f_total": "N",
    "deadlocked": "bool",
    "new_deadlocks": "bool",
    "feedback_active": "bool",
    "governed": "bool",
    "sonar_ranges": "m",
    "sonar_angles": "rad",
    "measured_xy": "m",
    "measured_theta": "rad",
}
"""Unit of every array of a run (:attr:`RunResult.arrays`); shapes are time first:
(T+1,), (T+1, N), (T+1, N, 2), sonar (T+1, N, S)."""


@dataclass(frozen=True)
class Summary:
    """What summary.json says of a run (:func:`formation_control.sim.metrics.summarize`);
    ``data`` holds every key of the file, the fields the ones most used."""

    experiment: str
    controller: str
    seed: int
    n_robots: int
    collision_steps: dict[str, int]
    min_clearance_m: dict[str, float | None]
    tracking_error_mm: dict[str, dict[str, float]]
    recovery_s: float | None
    deadlock_events: int
    duration_s: float
    steps: int
    final_error_mm: list[float | None]
    arrived: bool
    arrival_s: float | None
    stalled_robots: list[int]
    data: dict[str, Any] = field(repr=False)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Summary:
        """The summary of a summary.json mapping."""
        keys = [f for f in cls.__dataclass_fields__ if f != "data"]
        return cls(**{k: data[k] for k in keys}, data=dict(data))

    @property
    def collisions(self) -> int:
        """Collision steps in all (robot-robot plus robot-obstacle)."""
        return int(sum(self.collision_steps.values()))

    @property
    def arrived_share(self) -> float | None:
        """Share of the formations that arrived (0..1; None with one formation)."""
        share = self.data.get("arrived_share")
        return None if share is None else float(share)

    def to_dict(self) -> dict[str, Any]:
        """The summary.json mapping."""
        return dict(self.data)


@dataclass(frozen=True)
class RunResult:
    """A finished run: its set-up, parameters, seed, arrays and summary."""

    setup: Setup
    params: ControllerParams
    seed: int
    controller: str
    sim: SimResult
    summary: Summary
    table: list[dict[str, Any]]

    @property
    def arrays(self) -> dict[str, np.ndarray]:
        """Every recorded array by name (units in :data:`UNITS`), ``t`` included."""
        return {"t": self.sim.t, **self.sim.arrays()}

    @property
    def t(self) -> np.ndarray:
        """(T+1,) sample times, s."""
        return self.sim.t

    @property
    def xy(self) -> np.ndarray:
        """(T+1, N, 2) true positions, m."""
        return self.sim.xy

    @property
    def theta(self) -> np.ndarray:
        """(T+1, N) headings, rad."""
        return self.sim.theta

    @property
    def error(self) -> np.ndarray:
        """(T+1, N) tracking error ||p_i - p_i*||, m."""
        return self.sim.error

    def save(self, out_dir: str | Path) -> list[Path]:
        """Write what ``formation run`` writes (summary.json, table1.csv/.md,
        trajectory.npz, trajectory.png, errors.png, and trajectory.parquet when the
        ``parquet`` extra is installed) into ``out_dir``; the paths written."""
        from formation_control.outputs import parquet_table, run_files

        out = Path(out_dir)
        files = run_files.write_outputs(out, self.setup, self.sim, self.summary.data, self.table)
        if parquet_table.available():
            files.append(parquet_table.write_parquet(out / "trajectory.parquet", self.sim))
        return files

    def plot(self, out_dir: str | Path) -> list[Path]:
        """Write trajectory.png and errors.png into ``out_dir``; their paths."""
        from formation_control.viz import plots

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        return [
            plots.plot_trajectory(self.setup, self.sim, out / "trajectory.png"),
            plots.plot_errors(self.setup, self.sim, out / "errors.png"),
        ]

    def to_parquet(self, path: str | Path) -> Path:
        """Write the run as one tidy Parquet table (a row per robot and sample; needs
        the ``parquet`` extra, :class:`~formation_control.outputs.parquet_table.ParquetUnavailable`
        without it)."""
        from formation_control.outputs import parquet_table

        return parquet_table.write_parquet(path, self.sim)

    def record(self, path: str | Path, *, distro: str = "kilted") -> Path:
        """Write the run as a rosbag2 directory with the message definitions of ROS 2
        ``distro`` (``kilted``, ``jazzy`` or ``humble``; needs the ``record`` extra)."""
        from formation_control.record.rosbag import write_rosbag

        return write_rosbag(path, self.setup, self.sim, distro=distro)


def _params(params: ControllerParams, controller: Any) -> tuple[ControllerParams, str | None]:
    """The controller parameters and name for ``controller`` (None: the file's)."""
    if controller is None:
        return params, None
    if isinstance(controller, ControllerParams):
        return controller, "custom"
    if isinstance(controller, str):
        return preset(controller).replace(dt=params.dt), controller
    raise TypeError(f"controller: expected a preset name or ControllerParams, got {controller!r}")


def load(
    scenario: str | Path | Scenario, *, trial: int | None = None, **overrides: Any
) -> tuple[Scenario, Setup, ControllerParams, int]:
    """``(scenario, setup, params, seed)`` of a built-in name, a file path or a Scenario.

    ScenarioError (its message lists every problem with file, line and key) on a bad
    file; ValueError naming the built-ins when ``scenario`` is neither a file nor one."""
    from formation_control.scenario import builtin_names, dump_scenario, load, load_builtin
    from formation_control.scenario.library import unknown_builtin

    if isinstance(scenario, Scenario):
        return load(dump_scenario(scenario), trial=trial, **overrides)
    path = Path(scenario)
    if path.is_file():
        return load(path, trial=trial, **overrides)
    name = str(scenario)
    if name in builtin_names() or name.removeprefix("traps/") in builtin_names():
        return load_builtin(name, trial=trial, **overrides)
    raise ValueError(f"{name!r} is not a scenario file; {unknown_builtin(name)}")


def _finish(
    setup: Setup, params: ControllerParams, seed: int, name: str, sim: SimResult
) -> RunResult:
    from formation_control.sim import metrics

    summary = metrics.summarize(sim, setup, setup.name, name, seed)
    rows = metrics.table1(sim.error, sim.t, setup.table_times, setup.paper_table)
    return RunResult(setup, params, seed, name, sim, Summary.from_dict(summary), rows)


def run(
    scenario: str | Path | Scenario,
    seed: int | None = None,
    *,
    controller: str | ControllerParams | None = None,
    trial: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    **overrides: Any,
) -> RunResult:
    """Simulate ``scenario`` (a built-in name, a file or a Scenario) and score it.

    ``seed``: None takes the file's. ``controller``: a preset name (``"paper"``,
    ``"default"``) or ControllerParams replacing the file's controller. ``trial``
    applies the file's ``jitter:`` for that trial. ``progress(k, steps)`` is called
    after every tick. ``overrides`` replace top-level keys (e.g. ``duration=10.0``)."""
    spec, setup, params, file_seed = load(scenario, trial=trial, **overrides)
    params, name = _params(params, controller)
    seed = file_seed if seed is None else int(seed)
    from formation_control.sim.simulator import simulate

    sim = simulate(setup, params, seed, progress=progress)
    return _finish(setup, params, seed, name or spec.controller.type, sim)


class Simulation(simulator.Simulation):
    """A scenario that advances one tick at a time.

    >>> sim = Simulation("entity", duration=1.0)
    >>> state = sim.reset(seed=0)
    >>> while not sim.done:
    ...     state = sim.step()  # your own logic between ticks goes here
    >>> round(sim.t, 2), sim.finish().summary.collisions
    (1.0, 0)

    ``scenario`` and ``overrides`` as for :func:`run`. ``controller``: a preset name,
    ControllerParams, or your own controller object with the :class:`Controller`
    methods (``initial_memory(state)``, ``step(state, slots, obstacles, memory, rng)``
    returning wheel commands, memory and diagnostics); None: the file's controller.
    Between ticks read ``state`` (true), ``measured`` (what the controller saw),
    ``command`` (the last wheel command), ``memory``, ``k`` and ``t``.
    """

    def __init__(
        self,
        scenario: str | Path | Scenario,
        *,
        controller: str | ControllerParams | Controller | None = None,
        **overrides: Any,
    ) -> None:
        spec, setup, params, seed = load(scenario, **overrides)
        own: Controller | None = None
        name: str | None
        if controller is not None and hasattr(controller, "step"):
            own, name = controller, type(controller).__name__  # type: ignore[assignment]
        else:
            params, name = _params(params, controller)
        super().__init__(setup, params, own)
        self.seed = seed
        self.name = name or spec.controller.type

    def reset(self, seed: int | None = None) -> Any:
        """Start from the initial state; ``seed`` None takes the file's."""
        self.seed = self.seed if seed is None else int(seed)
        return super().reset(self.seed)

    def finish(self) -> RunResult:
        """The samples so far, scored (summary.json's metrics) as a :class:`RunResult`."""
        return _finish(self.setup, self.params, self.seed, self.name, self.result())


@dataclass(frozen=True)
class BatchResult:
    """The runs of one scenario over many seeds: a summary each, in seed order; the
    full runs too when :func:`run_batch` was asked to keep them."""

    seeds: list[int]
    summaries: list[Summary]
    runs: list[RunResult] | None = None

    def table(self) -> list[dict[str, Any]]:
        """One flat row a seed: seed, collision steps, worst steady error (mm),
        recovery (s), minimum clearances (m), deadlock events."""
        rows = []
        for seed, s in zip(self.seeds, self.summaries, strict=True):
            means = [e.get("steady_mean") for e in s.tracking_error_mm.values()]
            steady = [float(x) for x in means if x is not None]
            rows.append(
                {
                    "seed": seed,
                    "collision_steps": s.collisions,
                    "steady_error_mm": max(steady) if steady else None,
                    "recovery_s": s.recovery_s,
                    "min_clearance_robot_robot_m": s.min_clearance_m.get("robot_robot"),
                    "min_clearance_robot_obstacle_m": s.min_clearance_m.get("robot_obstacle"),
                    "deadlock_events": s.deadlock_events,
                }
            )
        return rows


def run_batch(
    scenario: str | Path | Scenario,
    seeds: Iterable[int],
    *,
    controller: str | ControllerParams | None = None,
    keep_runs: bool = False,
    trials: bool = False,
    chunk: int = 256,
    **overrides: Any,
) -> BatchResult:
    """Run ``scenario`` once per seed, in this process (``formation sweep`` spreads
    trials over processes and machines); the summaries in seed order. The runs step
    together, ``chunk`` seeds at a time, in the compiled lockstep loop
    (:func:`formation_control.sim.batch.simulate_batch`): each gives, bit for bit, what
    :func:`run` gives for its seed. ``trials`` applies the file's ``jitter:`` with the
    seed as the trial number (``run(scenario, seed=s, trial=s)``). ``keep_runs`` keeps
    every run's arrays too (memory grows with the seeds)."""
    from formation_control.sim.batch import simulate_batch

    spec, setup, params, _ = load(scenario, **overrides)
    params, name = _params(params, controller)
    label = name or spec.controller.type
    if chunk < 1:
        raise ValueError(f"run_batch: chunk must be at least 1, got {chunk}")
    done = [int(s) for s in seeds]
    summaries: list[Summary] = []
    runs: list[RunResult] = []
    for start in range(0, len(done), chunk):
        part = done[start : start + chunk]
        setups = (
            [load(scenario, trial=s, **overrides)[1] for s in part]
            if trials
            else [setup] * len(part)
        )
        for s, seed, sim in zip(setups, part, simulate_batch(setups, params, part), strict=True):
            res = _finish(s, params, seed, label, sim)
            summaries.append(res.summary)
            if keep_runs:
                runs.append(res)
    return BatchResult(done, summaries, runs if keep_runs else None)


__all__ = [
    "UNITS",
    "BatchResult",
    "Controller",
    "RunResult",
    "ScenarioError",
    "Simulation",
    "Summary",
    "load",
    "run",
    "run_batch",
]
