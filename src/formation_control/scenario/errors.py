"""Problems found in a scenario file, and the exception that carries them.

A :class:`Problem` names *where* (the key path inside the file, and the file and line
once known) and *what* (a message of the form ``expected ..., got ...``).  Its
:meth:`~Problem.format` gives the one line the command line prints::

    FILE:LINE: key.path: expected ..., got ...
"""

from __future__ import annotations

from dataclasses import dataclass, replace

Path_ = tuple[str | int, ...]

KEY_CHARS = 40
"""A key longer than this is shortened in messages (its first characters and "...")."""
MESSAGE_CHARS = 300
"""A message longer than this is shortened (a value echoed back, say)."""


def clip(text: str, limit: int) -> str:
    """``text`` with at most ``limit`` characters: the start and "..." when longer; line
    breaks and other control characters shown escaped, so it stays on one line."""
    one = text.encode("unicode_escape").decode("ascii") if not text.isprintable() else text
    return one if len(one) <= limit else one[: max(limit - 3, 1)] + "..."


def dotted(path: Path_) -> str:
    """``("robots", "list", 1, "pose")`` -> ``"robots.list.1.pose"`` (long keys shortened
    to :data:`KEY_CHARS`)."""
    return ".".join(clip(str(p), KEY_CHARS) for p in path)


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a scenario.

    path : keys and list indices (0-based) from the top of the file to the culprit;
        empty for problems of the whole file (unreadable, not YAML).
    message : what was expected and what was found.
    file : the file as the user named it (None for text given directly).
    line : 1-based line of the culprit in the file, when known.
    """

    path: Path_
    message: str
    file: str | None = None
    line: int | None = None

    def format(self) -> str:
        """``FILE:LINE: key.path: message`` (the parts that are unknown left out)."""
        where = self.file or ""
        if self.line is not None:
            where = f"{where}:{self.line}" if where else f"line {self.line}"
        parts = [p for p in (where, dotted(self.path)) if p]
        return ": ".join([*parts, clip(self.message, MESSAGE_CHARS)])

    def located(self, file: str | None, line: int | None) -> Problem:
        """A copy with the file and line filled in."""
        return replace(self, file=file, line=line)


class ScenarioError(ValueError):
    """A scenario that cannot be used; ``problems`` lists every problem found (>= 1)."""

    def __init__(self, problems: list[Problem]) -> None:
        if not problems:
            raise ValueError("ScenarioError needs at least one problem")
        self.problems = list(problems)
        super().__init__(self.summary())

    def summary(self) -> str:
        """The first problem on one line, with a count of the others."""
        first = self.problems[0].format()
        more = len(self.problems) - 1
        if more:
            where = self.problems[0].file
            hint = f"formation validate {where}" if where else "formation validate"
            first += f" (and {more} more problem{'s' if more > 1 else ''}; see {hint})"
        return first
