"""The trap benchmark: every family x scenario x controller x trial, on dask.distributed.

:func:`run_traps` runs the trap scenarios of :mod:`formation_control.scenario.trap_families`
(``FAMILIES``, ``trial_setup``, ``evaluate``) with the controllers of
:mod:`formation_control.bench.controllers` and writes into the output directory:

``results.csv``
    one row per trial (:data:`COLUMNS`), each appended whole (one write of the complete
    line) as its trial finishes, so an interrupted run keeps every finished trial
    (``resume=True`` continues it; a last row torn by a kill is dropped and run again,
    and the kept rows go to a new file renamed onto the old one, never rewritten in place).
    ``success``, ``collision``, ``deadlock`` are 1/0; ``time_s`` (s, time to success)
    is empty for a failed trial; ``min_clearance_m`` (m) is the smallest body clearance
    to an obstacle or another robot over the trial; ``wall_s`` the trial's wall time;
    ``error`` the first line of an exception that stopped the trial (empty normally).
``summary.md``
    per family and controller: trials, success (with a 95 % Wilson interval),
    collision and deadlock rates in %, mean time to success, worst and median minimum
    clearance; success per family and per scenario as controller columns.
``summary.png``
    grouped bars: success, collision and deadlock rate per family and controller.

Trial k of every scenario uses ``trial_setup(name, k)`` and simulation seed k. The
trials run on the sweep's engine (:mod:`formation_control.sweep.engine`: a LocalCluster
of one worker process per core, an existing cluster by its scheduler's address, or this
process), each trial a task, submitted trial by trial (trial 0 of everything first), so
a run stopped early holds a balanced sample; a trial whose worker dies is rerun on
another.
"""

from __future__ import annotations

import csv
import importlib
import io
import os
import sys
import time
from collections.abc import Generator, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from types import ModuleType
from typing import IO, Any

from formation_control.bench import controllers as registry
from formation_control.bench.trap_summary import trial_range, write_summary
from formation_control.outputs import atomic
from formation_control.sweep.progress import trial_bar

TRAPS_MODULE = "formation_control.scenario.trap_families"

COLUMNS: tuple[str, ...] = (
    "family",
    "scenario",
    "controller",
    "trial",
    "seed",
    "success",
    "collision",
    "deadlock",
    "time_s",
    "min_clearance_m",
    "wall_s",
    "error",
)
"""Columns of ``results.csv``."""


@dataclass(frozen=True)
class Job:
    """One trial: scenario ``scenario`` of ``family``, controller, trial index (= seed)."""

    family: str
    scenario: str
    controller: str
    trial: int

    @property
    def key(self) -> tuple[str, str, str, int]:
        return (self.family, self.scenario, self.controller, self.trial)


