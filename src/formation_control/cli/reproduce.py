"""``formation reproduce {entity|simulation|all} --out DIR``: run the paper's experiments,
write their outputs into ``DIR/<experiment>/`` and print a summary paragraph each."""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from formation_control.cli.errors import PROG, CLIError, RunFailure
from formation_control.cli.progress import Progress

__all__ = [
    "Progress",
    "add_parser",
    "check_writable",
    "int_at_least",
    "nonnegative_int",
    "out_dir",
    "run",
]

# Keep the parser cheap: the experiments and the simulator are imported only to run.
EXPERIMENT_NAMES = ("entity", "simulation")
CONTROLLERS = ("paper", "default")


def int_at_least(low: int, word: str, high: int | None = None) -> Callable[[str], int]:
    """An argparse type: an integer >= ``low`` (and <= ``high``), described as ``word``
    in the error."""

    def parse(text: str) -> int:
        try:
            value = int(text) if len(text) <= 30 else None
        except ValueError:
            value = None
        if value is None:
            shown = text if len(text) <= 40 else text[:37] + "..."
            raise argparse.ArgumentTypeError(f"expected a {word} integer, got {shown!r}")
        if value < low:
            raise argparse.ArgumentTypeError(f"expected a {word} integer, got {value}")
        if high is not None and value > high:
            raise argparse.ArgumentTypeError(f"expected an integer of at most {high}, got {value}")
        return value

    return parse


nonnegative_int = int_at_least(0, "non-negative")
"""argparse type of a seed: an integer >= 0."""


def out_dir(text: str) -> Path:
    """argparse type of ``--out``: a directory name (an empty one is refused, not taken
    for the current directory)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a directory name, got {text!r}")
    return Path(text)


def add_parser(sub: Any) -> None:
    """Register the ``reproduce`` verb on the subparsers action ``sub``."""
    p = sub.add_parser(
        "reproduce",
        help="run the paper's experiments and write tables, figures and raw data",
        description="Run the paper's experiments (entity: Table 1; simulation: Fig. 1) and "
        "write summary.json, table1.csv/.md, trajectory.npz, trajectory.parquet, "
        "trajectory.png and errors.png into OUT/<experiment>/. The experiments are the "
        "built-in scenario files of the same names (see formation init).",
    )
    p.add_argument("experiment", choices=[*EXPERIMENT_NAMES, "all"], help="which experiment")
    p.add_argument("--out", required=True, type=out_dir, metavar="DIR", help="output directory")
    p.add_argument("--controller", choices=CONTROLLERS, default="default", help="controller preset")
    p.add_argument(
        "--seed", type=nonnegative_int, default=0, metavar="N", help="random seed (>= 0)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress output on stderr")
    p.set_defaults(func=run)


def check_writable(path: Path) -> None:
    """CLIError unless ``path`` is (or can be made) a writable directory."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise CLIError(f"cannot write to output directory {str(path)!r}: {reason}") from None


def check_parquet(wanted: bool | None, quiet: bool) -> None:
    """Before a run: CLIError when ``outputs.parquet: true`` asks for Parquet without
    pyarrow; a one-line note on stderr (unless ``quiet``) when the default leaves it out."""
    from formation_control.outputs import parquet_table

    if wanted is False or parquet_table.available():
        return
    if wanted:
        raise CLIError(f"outputs.parquet: {parquet_table.MISSING}")
    if not quiet:
        print(
            f"{PROG}: note: no trajectory.parquet (pyarrow is not installed: pip install "
            "'formation-control[parquet]')",
            file=sys.stderr,
        )


def _fmt_m(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.3f} m"


STEADY_LISTED = 10
"""Robots whose steady-state errors the paragraph lists one by one (more: the largest)."""


