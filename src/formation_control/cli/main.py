"""Entry point of the ``formation`` command: argument parsing and error handling.

Every verb lives in its own module with ``add_parser(subparsers)`` (registering its
arguments and setting ``func``) and a ``run(args) -> int``.  User errors print one line
``formation: error: ...`` on stderr and exit with status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import NoReturn

from formation_control import __version__

PROG = "formation"


class CLIError(Exception):
    """A user error found while running a verb (bad input, unwritable output, ...)."""


class _UsageError(Exception):
    """Raised by the parser instead of printing the usage and exiting."""


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors become one-line messages (see :func:`main`)."""

    def error(self, message: str) -> NoReturn:
        raise _UsageError(message)


def _fail(message: str) -> int:
    first = message.strip().splitlines()[0] if message.strip() else "unknown error"
    print(f"{PROG}: error: {first}", file=sys.stderr)
    return 2


def build_parser() -> Parser:
    """The full ``formation`` parser with every verb registered."""
    from formation_control.cli import (
        bench,
        init,
        params_cmd,
        reproduce,
        run,
        scenarios,
        schema_cmd,
        sweep,
        validate,
    )

    parser = Parser(
        prog=PROG,
        description="Leader-follower formation control of differential-drive robots "
        "(He & Lou's multi-input feedback controller): simulations and reports.",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    run.add_parser(sub)
    validate.add_parser(sub)
    reproduce.add_parser(sub)
    scenarios.add_parser(sub)
    init.add_parser(sub)
    schema_cmd.add_parser(sub)
    params_cmd.add_parser(sub)
    bench.add_parser(sub)
    sweep.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``formation`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    from formation_control.control.heap import keep_freed_memory

    keep_freed_memory()  # an application's choice: a tick's arrays reuse the last's pages
    parser = build_parser()
    try:
        args = parser.parse_args(list(argv) if argv is not None else None)
    except _UsageError as exc:
        return _fail(str(exc))
    except SystemExit as exc:  # --help, --version
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    if getattr(args, "func", None) is None:
        return _fail(
            "a command is required (run, validate, reproduce, scenarios, init, schema, params,"
            " bench, sweep);"
            " see formation --help"
        )
    try:
        return int(args.func(args))
    except CLIError as exc:
        return _fail(str(exc))
    except KeyboardInterrupt:
        print(f"\n{PROG}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
