"""``formation run FILE --out DIR [--seed N] [--animate] [--record [--ros-distro NAME]]
[--force] [--quiet] [--check]``: run a scenario file and write summary.json, table1.csv/.md,
trajectory.npz/.parquet, trajectory.png and errors.png into DIR (what the file's
``outputs:`` asks for), then, on request, a rosbag (with the message definitions of
ROS 2 ``NAME``, default kilted) and an animation. ``--check`` exits with status 1 when the
run collided or did not arrive (summary.json's ``arrived``), saying why on one line.

A DIR that holds the results of an earlier run (any of :func:`result_names`) is refused
unless ``--force`` is given, which removes them first: the directory then holds this
run's files only. Other files in DIR are left alone."""

from __future__ import annotations

import argparse
import importlib
import shutil
import sys
from pathlib import Path
from typing import Any

from formation_control.cli.errors import PROG, CLIError, RunFailure
from formation_control.cli.reproduce import (
    check_failure,
    check_parquet,
    check_writable,
    nonnegative_int,
    out_dir,
    summary_paragraph,
)

EXTRAS = {
    "record": ("formation_control.record.rosbag", "write_rosbag", "rosbag"),
    "animate": ("formation_control.viz.animate", "animate", "animation.mp4"),
}


def add_parser(sub: Any) -> None:
    """Register the ``run`` verb on the subparsers action ``sub``."""
    p = sub.add_parser(
        "run",
        help="run a scenario file and write its results",
        description="Run the scenario in FILE (see formation scenarios / formation init) and "
        "write summary.json, table1.csv/.md, trajectory.npz, trajectory.parquet, "
        "trajectory.png and errors.png into DIR.",
    )
    p.add_argument("file", type=Path, metavar="FILE", help="scenario file (YAML)")
    p.add_argument("--out", required=True, type=out_dir, metavar="DIR", help="output directory")
    p.add_argument(
        "--seed", type=nonnegative_int, default=None, metavar="N", help="seed (default: file's)"
    )
    p.add_argument("--animate", action="store_true", help="also write DIR/animation.mp4")
    add_record_arguments(p)
    p.add_argument(
        "--force",
        action="store_true",
        help="DIR holds results of an earlier run: remove them, then write this run's",
    )
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no progress output, notes or warnings on stderr (errors still print)",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="exit with status 1 when the run collided or did not arrive (one line says why)",
    )
    p.set_defaults(func=run)


