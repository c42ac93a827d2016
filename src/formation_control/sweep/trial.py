"""One task of a sweep: a batch of seeded trials of one scenario at one design point.

:func:`run_task` runs in a worker.  It validates the changed scenario once, then for
each seed s builds trial s (the file's ``jitter:`` drawn from trial s's generator),
simulates it with ``seed=s`` and scores it (:func:`score`).  Everything a trial's
outcome depends on is in the :class:`TaskSpec` (the scenario's text, the changes, the
seed), never in the worker, so the rows are the same bit for bit on any worker.

The row of a trial (:data:`METRICS`, besides the design columns of
:mod:`formation_control.sweep.results`):

``success``, ``collision``, ``deadlock``, ``time_s``
    the trap benchmark's scoring (:func:`formation_control.scenario.trap_families.evaluate`): every
    leader at its goal and every robot within 50 mm of its slot at the end with no
    collision; a footprint overlap at some sample; a robot stuck away from its slot for
    5 s; the time from which success held (NaN unless success).  A leader still driving
    at the end of the run means no success (e.g. ``entity``): see ``formed``.
``formed``
    no collision and every robot within 50 mm of its slot at the final sample, whatever
    the leaders are doing.
``collision_steps_rr``, ``collision_steps_ro``
    samples with a robot-robot / robot-obstacle footprint overlap
    (:func:`formation_control.sim.metrics.summarize`).
``min_clearance_m``, ``min_clearance_rr_m``, ``min_clearance_ro_m``
    smallest footprint clearance over the run, to anything / to another robot / to an
    obstacle, m (NaN when there is no such pair).
``error_mean_mm``, ``error_rms_mm``, ``error_p95_mm``, ``error_max_mm``, ``error_steady_mm``
    tracking error over all robots and samples: mean, RMS, the worst robot's 95th
    percentile, maximum, and the mean over the file's ``metrics.steady_windows`` (NaN
    without windows), mm.
``recovery_s``
    time to restore the formation after the obstacles (NaN when not applicable or not
    recovered), s.
``deadlock_events``, ``feedback_activations``, ``limit_violations``
    counts (robot-ticks) from :func:`~formation_control.sim.metrics.summarize`.
``wall_s``
    the trial's wall time (build, simulation, scoring), s: the only column that is not
    reproducible.
``error``
    the first line of an exception that stopped the trial ('' normally); the metrics are
    then NaN / 0 and the trial counts as a failure.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["METRICS", "TaskSpec", "run_task", "score"]

log = logging.getLogger("formation_control.sweep")

METRICS: dict[str, str] = {
    "success": "bool",
    "formed": "bool",
    "collision": "bool",
    "deadlock": "bool",
    "time_s": "float",
    "collision_steps_rr": "int",
    "collision_steps_ro": "int",
    "min_clearance_m": "float",
    "min_clearance_rr_m": "float",
    "min_clearance_ro_m": "float",
    "error_mean_mm": "float",
    "error_rms_mm": "float",
    "error_p95_mm": "float",
    "error_max_mm": "float",
    "error_steady_mm": "float",
    "recovery_s": "float",
    "deadlock_events": "int",
    "feedback_activations": "int",
    "limit_violations": "int",
    "wall_s": "float",
    "error": "str",
}
"""Metric column -> its type (``bool``, ``int``, ``float``, ``str``)."""


@dataclass(frozen=True)
class TaskSpec:
    """Everything one task needs: its index, the scenario (label, family, YAML text), the
    design point's index and changes (key path -> value, ``--set`` included) and the
    seeds to run."""

    index: int
    label: str
    family: str
    text: str
    point: int
    changes: tuple[tuple[str, Any], ...]
    seeds: tuple[int, ...]


def _f(x: Any) -> float:
    return math.nan if x is None else float(x)


def score(setup: Any, result: Any) -> dict[str, Any]:
    """The metric columns of one simulated trial (``wall_s`` and ``error`` excepted)."""
    from formation_control.scenario.trap_families import SUCCESS_RADIUS, evaluate
    from formation_control.sim import metrics

    outcome = evaluate(setup, result)
    summary = metrics.summarize(result, setup, setup.name, "", 0)
    per_robot = summary["tracking_error_mm"].values()
    err = result.error * 1000.0
    final = result.error[-1] if result.error.shape[0] else np.zeros(0)
    steady = [s["steady_mean"] for s in per_robot if s["steady_mean"] is not None]
    return {
        "success": bool(outcome.success),
        "formed": bool(not outcome.collision and np.all(final <= SUCCESS_RADIUS)),
        "collision": bool(outcome.collision),
        "deadlock": bool(outcome.deadlock),
        "time_s": _f(outcome.time_s),
        "collision_steps_rr": int(summary["collision_steps"]["robot_robot"]),
        "collision_steps_ro": int(summary["collision_steps"]["robot_obstacle"]),
        "min_clearance_m": float(outcome.min_clearance_m)
        if math.isfinite(outcome.min_clearance_m)
        else math.nan,
        "min_clearance_rr_m": _f(summary["min_clearance_m"]["robot_robot"]),
        "min_clearance_ro_m": _f(summary["min_clearance_m"]["robot_obstacle"]),
        "error_mean_mm": float(np.mean(err)) if err.size else math.nan,
        "error_rms_mm": float(np.sqrt(np.mean(err * err))) if err.size else math.nan,
        "error_p95_mm": max((_f(s["p95"]) for s in per_robot), default=math.nan),
        "error_max_mm": float(np.max(err)) if err.size else math.nan,
        "error_steady_mm": float(np.mean(steady)) if steady else math.nan,
        "recovery_s": _f(summary["recovery_s"]),
        "deadlock_events": int(summary["deadlock_events"]),
        "feedback_activations": int(summary["feedback_activations"]),
        "limit_violations": int(summary["limit_violations"]),
    }


def _failed(message: str) -> dict[str, Any]:
    kinds = {"bool": False, "int": 0, "float": math.nan, "str": ""}
    row = {k: kinds[t] for k, t in METRICS.items()}
    row["error"] = message
    return row


def first_line(exc: BaseException) -> str:
    """``Type: first line of the message``."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def run_task(task: TaskSpec) -> list[dict[str, Any]]:
    """The metric rows of the task's trials, in the order of its seeds (each row also
    has ``seed``).  The trials step together in the compiled lockstep loop
    (:func:`formation_control.sim.batch.simulate_batch`; each trial's row is what
    simulating it alone gives, and ``wall_s`` is its build and scoring time plus its
    share of the batch's simulation time).  A trial that raises gets an error row;
    the others go on (a batch that raises is rerun one trial at a time)."""
    from formation_control.scenario.build import build
    from formation_control.scenario.errors import ScenarioError
    from formation_control.scenario.overrides import load_changed

    start = time.perf_counter()
    log.info("task %d: start", task.index)
    try:
        scenario = load_changed(task.text, dict(task.changes), task.label)
        problem = ""
    except ScenarioError as exc:
        scenario, problem = None, f"ScenarioError: {exc.summary()}"
    rows: dict[int, dict[str, Any]] = {}
    built: list[tuple[int, Any, Any, float]] = []
    for q, seed in enumerate(task.seeds):
        t0 = time.perf_counter()
        if scenario is None:
            rows[q] = _failed(problem)
            continue
        try:
            setup, params, _ = build(scenario, trial=seed)
            built.append((q, setup, params, time.perf_counter() - t0))
        except Exception as exc:  # one broken trial must not lose the others
            rows[q] = _failed(first_line(exc))
            rows[q]["wall_s"] = time.perf_counter() - t0
    for group in _batches(built):
        for q, row in _simulate_scored(group, task.seeds):
            rows[q] = row
    out = []
    for q, seed in enumerate(task.seeds):
        row = rows[q]
        row.setdefault("wall_s", 0.0)
        row["seed"] = seed
        out.append(row)
    log.info(
        "task %d: done: %s point %d seeds %s: %d trials in %.2f s",
        task.index,
        task.label,
        task.point,
        _seed_text(task.seeds),
        len(out),
        time.perf_counter() - start,
    )
    return out


