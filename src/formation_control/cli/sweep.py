"""``formation sweep FILE... --param KEY=SPEC ... --out DIR``: Monte-Carlo trials and
parameter sweeps on dask.distributed (see :mod:`formation_control.sweep`).

Every problem found before the sweep starts (a FILE that is none of a file, a built-in
or a trap family; a bad SPEC; a key path or value the scenario rejects) is one line
``formation: error: ...``, the scenario's problems in the form of ``formation
validate``, and nothing runs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from formation_control.cli.errors import PROG, CLIError
from formation_control.cli.reproduce import int_at_least

_positive_int = int_at_least(1, "positive")
_nonnegative_int = int_at_least(0, "non-negative")


def _seeds(text: str) -> range:
    """``N`` (seeds 0..N-1) or ``A:B`` (seeds A..B-1)."""
    if ":" not in text:
        return range(_positive_int(text))
    a, _, b = text.partition(":")
    try:
        lo, hi = int(a), int(b)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected N or A:B with integers, got {text!r}") from None
    if not 0 <= lo < hi:
        raise argparse.ArgumentTypeError(f"expected A:B with 0 <= A < B, got {text!r}")
    return range(lo, hi)


def _setting(text: str) -> tuple[str, Any]:
    from formation_control.sweep.design import parse_value

    key, eq, value = text.partition("=")
    if not eq or not key.strip() or not value.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE (e.g. duration=10), got {text!r}")
    return key.strip(), parse_value(value.strip())


def add_parser(sub: Any) -> None:
    """Register the ``sweep`` verb on the subparsers action ``sub``."""
    from formation_control.sweep.design import DESIGNS
    from formation_control.sweep.plan import DEFAULT_BATCH

    p = sub.add_parser(
        "sweep",
        help="Monte-Carlo trials and parameter sweeps (dask.distributed)",
        description="Run every scenario FILE at every point of a design over seeds, on a "
        "local dask cluster (one worker per core) or an existing one (--scheduler), and "
        "write DIR/tasks/*.parquet (one file per finished task), DIR/results.parquet, "
        "DIR/manifest.json, DIR/summary.md, plots and DIR/logs/. FILE: a scenario file, "
        "a built-in (entity, door_3), a trap family (door) or 'traps'.",
    )
    p.add_argument("files", nargs="+", metavar="FILE", help="scenarios")
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="KEY=SPEC",
        help="a swept key path: a,b,c (values), A:B:N (N values A..B), A:B (a range, "
        "random/lhs); e.g. controller.conflict.kp=0,1,2",
    )
    p.add_argument(
        "--set",
        action="append",
        type=_setting,
        default=[],
        metavar="KEY=VALUE",
        help="a fixed change of every scenario, e.g. duration=20",
    )
    p.add_argument("--design", choices=DESIGNS, default="grid", help="default: grid")
    p.add_argument(
        "--samples", type=_positive_int, default=None, metavar="N", help="points (random, lhs)"
    )
    p.add_argument(
        "--design-seed", type=_nonnegative_int, default=0, metavar="S", help="seed (random, lhs)"
    )
    p.add_argument(
        "--seeds",
        type=_seeds,
        default=range(10),
        metavar="N|A:B",
        help="trials per scenario and point: N runs seeds 0..N-1, A:B seeds A..B-1 (default 10)",
    )
    p.add_argument(
        "--batch",
        type=_positive_int,
        default=DEFAULT_BATCH,
        metavar="N",
        help=f"trials per task (default {DEFAULT_BATCH})",
    )
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="output directory")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler", default=None, metavar="ADDRESS", help="an existing dask scheduler"
    )
    where.add_argument(
        "--workers",
        type=_nonnegative_int,
        default=None,
        metavar="N",
        help="local worker processes (default: one per core; 0: no dask, in this process)",
    )
    p.add_argument(
        "--resume", action="store_true", help="keep DIR's finished tasks, run the others"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Plan, check and run the sweep; 0 when it ran (whatever its rates), 2 on a problem
    found before it started, 1 when some task failed."""
    from formation_control.cli.reproduce import check_writable
    from formation_control.sweep import make_plan, parse_param, problems, resolve_all
    from formation_control.sweep.results import ManifestMismatch
    from formation_control.sweep.runner import run_sweep

    try:
        sources = resolve_all(args.files)
        params = [parse_param(t) for t in args.param]
        plan = make_plan(
            sources,
            params,
            args.seeds,
            args.design,
            args.samples,
            args.design_seed,
            args.batch,
            dict(args.set),
        )
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    found = problems(plan)
    if found:
        for line in found:
            print(f"{PROG}: error: {line}", file=sys.stderr)
        return 2
    out: Path = args.out
    check_writable(out)
    try:
        done = run_sweep(
            plan,
            out,
            scheduler=args.scheduler,
            workers=args.workers,
            resume=args.resume,
            progress=not args.quiet,
        )
    except ManifestMismatch as exc:
        raise CLIError(str(exc)) from None
    except ValueError as exc:  # e.g. the scheduler cannot be reached
        raise CLIError(str(exc)) from None
    except OSError as exc:
        raise CLIError(f"cannot write outputs to {str(out)!r}: {exc}") from None
    text = (out / "summary.md").read_text()
    head = text.split("## Every point")[0].split("## Success rate")[0]
    print(head.strip())
    print(f"\nwrote {out / 'results.parquet'}, {out / 'summary.md'} and the plots into {out}")
    sys.stdout.flush()
    return 1 if done.failed_tasks else 0
