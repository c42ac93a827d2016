"""``formation validate FILE...``: check scenario files; every problem on its own line
``formation: error: FILE:LINE: key.path: expected ..., got ...`` (exit 2), or
``FILE: ok`` after one line ``formation: warning: FILE:LINE: key.path: ...`` per warning
about its world (a narrow gap, a goal slot in an obstacle, a path through one: a run
goes ahead with them)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from formation_control.cli.errors import PROG


def add_parser(sub: Any) -> None:
    """Register the ``validate`` verb on the subparsers action ``sub``."""
    p = sub.add_parser(
        "validate",
        help="check scenario files and report every problem",
        description="Check each scenario FILE: the schema (unknown keys, types, ranges) and "
        "its consistency (slots per robot, robots starting on obstacles or on each other). "
        "Prints 'FILE: ok' or one line per problem; exit status 2 if any file has one. "
        "Warnings (a gap between obstacles narrower than the robot, a goal slot in an "
        "obstacle, a leader path through one) get a line each; they do not fail the file.",
    )
    p.add_argument("files", nargs="+", type=Path, metavar="FILE", help="scenario files")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Validate every file; 0 when all are fine (warnings or not), else 2."""
    from formation_control.scenario import review

    status = 0
    for path in args.files:
        found, warned = review(path)
        if found:
            status = 2
            for p in found:
                print(f"{PROG}: error: {p.format()}", file=sys.stderr)
        else:
            print_warnings(warned)
            print(f"{path}: ok")
    return status


def print_warnings(warned: list[Any]) -> None:
    """One line ``formation: warning: FILE:LINE: key.path: ...`` per warning, on stderr."""
    for w in warned:
        print(f"{PROG}: warning: {w.format()}", file=sys.stderr)
    sys.stderr.flush()
