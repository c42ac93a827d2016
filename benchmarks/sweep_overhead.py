"""The sweep engine's overhead: the same entity trials in one process and on a LocalCluster.

    python benchmarks/sweep_overhead.py [--trials 10000] [--batch 10] > table.md

Runs ``--trials`` seeds of the built-in ``entity`` scenario (80 s simulated, the
compiled default controller), in tasks of ``--batch`` trials, three ways through the
same :func:`formation_control.sweep.runner.run_sweep` (every task file written as in a
real sweep, no report):

* in this process (``workers=0``, no dask), after one warm-up trial;
* on a LocalCluster of 1 worker: overhead = its wall time / the in-process one - 1
  (cluster start-up and shut-down, the worker's imports and warm-up, scheduling,
  moving the tasks and rows);
* on a LocalCluster of 2 workers: overhead = 2 x its wall time / the in-process one - 1
  (the core-seconds spent beyond the in-process run's, on 2 cores);
* in two plain processes side by side (no dask), each running half the seeds in
  process, timed from their start to the end of the later one: the same contention for
  the machine as 2 workers, so the 2 workers' overhead against this row is the
  engine's alone (``vs pair``).

Also, for each run, the sum of the trials' own wall times (``wall_s``) and the engine's
time, workers x wall time - that sum (start-up, imports and warm-up of the workers,
scheduling, moving tasks and rows, writing the task files, idle workers at the end):
on a machine shared with other work the trials themselves run slower or faster from
one run to the next, and the engine's share of its own run is the figure that load
does not swamp.  The tables of the three runs are checked equal, bit for bit.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import multiprocessing
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow
import pyarrow.compute

from formation_control.bench.machine import describe_machine
from formation_control.sweep import make_plan, resolve_all
from formation_control.sweep.results import read_table
from formation_control.sweep.runner import run_sweep
from formation_control.sweep.trial import run_task


def _run(plan, workers: int, root: Path) -> tuple[float, float, object]:
    out = root / f"w{workers}"
    start = time.perf_counter()
    run_sweep(plan, out, workers=workers, progress=False, report=False, dashboard_address=None)
    wall = time.perf_counter() - start
    table = read_table(out, plan)
    return wall, float(np.sum(table["wall_s"].to_numpy())), table.drop_columns(["wall_s"])


def _half(trials: int, batch: int, part: int, out: str) -> None:
    """One of the two plain processes: seeds of half ``part`` (0 or 1), in process."""
    half = trials // 2
    seeds = range(0, half) if part == 0 else range(half, trials)
    plan = make_plan(resolve_all(["entity"]), [], seeds, batch=batch)
    run_sweep(plan, out, workers=0, progress=False, report=False, dashboard_address=None)


def _run_pair(plan, trials: int, batch: int, root: Path) -> tuple[float, float, object]:
    outs = [root / "pair0", root / "pair1"]
    ctx = multiprocessing.get_context("spawn")
    start = time.perf_counter()
    with concurrent.futures.ProcessPoolExecutor(2, mp_context=ctx) as pool:
        futures = [pool.submit(_half, trials, batch, k, str(o)) for k, o in enumerate(outs)]
        for f in futures:
            f.result()
    wall = time.perf_counter() - start
    half = trials // 2
    parts, offset = [], 0
    for o, seeds in zip(outs, (range(0, half), range(half, trials)), strict=True):
        sub = make_plan(resolve_all(["entity"]), [], seeds, batch=batch)
        part = read_table(o, sub)
        k = part.column_names.index("task")  # numbered as in the whole plan
        task = pyarrow.compute.add(part["task"], pyarrow.scalar(offset, part["task"].type))
        parts.append(part.set_column(k, "task", task))
        offset += len(sub.tasks())
    table = pyarrow.concat_tables(parts)
    return wall, float(np.sum(table["wall_s"].to_numpy())), table.drop_columns(["wall_s"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=10000, help="entity seeds 0..N-1")
    ap.add_argument("--batch", type=int, default=10, help="trials per task")
    args = ap.parse_args()
    plan = make_plan(resolve_all(["entity"]), [], range(args.trials), batch=args.batch)
    run_task(dataclasses.replace(plan.tasks()[0], seeds=(0,)))  # compile and warm up
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        ref = None
        for workers in (0, 1, 2, "pair"):
            if workers == "pair":
                wall, trial_s, table = _run_pair(plan, args.trials, args.batch, root)
            else:
                wall, trial_s, table = _run(plan, workers, root)
            if ref is None:
                ref, base = table, wall
            same = "yes" if _same(_by_seed(table), _by_seed(ref)) else "NO"
            cores = 1 if workers in (0, 1) else 2
            over = (cores * wall / base - 1.0) * 100.0
            rows.append((workers, cores, wall, trial_s, over, same))
    pair_wall = rows[-1][2]
    print("# The sweep engine's overhead\n")
    print(f"Command: `make bench-sweep-overhead` (`python benchmarks/sweep_overhead.py "
          f"--trials {args.trials} --batch {args.batch}`).\n")  # fmt: skip
    print(f"Machine: {describe_machine()} (shared with other work while measured).\n")
    print(f"{args.trials} entity trials (80 s simulated each), tasks of {args.batch} trials.\n")
    print(
        "| engine | wall s | trials/s | sum of trial wall times s | overhead % | vs pair % "
        "| engine s (% of the trials' time) | same table |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---|")
    names = {
        0: "one process (no dask)",
        1: "LocalCluster, 1 worker",
        2: "LocalCluster, 2 workers",
        "pair": "two plain processes, half the seeds each (no dask)",
    }
    for workers, cores, wall, trial_s, over, same in rows:
        shown = "-" if workers == 0 else f"{over:+.1f}"
        vs_pair = f"{(wall / pair_wall - 1.0) * 100.0:+.1f}" if workers == 2 else "-"
        engine_s = cores * wall - trial_s
        print(
            f"| {names[workers]} | {wall:.1f} | {args.trials / wall:.2f} | {trial_s:.1f} | "
            f"{shown} | {vs_pair} | {engine_s:.1f} ({100.0 * engine_s / trial_s:.1f} %) "
            f"| {same} |"
        )


def _by_seed(table):
    return table.sort_by([("seed", "ascending")])


def _same(a, b) -> bool:
    """Equal bit for bit, NaN included."""
    if a.schema != b.schema or a.num_rows != b.num_rows:
        return False
    for name in a.column_names:
        x, y = a[name].to_numpy(zero_copy_only=False), b[name].to_numpy(zero_copy_only=False)
        if x.dtype.kind == "f":
            if not np.array_equal(x.view(np.uint64), y.view(np.uint64)):
                return False
        elif not np.array_equal(x, y):
            return False
    return True


if __name__ == "__main__":
    main()