BATCH = 32
"""At most this many trials step together (bounds the memory of the recorded runs)."""


def _batches(built: list[tuple[int, Any, Any, float]]) -> list[list[tuple[int, Any, Any, float]]]:
    """The built trials in groups that can step together (same parameters, and set-ups
    :func:`~formation_control.sim.batch.batchable` accepts), in seed order."""
    from formation_control.sim.batch import batchable

    groups: list[list[tuple[int, Any, Any, float]]] = []
    for item in built:
        last = groups[-1] if groups else None
        if (
            last is not None
            and len(last) < BATCH
            and last[0][2] == item[2]
            and not batchable([last[0][1], item[1]])
        ):
            last.append(item)
        else:
            groups.append([item])
    return groups


def _simulate_scored(
    group: list[tuple[int, Any, Any, float]], seeds: tuple[int, ...]
) -> list[tuple[int, dict[str, Any]]]:
    """(position, row) of every trial of ``group`` (one batch; one by one if it raises)."""
    from formation_control.sim.batch import simulate_batch

    t0 = time.perf_counter()
    try:
        results = simulate_batch([g[1] for g in group], group[0][2], [seeds[g[0]] for g in group])
    except Exception as exc:  # one broken trial must not lose the others
        if len(group) > 1:
            return [r for g in group for r in _simulate_scored([g], seeds)]
        q, _, _, build_s = group[0]
        row = _failed(first_line(exc))
        row["wall_s"] = build_s + time.perf_counter() - t0
        return [(q, row)]
    share = (time.perf_counter() - t0) / len(group)
    return [
        (q, _scored(setup, result, build_s, share))
        for (q, setup, _, build_s), result in zip(group, results, strict=True)
    ]


def _scored(setup: Any, result: Any, build_s: float, sim_s: float) -> dict[str, Any]:
    t0 = time.perf_counter()
    try:
        row = score(setup, result)
        row["error"] = ""
    except Exception as exc:  # one broken trial must not lose the others
        row = _failed(first_line(exc))
    row["wall_s"] = build_s + sim_s + time.perf_counter() - t0
    return row


def _seed_text(seeds: tuple[int, ...]) -> str:
    if len(seeds) > 1 and seeds == tuple(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}-{seeds[-1]}"
    return ",".join(map(str, seeds))
