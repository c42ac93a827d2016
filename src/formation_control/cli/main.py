"""Entry point of the ``formation`` command: argument parsing and error handling.

Every verb lives in its own module with ``add_parser(subparsers)`` (registering its
arguments and setting ``func``) and a ``run(args) -> int``.  Every failure prints one
line ``formation: error: ...`` on stderr, without a traceback: a user's mistake
(arguments, scenario files, an output directory that cannot be used: :class:`CLIError`)
exits with status 2; a failure while running (:class:`RunFailure`: outputs that cannot be
written, an exhausted machine, a bug) with status 1. ``--debug`` (anywhere on the line)
adds the full traceback.
"""

from __future__ import annotations

import os
import sys
import traceback
from collections.abc import Sequence

from formation_control import __version__
from formation_control.cli.errors import PROG, CLIError, Parser, UsageError

DEBUG = "--debug"


def _fail(message: str, status: int = 2) -> int:
    first = message.strip().splitlines()[0] if message.strip() else "unknown error"
    print(f"{PROG}: error: {first}", file=sys.stderr)
    return status


def _unexpected(exc: BaseException) -> str:
    """The one line for an exception no verb expected."""
    if isinstance(exc, MemoryError):
        return "out of memory (the run needs more than this machine has)"
    text = str(exc).strip().splitlines()
    what = f"{type(exc).__name__}: {text[0][:300]}" if text else type(exc).__name__
    return f"internal error: {what} (run with {DEBUG} for the traceback)"


def _drop_stdout() -> None:
    """Points stdout at /dev/null, so that flushing it at exit raises no second
    BrokenPipeError (the recipe of Python's signal documentation)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no file descriptor behind stdout
        pass


# verb -> the module registering it, in the order of ``formation --help``
VERB_MODULES = {
    "run": "run",
    "validate": "validate",
    "reproduce": "reproduce",
    "scenarios": "scenarios",
    "init": "init",
    "schema": "schema_cmd",
    "params": "params_cmd",
    "bench": "bench",
    "control": "runtime_cmd",
    "robot": "runtime_cmd",
    "launch": "runtime_cmd",
    "sweep": "sweep",
}


def build_parser(verb: str | None = None) -> Parser:
    """The full ``formation`` parser with every verb registered, or, for a known ``verb``,
    with only the module registering it (a robot process does not import the sweep's or
    the benchmarks' modules to parse its command line)."""
    import importlib

    names = list(dict.fromkeys(VERB_MODULES.values()))
    if verb in VERB_MODULES:
        names = [VERB_MODULES[verb]]
    parser = Parser(
        prog=PROG,
        description="Leader-follower formation control of differential-drive robots "
        "(He & Lou's multi-input feedback controller): simulations and reports.",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    parser.add_argument(
        DEBUG, action="store_true", help="print the full traceback of a failure (any position)"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for name in names:
        importlib.import_module(f"formation_control.cli.{name}").add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``formation`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    from formation_control.control.heap import keep_freed_memory

    keep_freed_memory()  # an application's choice: a tick's arrays reuse the last's pages
    words = list(sys.argv[1:] if argv is None else argv)
    cut = words.index("--") if "--" in words else len(words)
    debug = DEBUG in words[:cut]
    words = [w for k, w in enumerate(words) if k >= cut or w != DEBUG]
    parser = build_parser(words[0] if words else None)
    try:
        args = parser.parse_args(words)
    except UsageError as exc:
        return _fail(str(exc))
    except SystemExit as exc:  # --help, --version
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    if getattr(args, "func", None) is None:
        return _fail(
            "a command is required (run, validate, reproduce, scenarios, init, schema, params,"
            " bench, sweep, control, robot, launch);"
            " see formation --help"
        )
    try:
        return int(args.func(args))
    except CLIError as exc:
        if debug:
            traceback.print_exc()
        return _fail(str(exc), exc.status)
    except KeyboardInterrupt:
        print(f"\n{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader left (``formation params | head``): stop quietly
        _drop_stdout()
        return 141  # 128 + SIGPIPE, as a shell reports a command a pipe killed
    except Exception as exc:  # a failure no verb expected: one line, or the traceback
        if debug:
            traceback.print_exc()
        return _fail(_unexpected(exc), 1)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
