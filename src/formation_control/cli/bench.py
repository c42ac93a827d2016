"""``formation bench BENCHMARK ...``: benchmarks over many simulations.

``formation bench traps [--families a,b] [--controllers c,d] [--trials 100]
[--scheduler ADDRESS | --workers N] --out DIR [--resume] [--quiet]`` runs the trap scenarios (see
:mod:`formation_control.bench.trap_runner`) and writes results.csv, summary.md and
summary.png into DIR. Each benchmark is a sub-command registered in :func:`add_parser`
(room for ``bench scale`` next to ``traps``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from formation_control.cli.errors import CLIError, Parser, RunFailure
from formation_control.cli.reproduce import int_at_least, out_dir

MAX_TRIALS = 100_000  # trials per scenario and controller
MAX_JOBS = 64
MAX_FLEET = 1_000_000  # robots of bench scale (sizes x batch)
MAX_STEPS = 100_000

_positive_int = int_at_least(1, "positive")
_steps = int_at_least(1, "positive", MAX_STEPS)
_size = int_at_least(1, "positive", MAX_FLEET)
_workers = int_at_least(0, "non-negative", MAX_JOBS)


def _trials(text: str) -> range:
    """``N`` (seeds 0..N-1) or ``A:B`` (seeds A..B-1) for --trials."""
    if ":" not in text:
        return range(int_at_least(1, "positive", MAX_TRIALS)(text))
    a, _, b = text.partition(":")
    try:
        lo, hi = int(a), int(b)
    except ValueError:
        shown = text if len(text) <= 40 else text[:37] + "..."
        raise argparse.ArgumentTypeError(
            f"expected N or A:B with integers, got {shown!r}"
        ) from None
    if not 0 <= lo < hi:
        raise argparse.ArgumentTypeError(f"expected A:B with 0 <= A < B, got {text!r}")
    if hi - lo > MAX_TRIALS or hi > 2**62:
        raise argparse.ArgumentTypeError(
            f"expected at most {MAX_TRIALS} trials below 2**62, got {text!r}"
        )
    return range(lo, hi)


def _names(text: str) -> list[str]:
    """argparse type: a comma-separated list of names."""
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise argparse.ArgumentTypeError(f"expected comma-separated names, got {text!r}")
    return names


def add_parser(sub: Any) -> None:
    """Register the ``bench`` verb and its benchmarks on the subparsers action ``sub``."""
    from formation_control.bench.controllers import DEFAULT_CONTROLLERS

    p = sub.add_parser(
        "bench",
        help="benchmarks over many simulations (traps, scale)",
        description="Benchmarks over many simulations; see formation bench traps --help.",
    )
    p.set_defaults(func=_missing)
    bench = p.add_subparsers(dest="benchmark", metavar="BENCHMARK", parser_class=Parser)
    t = bench.add_parser(
        "traps",
        help="success, collision and deadlock rates of the controllers in trap scenarios",
        description="Run every trap family x scenario x controller x trial (seed = trial) "
        "on dask.distributed (a local cluster of one worker per core, or --scheduler) and "
        "write DIR/results.csv (one row per trial, appended as trials "
        "finish), DIR/summary.md and DIR/summary.png.",
    )
    t.add_argument(
        "--families",
        type=_names,
        default=None,
        metavar="A,B,...",
        help="trap families (default: all)",
    )
    t.add_argument(
        "--controllers",
        type=_names,
        default=list(DEFAULT_CONTROLLERS),
        metavar="A,B,...",
        help=f"controllers (default: {','.join(DEFAULT_CONTROLLERS)})",
    )
    t.add_argument(
        "--trials",
        type=_trials,
        default=range(100),
        metavar="N|A:B",
        help="trials per scenario: N runs seeds 0..N-1, A:B runs seeds A..B-1 (default 100)",
    )
    where = t.add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler", default=None, metavar="ADDRESS", help="an existing dask scheduler"
    )
    where.add_argument(
        "--workers",
        type=_workers,
        default=None,
        metavar="N",
        help="local worker processes (default: one per core; 0: no dask, in this process)",
    )
    t.add_argument("--out", required=True, type=out_dir, metavar="DIR", help="output directory")
    t.add_argument(
        "--resume",
        action="store_true",
        help="keep the finished trials of DIR/results.csv and run only the missing ones",
    )
    t.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    t.set_defaults(func=run_traps_cmd)

    sc = bench.add_parser(
        "scale",
        help="ms per step and robot-steps per second of the full step on large fleets",
        description="Time the full step (controller, conflict handling, plant) on fleets of "
        "small formations and write DIR/scale.csv and DIR/scale.png.",
    )
    sc.add_argument(
        "--n",
        type=_sizes,
        default=[100, 1000, 10000],
        metavar="N,N,...",
        help="fleet sizes (default: 100,1000,10000)",
    )
    sc.add_argument("--density", choices=["paper", "sparse"], default="paper")
    sc.add_argument(
        "--batch",
        type=_size,
        default=1,
        metavar="B",
        help="independent scenes of N robots stepped together (one kernel call)",
    )
    sc.add_argument(
        "--controllers",
        type=_names,
        default=["default", "paper"],
        metavar="A,B",
        help="controller presets (default: default,paper)",
    )
    sc.add_argument(
        "--steps",
        type=_steps,
        default=10,
        metavar="K",
        help="timed steps per size (after 2 warm-up steps)",
    )
    sc.add_argument("--out", required=True, type=out_dir, metavar="DIR", help="output directory")
    sc.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    sc.set_defaults(func=run_scale_cmd)


def _sizes(text: str) -> list[int]:
    """argparse type: comma-separated fleet sizes >= 1."""
    return [_size(t) for t in _names(text)]


def run_scale_cmd(args: argparse.Namespace) -> int:
    """``formation bench scale``: prints the table and writes scale.csv / scale.png."""
    from formation_control.bench.scale import run_scale
    from formation_control.cli.reproduce import check_writable
    from formation_control.model import PRESETS

    unknown = [c for c in args.controllers if c not in PRESETS]
    if unknown:
        raise CLIError(
            f"unknown controller {unknown[0]!r}; expected one of: {', '.join(sorted(PRESETS))}"
        )
    big = max(args.n) * args.batch
    if big > MAX_FLEET:
        raise CLIError(
            f"--n x --batch: expected at most {MAX_FLEET:,} robots stepped together, got {big:,}"
        )
    out: Path = args.out
    check_writable(out)

    rows = run_scale(
        args.n,
        out,
        tuple(args.controllers),
        args.density,
        args.batch,
        args.steps,
        progress=not args.quiet,
    )
    print(
        f"{'n':>8} {'batch':>5} {'controller':>10} {'ms/step':>9} {'robot-steps/s':>14} "
        f"{'x real time':>11} {'peak MB':>8} {'collisions':>10} {'min clear m':>11}"
    )
    for r in rows:
        print(
            f"{r.n:>8} {r.batch:>5} {r.controller:>10} {r.ms_per_step:>9.2f} "
            f"{r.robot_steps_per_s:>14.0f} {r.realtime_factor:>11.3f} {r.peak_mem_mb:>8.1f} "
            f"{r.collision_steps:>10} {r.min_clearance_m:>11.4f}"
        )
    print(f"wrote {out / 'scale.csv'} and {out / 'scale.png'}")
    return 0


def _missing(args: argparse.Namespace) -> int:
    raise CLIError("a benchmark is required (traps or scale); see formation bench --help")


def run_traps_cmd(args: argparse.Namespace) -> int:
    """``formation bench traps``: 0 when the benchmark ran (whatever its rates)."""
    from formation_control.bench import controllers
    from formation_control.bench.trap_runner import check_families, load_traps, run_traps
    from formation_control.cli.reproduce import check_writable

    try:
        ctrls = controllers.check(args.controllers)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    try:
        traps = load_traps()
    except ImportError as exc:
        raise CLIError(str(exc)) from None
    try:
        families = check_families(args.families or list(traps.FAMILIES), traps.FAMILIES)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    out: Path = args.out
    check_writable(out)
    try:
        run_traps(
            families,
            ctrls,
            args.trials,
            out,
            workers=args.workers,
            progress=not args.quiet,
            scheduler=args.scheduler,
            resume=args.resume,
        )
    except ValueError as exc:  # e.g. --resume on a file that is not ours, no scheduler
        raise CLIError(str(exc)) from None
    except OSError as exc:
        raise RunFailure(f"cannot write outputs to {str(out)!r}: {exc}") from None
    head = (out / "summary.md").read_text().split("## Per family and controller")[0]
    print(head.strip())
    print(f"\nwrote {out / 'results.csv'}, {out / 'summary.md'}, {out / 'summary.png'}")
    sys.stdout.flush()
    return 0
