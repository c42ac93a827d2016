"""Running a sweep: plan -> engine -> one Parquet file per task -> summary and plots.

:func:`run_sweep` writes into the output directory (see
:mod:`formation_control.sweep.results` for the files): ``manifest.json``, ``tasks/``,
``results.parquet`` (every trial, sorted), ``summary.md`` and the plots
(:mod:`formation_control.sweep.report`), and ``logs/`` when dask runs the tasks.
Each task's file is written, atomically, by this process as soon as the task comes
back, so a sweep killed at any moment keeps every task that had come back;
``resume=True`` runs only the tasks without a file.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from formation_control.sweep import results
from formation_control.sweep.engine import engine
from formation_control.sweep.plan import Plan
from formation_control.sweep.progress import trial_bar
from formation_control.sweep.trial import TaskSpec, first_line, run_task

__all__ = ["SweepRun", "run_sweep"]


@dataclass(frozen=True)
class SweepRun:
    """What a call of :func:`run_sweep` did: tasks and trials of the plan, kept from an
    earlier run, run now, failed (no file: rerun them with ``--resume``), and the wall
    time of this call, s."""

    out: Path
    tasks: int
    trials: int
    kept_tasks: int
    run_tasks: int
    run_trials: int
    failed_tasks: int
    wall_s: float
    dashboard: str | None


def run_sweep(
    plan: Plan,
    out_dir: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    progress: bool = True,
    stream: IO[str] | None = None,
    dashboard_address: str | None = ":8787",
    report: bool = True,
) -> SweepRun:
    """Run ``plan`` into ``out_dir``.

    scheduler : address of an existing dask scheduler (``tcp://host:8786``); None starts
        a LocalCluster of ``workers`` processes (None: one per core; 0: no dask, the
        tasks run in this process).
    resume : keep the finished tasks of an earlier run of the same design
        (:class:`~formation_control.sweep.results.ManifestMismatch` on another design);
        otherwise earlier task files in ``out_dir`` are deleted first.
    progress : a tqdm bar on ``stream`` (default stderr): trials done, trials/s, ETA,
        tasks done.
    report : write results.parquet, summary.md and the plots at the end.
    """
    stream = sys.stderr if stream is None else stream
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tasks = plan.tasks()
    if resume:
        old = results.check_resume(out, plan)
        now = results.code_version()
        if old is not None and old.get("code") != now:
            print(
                f"note: the finished tasks were run by code {_code(old.get('code'))}, the "
                f"others run on {_code(now)}",
                file=stream,
                flush=True,
            )
    else:
        results.clear_tasks(out)
    results.remove_partial(out)
    results.write_manifest(out, plan)
    done = results.done_tasks(out) & set(range(len(tasks)))
    todo = [t for t in tasks if t.index not in done]
    kept_trials = sum(len(t.seeds) for t in tasks if t.index in done)
    start = time.perf_counter()
    run_trials = failed = 0
    log_dir = out / "logs"
    with engine(scheduler, workers, log_dir, dashboard_address) as eng:
        if eng.dashboard and progress:
            print(f"dask dashboard: {eng.dashboard}", file=stream, flush=True)
        bar = (
            trial_bar(plan.trials, kept_trials, "sweep", f"tasks {len(done)}/{len(tasks)}", stream)
            if progress
            else None
        )
        try:
            for task, rows, error in eng.run(run_task, todo, name="sweep-task"):
                if error is not None:
                    failed += 1
                    print(
                        f"task {task.index} ({_what(task)}) failed: {first_line(error)}; "
                        "rerun it with --resume",
                        file=stream,
                        flush=True,
                    )
                    continue
                results.write_task(out, plan, task, rows)
                done.add(task.index)
                run_trials += len(rows)
                if bar is not None:
                    bar.set_postfix_str(f"tasks {len(done)}/{len(tasks)}", refresh=False)
                    bar.update(len(rows))
        except KeyboardInterrupt:
            if bar is not None:
                bar.close()
                bar = None
            print(
                f"{len(done)} of {len(tasks)} tasks finished in {out}; --resume runs the others",
                file=stream,
                flush=True,
            )
            raise
        finally:
            if bar is not None:
                bar.close()
        dashboard = eng.dashboard
    wall = time.perf_counter() - start
    run = SweepRun(
        out,
        len(tasks),
        plan.trials,
        len(tasks) - len(todo),
        len(todo) - failed,
        run_trials,
        failed,
        wall,
        dashboard,
    )
    if report:
        from formation_control.sweep.report import write_report

        write_report(out, plan, run)
    return run


def _code(code: Any) -> str:
    if not isinstance(code, dict):
        return "of an unknown version"
    return ", ".join(f"{k} {v}" for k, v in code.items())


def _what(task: TaskSpec) -> str:
    return f"{task.label}, point {task.point}, seeds {task.seeds[0]}-{task.seeds[-1]}"