def summary_paragraph(summary: dict[str, Any], outdir: Path) -> str:
    """One paragraph describing a run's summary (see ``metrics.summarize``)."""
    coll = summary["collision_steps"]
    clear = summary["min_clearance_m"]
    errs = summary["tracking_error_mm"]
    steady = [errs[k]["steady_mean"] for k in sorted(errs, key=int)]
    steady_txt = (
        " / ".join("-" if v is None else f"{v:.1f}" for v in steady)
        + f" mm (robots 1-{len(steady)})"
    )
    if len(steady) > STEADY_LISTED:  # a large fleet: the largest, not one value a robot
        known = [v for v in steady if v is not None]
        steady_txt = (
            f"at most {max(known):.1f} mm over {len(steady)} robots"
            if known
            else f"- (no steady-state window; {len(steady)} robots)"
        )
    worst = max((errs[k]["max"] or 0.0) for k in errs) if errs else 0.0
    rec = summary["recovery_s"]
    thr = summary["recovery_threshold_mm"]
    rec_txt = (
        f"the formation was back below {thr:.0f} mm {rec:.2f} s after passing the obstacle"
        if rec is not None
        else f"the formation did not get back below {thr:.0f} mm after the obstacle (or met none)"
    )
    return (
        f"{summary['experiment']} (controller {summary['controller']}, noise "
        f"{summary['noise']}, seed {summary['seed']}, {summary['duration_s']:.1f} s): "
        f"{coll['robot_robot']} robot-robot and {coll['robot_obstacle']} robot-obstacle "
        f"collision steps; minimum clearance {_fmt_m(clear['robot_robot'])} robot-robot, "
        f"{_fmt_m(clear['robot_obstacle'])} robot-obstacle. Steady-state error "
        f"{steady_txt}, worst {worst:.1f} mm; {rec_txt}. "
        f"{summary['deadlock_events']} deadlock events, {summary['feedback_activations']} "
        f"feedback activations, {summary['limit_violations']} limit violations. "
        f"{_arrival_sentence(summary)} Outputs in {outdir}."
    )


def _arrival_sentence(summary: dict[str, Any]) -> str:
    """``"Arrived at 23.40 s."`` or ``"Did not arrive: robots 1, 3 stalled."``."""
    text = str(summary.get("verdict", ""))
    if not text:
        return ""
    if summary.get("arrived") and summary.get("arrival_s") is not None:
        text += f" at {summary['arrival_s']:.2f} s"
    return text[0].upper() + text[1:] + "."


def check_failure(summary: dict[str, Any]) -> str | None:
    """Why a run fails ``--check`` (it collided or did not arrive), on one line; None when
    it passes."""
    why = []
    coll = summary["collision_steps"]
    if sum(coll.values()):
        why.append(
            f"{coll['robot_robot']} robot-robot and {coll['robot_obstacle']} robot-obstacle "
            "collision steps"
        )
    if not summary.get("arrived", False):
        why.append(str(summary.get("verdict") or "did not arrive"))
    return "; ".join(why) or None


def run(args: argparse.Namespace) -> int:
    """Run the selected experiment(s) from their built-in scenario files; returns 0."""
    from formation_control.outputs.write_run import Outputs, simulate_and_write
    from formation_control.scenario import ScenarioError, load_builtin
    from formation_control.scenario.controllers import CONTROLLERS, controller_spec

    names = list(EXPERIMENT_NAMES) if args.experiment == "all" else [args.experiment]
    unknown = [n for n in names if n not in EXPERIMENT_NAMES]
    if unknown:
        raise CLIError(
            f"unknown experiment {unknown[0]!r}; expected one of: "
            f"{', '.join(sorted(EXPERIMENT_NAMES))}, all"
        )
    if args.controller not in CONTROLLERS:
        known = ", ".join(sorted(CONTROLLERS))
        raise CLIError(f"unknown controller preset {args.controller!r}; expected one of: {known}")
    out_root: Path = args.out
    check_writable(out_root)
    for name in names:
        check_writable(out_root / name)

    live = bool(getattr(sys.stderr, "isatty", lambda: False)())
    check_parquet(None, args.quiet)
    for i, name in enumerate(names):
        try:
            scenario, setup, params, _ = load_builtin(
                name, controller=controller_spec(args.controller)
            )
        except ScenarioError as exc:  # pragma: no cover - the built-ins are tested
            raise CLIError(exc.summary()) from None
        prog = Progress(name, setup.duration, sys.stderr, quiet=args.quiet, live=live)
        outdir = out_root / name
        try:
            done = simulate_and_write(
                setup,
                params,
                args.seed,
                outdir,
                controller=args.controller,
                outputs=Outputs(**scenario.outputs.model_dump()),
                progress=prog,
            )
        except OSError as exc:
            raise RunFailure(f"cannot write outputs to {str(outdir)!r}: {exc}") from None
        if i:
            print()
        print(summary_paragraph(done.summary, outdir))
        sys.stdout.flush()
    return 0
