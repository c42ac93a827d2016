"""``formation init NAME [DEST]``: copy built-in scenario NAME to start a file from.

DEST defaults to ``NAME.yaml`` in the current directory; a directory DEST receives
``DEST/NAME.yaml``.  An existing file is never overwritten.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from formation_control.cli.errors import CLIError


def add_parser(sub: Any) -> None:
    """Register the ``init`` verb on the subparsers action ``sub``."""
    p = sub.add_parser(
        "init",
        help="copy a built-in scenario to start your own",
        description="Copy built-in scenario NAME (see formation scenarios) to DEST "
        "(default NAME.yaml; a directory gets DEST/NAME.yaml). Refuses to overwrite a file.",
    )
    p.add_argument("name", metavar="NAME", help="built-in scenario")
    p.add_argument("dest", nargs="?", type=Path, default=None, metavar="DEST", help="target")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the copy; returns 0."""
    from formation_control.scenario.library import builtin_names, builtin_text, unknown_builtin

    name: str = args.name
    if name not in builtin_names():
        raise CLIError(unknown_builtin(name))
    dest: Path = args.dest if args.dest is not None else Path(f"{name}.yaml")
    if dest.is_dir():
        dest = dest / f"{name}.yaml"
    try:
        with dest.open("x", encoding="utf-8") as fh:
            fh.write(builtin_text(name))
    except FileExistsError:
        raise CLIError(
            f"{dest}: already exists; not overwriting it (choose another DEST)"
        ) from None
    except OSError as exc:
        raise CLIError(f"{dest}: cannot write: {exc.strerror or exc}") from None
    print(f"wrote {dest} (from built-in {name!r}); run it with: formation run {dest} --out DIR")
    return 0
