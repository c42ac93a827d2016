"""What every verb shares: the program's name, the two failures a verb raises (a user's
mistake, exit status 2; a failure while running, status 1) and the argument parser whose
errors become one-line messages. Verbs import this module, never :mod:`.main`, which
loads the verbs."""

from __future__ import annotations

import argparse
from typing import NoReturn

PROG = "formation"


class CLIError(Exception):
    """A user error found while running a verb (bad input, unwritable output, ...):
    exit status 2."""

    status = 2


class RunFailure(CLIError):
    """A failure while running that is not the user's input (a write that failed half
    way, ...): exit status 1."""

    status = 1


class UsageError(Exception):
    """Raised by the parser instead of printing the usage and exiting."""


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors become one-line messages (see :func:`main`)."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)