def load_traps(module: str = TRAPS_MODULE) -> ModuleType:
    """The module holding ``FAMILIES``, ``trial_setup`` and ``evaluate``.

    ImportError with a one-line reason when it cannot be imported."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(f"the trap scenarios are not available ({module}: {exc})") from exc


def check_families(requested: Iterable[str], families: Mapping[str, Sequence[str]]) -> list[str]:
    """The requested families, checked by :func:`controllers.pick <.controllers.pick>`."""
    return registry.pick(requested, families, "family", "families")


def run_trial(job: Job, module: str = TRAPS_MODULE, duration: float | None = None) -> dict:
    """Simulate and evaluate one trial (runs in a worker process); a results row.

    ``duration`` (s) caps the scenario's simulated time (quick checks only: the
    evaluation then uses the shorter time limit)."""
    from formation_control.sim.simulator import simulate

    traps = load_traps(module)
    setup, params = traps.trial_setup(job.scenario, job.trial)
    if duration is not None:
        setup = replace(setup, duration=min(setup.duration, duration))
    cparams, controller = registry.make(job.controller, setup, params)
    start = time.perf_counter()
    result = simulate(setup, cparams, seed=job.trial, controller=controller)
    outcome = traps.evaluate(setup, result)
    wall = time.perf_counter() - start
    return _row(job, outcome, wall)


def _row(job: Job, outcome: Any, wall: float, error: str = "") -> dict:
    time_s = None if outcome is None else outcome.time_s
    return {
        "family": job.family,
        "scenario": job.scenario,
        "controller": job.controller,
        "trial": job.trial,
        "seed": job.trial,
        "success": int(bool(outcome.success)) if outcome is not None else 0,
        "collision": int(bool(outcome.collision)) if outcome is not None else 0,
        "deadlock": int(bool(outcome.deadlock)) if outcome is not None else 0,
        "time_s": "" if time_s is None else f"{float(time_s):.3f}",
        "min_clearance_m": "" if outcome is None else f"{float(outcome.min_clearance_m):.4f}",
        "wall_s": f"{wall:.2f}",
        "error": error,
    }


def _error_row(job: Job, exc: BaseException) -> dict:
    text = str(exc).strip().splitlines()
    first = f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__
    return _row(job, None, 0.0, first)


def plan(
    families: Sequence[str], controllers: Sequence[str], trials: int | range, table: dict
) -> list[Job]:
    """Every trial, trial-major (the first trial of every family x scenario x controller
    first)."""
    return [
        Job(family, scenario, controller, trial)
        for trial in trial_range(trials)
        for family in families
        for scenario in table[family]
        for controller in controllers
    ]


_INTS = ("trial", "seed", "success", "collision", "deadlock")
_FLOATS = ("time_s", "min_clearance_m", "wall_s")


def _whole(row: dict) -> bool:
    """Whether a results row has every column with a value of its type."""
    if None in row or any(row.get(c) is None for c in COLUMNS):
        return False
    try:
        for c in _INTS:
            int(row[c])
        for c in _FLOATS:
            if row[c] != "" or c == "wall_s":
                float(row[c])
    except ValueError:
        return False
    return all(row[c] in ("0", "1") for c in ("success", "collision", "deadlock"))


def read_results(path: Path) -> tuple[list[dict], int]:
    """The whole rows of a results.csv and how many were dropped: a last row without its
    line end (torn by a kill while it was written) and any row that lacks a column or
    has a value of the wrong type. ValueError when the header is not :data:`COLUMNS`."""
    if not path.is_file():
        return [], 0
    text = path.read_bytes().decode("utf-8", errors="replace")
    if not text:
        return [], 0
    torn = 0
    if not text.endswith("\n"):
        text, torn = text[: text.rfind("\n") + 1], 1
    reader = csv.DictReader(io.StringIO(text, newline=""))
    if tuple(reader.fieldnames or ()) != COLUMNS:
        raise ValueError(f"{path}: not a trap benchmark results file (columns {reader.fieldnames})")
    rows = list(reader)
    whole = [r for r in rows if _whole(r)]
    return whole, torn + len(rows) - len(whole)


def _line(row: dict) -> bytes:
    """One results row as a complete CSV line."""
    buf = io.StringIO(newline="")
    csv.DictWriter(buf, fieldnames=COLUMNS).writerow(row)
    return buf.getvalue().encode("utf-8")


def _header() -> bytes:
    buf = io.StringIO(newline="")
    csv.DictWriter(buf, fieldnames=COLUMNS).writeheader()
    return buf.getvalue().encode("utf-8")


def _append(fd: int, data: bytes) -> None:
    """Write all of ``data`` at the end of the file (O_APPEND), past partial writes."""
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


def _row_key(row: dict) -> tuple[str, str, str, int]:
    return (row["family"], row["scenario"], row["controller"], int(row["trial"]))


def run_traps(
    families: Sequence[str] | None,
    controllers: Sequence[str] | None,
    trials: int | range,
    out_dir: str | Path,
    workers: int | None = None,
    progress: bool = True,
    *,
    scheduler: str | None = None,
    resume: bool = False,
    duration: float | None = None,
    module: str = TRAPS_MODULE,
    stream: IO[str] | None = None,
) -> Path:
    """Run the trap benchmark; returns the output directory.

    Parameters
    ----------
    families : family names (``None``: all of ``FAMILIES``).
    controllers : controller names (``None``: :data:`registry.DEFAULT_CONTROLLERS`).
        ``orca`` without pyrvo is skipped with one line on ``stream`` and in summary.md.
    trials : trials per scenario and controller: n (seeds 0 .. n-1, n >= 1) or a range of
        seeds (``range(100, 150)``: a test set apart from the seeds 0-49 tuned on).
    out_dir : output directory (created); results.csv, summary.md, summary.png.
    workers : local dask worker processes (None: one per core; 0: no dask, the trials
        run in this process). Ignored with ``scheduler``.
    scheduler : address of an existing dask scheduler (``tcp://host:8786``).
    progress : a tqdm bar on ``stream`` (trials done / total, ETA, successes).
    resume : keep the finished rows of an existing results.csv (error rows are re-run)
        and run only the missing trials; otherwise results.csv is started afresh.
    duration : cap on each trial's simulated time, s (quick checks only).
    module : the trap scenario module (tests use a stub).
    stream : where progress and notices go (default stderr).

    ValueError on an unknown family or controller, trials < 1 or workers < 0; ImportError
    when the trap module is missing. On KeyboardInterrupt the summary of the finished
    trials is written, then the interrupt propagates.
    """
    stream = sys.stderr if stream is None else stream
    trials = trial_range(trials)
    if workers is not None and workers < 0:
        raise ValueError(f"workers: expected >= 0, got {workers}")
    traps = load_traps(module)
    table: dict[str, tuple[str, ...]] = {k: tuple(v) for k, v in traps.FAMILIES.items()}
    fams = check_families(table if families is None else families, table)
    ctrls = registry.check(registry.DEFAULT_CONTROLLERS if controllers is None else controllers)
    skipped: dict[str, str] = {}
    for name in list(ctrls):
        reason = registry.unavailable(name)
        if reason:
            skipped[name] = reason
            ctrls.remove(name)
            print(f"{name}: {reason}; skipped", file=stream, flush=True)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "results.csv"

    todo = plan(fams, ctrls, trials, table)
    wanted = {job.key for job in todo}
    kept: list[dict] = []
    if resume:
        found, dropped = read_results(csv_path)
        if dropped:
            print(
                f"{csv_path}: dropped {dropped} incomplete row{'s' if dropped > 1 else ''} "
                "(a run stopped while writing); those trials run again",
                file=stream,
                flush=True,
            )
        kept = [r for r in found if not r["error"] and _row_key(r) in wanted]
    done_keys = {_row_key(r) for r in kept}
    todo = [job for job in todo if job.key not in done_keys]
    # A new file (header + the kept rows) replaces the old one in one rename: a kill
    # before it leaves the old file, after it the new one; rows are then appended whole.
    atomic.write_bytes(csv_path, _header() + b"".join(_line(r) for r in kept))

    start = time.perf_counter()
    total = len(todo) + len(kept)
    bar = trial_bar(total, len(kept), "traps", "0 successes", stream) if progress else None
    successes = sum(int(r["success"]) for r in kept)
    interrupted = False
    results = _execute(todo, workers, scheduler, module, duration, out, stream, progress)
    fd = os.open(csv_path, os.O_WRONLY | os.O_APPEND)
    try:
        for row in results:
            _append(fd, _line(row))  # one write of the whole line, straight to the file
            successes += int(row["success"])
            if bar is not None:
                bar.set_postfix_str(f"{successes} successes", refresh=False)
                bar.update(1)
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        os.close(fd)
        results.close()
        if bar is not None:
            bar.close()
        wall = time.perf_counter() - start
        rows = read_results(csv_path)[0]
        write_summary(rows, out, fams, ctrls, table, trials, skipped, wall, interrupted, len(kept))
    return out


def _execute(
    todo: list[Job],
    workers: int | None,
    scheduler: str | None,
    module: str,
    duration: float | None,
    out: Path,
    stream: IO[str],
    progress: bool,
) -> Generator[dict, None, None]:
    """Rows of the trials in ``todo`` as they finish, each trial a task on the sweep's
    engine (an exception in a trial, or a task whose workers kept dying, becomes an error
    row; the other trials go on). Worker logs go to ``out/logs``."""
    from formation_control.sweep.engine import engine

    if not todo:
        return
    inline = workers == 0 or (scheduler is None and len(todo) == 1)
    with engine(scheduler, 0 if inline else workers, None if inline else out / "logs") as eng:
        if eng.dashboard and progress:
            print(f"dask dashboard: {eng.dashboard}", file=stream, flush=True)
        trial = partial(run_trial, module=module, duration=duration)
        for job, row, error in eng.run(trial, todo, name="trap-trial"):
            yield _error_row(job, error) if error is not None else row