def ros_distro(text: str) -> str:
    """An argparse type: the name of a ROS 2 distro the recorder knows."""
    try:
        from formation_control.record.distro import check_distro
    except ImportError:  # the record step reports the missing extra
        return text
    try:
        return check_distro(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_record_arguments(p: Any) -> None:
    """``--record`` and ``--ros-distro`` (of ``run`` and ``launch``)."""
    p.add_argument("--record", action="store_true", help="also write a rosbag into DIR/rosbag")
    p.add_argument(
        "--ros-distro",
        type=ros_distro,
        default=None,
        metavar="NAME",
        help="message definitions of the rosbag: kilted (default), jazzy or humble",
    )


def record_options(args: argparse.Namespace) -> dict[str, Any]:
    """The keyword arguments of the rosbag writer; CLIError for ``--ros-distro`` without
    ``--record``."""
    distro = getattr(args, "ros_distro", None)
    if distro is None:
        return {}
    if not args.record:
        raise CLIError("--ros-distro sets the rosbag's message definitions: add --record")
    return {"distro": distro}


def result_names() -> tuple[str, ...]:
    """Every file (and the rosbag directory) ``formation run`` may write into DIR."""
    from formation_control.outputs.run_files import OUTPUT_FILES

    extras = tuple(target for _, _, target in EXTRAS.values())
    return (*OUTPUT_FILES, "trajectory.parquet", *extras, "animation.gif")


def earlier_results(out: Path) -> list[str]:
    """The names of :func:`result_names` present in ``out``."""
    return [name for name in result_names() if (out / name).exists()]


def clear_results(out: Path) -> None:
    """Remove an earlier run's results from ``out`` (and temporary files a killed run left
    beside them); OSError when one cannot be removed."""
    from formation_control.outputs.atomic import TEMP_GLOB

    names = result_names()
    for name in names:
        path = out / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        elif path.exists() or path.is_symlink():
            path.unlink()
    for left in out.glob(TEMP_GLOB):
        if not any(left.name.startswith(f".{name}.tmp-") for name in names):
            continue
        if left.is_dir():
            shutil.rmtree(left)
        else:
            left.unlink()


def stderr_is_tty() -> bool:
    return bool(getattr(sys.stderr, "isatty", lambda: False)())


def run_extra(extra: str, setup: Any, result: Any, out: Path, **options: Any) -> str | None:
    """Write the ``record`` or ``animate`` output (``options``: the writer's keyword
    arguments); the error line when its optional dependencies are missing or it cannot
    be written (None when written)."""
    module_name, func_name, target = EXTRAS[extra]
    try:
        func = getattr(importlib.import_module(module_name), func_name)
    except (ImportError, AttributeError) as exc:
        return (
            f"--{extra} needs the optional '{extra}' dependencies: "
            f"pip install 'formation-control[{extra}]' ({exc})"
        )
    try:
        if extra == "animate":
            func(setup, result, out / target, **options)
        else:
            func(out / target, setup, result, **options)
    except (OSError, ValueError) as exc:  # e.g. a bag from an earlier run is in the way
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return f"--{extra}: cannot write {out / target}: {first}"
    return None


def run(args: argparse.Namespace) -> int:
    """Run the scenario; 0, or 2 when a requested extra could not be written, else 1 when
    ``--check`` finds that it collided or did not arrive."""
    from formation_control.cli.progress import Progress
    from formation_control.cli.validate import print_warnings
    from formation_control.outputs.write_run import Outputs, simulate_and_write
    from formation_control.scenario import ScenarioError, load, warnings_of

    record = record_options(args)
    try:
        scenario, setup, params, seed = load(args.file)
    except ScenarioError as exc:
        raise CLIError(exc.summary()) from None
    if args.seed is not None:
        seed = args.seed
    if not args.quiet:
        print_warnings(warnings_of(args.file, setup))
    check_parquet(scenario.outputs.parquet, args.quiet)
    out: Path = args.out
    check_writable(out)
    found = earlier_results(out)
    if found and not args.force:
        shown = ", ".join(found[:3]) + (", ..." if len(found) > 3 else "")
        raise CLIError(
            f"{str(out)!r} holds the results of an earlier run ({shown}); pass --force to "
            "replace them, or choose another --out"
        )
    if found:
        try:
            clear_results(out)
        except OSError as exc:
            raise CLIError(f"cannot remove the earlier results in {str(out)!r}: {exc}") from None
    prog = Progress(setup.name, setup.duration, sys.stderr, quiet=args.quiet, live=stderr_is_tty())
    try:
        done = simulate_and_write(
            setup,
            params,
            seed,
            out,
            controller=scenario.controller.type,
            outputs=Outputs(**scenario.outputs.model_dump()),
            progress=prog,
        )
    except OSError as exc:
        raise RunFailure(f"cannot write outputs to {str(out)!r}: {exc}") from None
    print(summary_paragraph(done.summary, out))
    sys.stdout.flush()
    status = 0
    for extra in ("record", "animate"):
        if getattr(args, extra):
            options = record if extra == "record" else {}
            problem = run_extra(extra, setup, done.result, out, **options)
            if problem:
                print(f"{PROG}: error: {problem}", file=sys.stderr)
                status = 2
    failed = check_failure(done.summary) if args.check else None
    if failed:
        print(f"{PROG}: check failed: {failed}", file=sys.stderr)
        status = status or 1
    return status
