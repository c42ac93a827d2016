"""Reading a scenario file's YAML strictly: what the text says, never a guess.

* **YAML 1.2 core scalars, decimal only.** A plain scalar is ``null`` (``~``, ``null``,
  empty), a boolean (``true`` / ``false`` in lower, title or upper case), a decimal
  integer (``-12``, no leading zero), a float (``0.5``, ``.5``, ``1e-3``, ``1.0e9``,
  ``.inf``, ``.nan``) or else a string. The YAML 1.1 forms PyYAML reads by default are
  strings here: ``yes`` / ``off`` are not booleans, ``010`` is not 8, ``0x3`` is not 3,
  ``1:20`` is not 80, and no date becomes a timestamp. Quoted scalars are strings.
  Keys are always strings (``1: a`` has the key ``"1"``).
* **No aliases, no explicit tags.** ``*name`` and ``!!int`` are refused with their
  line (a file is data to validate, not a program that builds itself).
* **Bounds:** at most :data:`MAX_BYTES` of text (a longer file, or ``/dev/zero``, is
  refused after reading that much), :data:`MAX_DEPTH` levels of nesting,
  :data:`MAX_VALUES` values, keys of :data:`MAX_KEY_CHARS` characters and integers of
  :data:`MAX_DIGITS` digits.
* Control characters are refused with their line and column.

:func:`read_source` gives the text of a file (or the text itself); :func:`compose`
turns it into ``(data, lines, duplicates)`` where ``lines`` maps every key path to the
line it starts on. Every refusal is a :class:`~.errors.ScenarioError` of one located
:class:`~.errors.Problem`. :class:`CoreDumper` writes YAML that reads back the same.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml
from yaml.resolver import BaseResolver

from formation_control.scenario.errors import Path_, Problem, ScenarioError, clip

__all__ = [
    "MAX_BYTES",
    "MAX_DEPTH",
    "MAX_DIGITS",
    "MAX_KEY_CHARS",
    "MAX_VALUES",
    "CoreDumper",
    "compose",
    "read_source",
]

MAX_BYTES = 1 << 20
"""Largest scenario file read, bytes (1 MiB; the built-ins are 1-6 kB)."""
MAX_DEPTH = 32
"""Deepest nesting of mappings and lists (a scenario needs 6)."""
MAX_VALUES = 200_000
"""Most scalars, mappings and lists in one file."""
MAX_KEY_CHARS = 100
"""Longest key (the longest a scenario knows has 21 characters)."""
MAX_DIGITS = 30
"""Most digits of an integer (every count a scenario takes has far fewer)."""

_NON_PRINTABLE = re.compile(
    "[^\x09\x0a\x0d\x20-\x7e\x85\xa0-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]"
)
_INT = "tag:yaml.org,2002:int"
_FLOAT = "tag:yaml.org,2002:float"
_BOOL = "tag:yaml.org,2002:bool"
_NULL = "tag:yaml.org,2002:null"
_STR = "tag:yaml.org,2002:str"


class CoreResolver(BaseResolver):
    """Implicit types of plain scalars: YAML 1.2's core schema in decimal only."""


CoreResolver.add_implicit_resolver(
    _BOOL, re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)
CoreResolver.add_implicit_resolver(
    _INT, re.compile(r"^[-+]?(?:0|[1-9][0-9]*)$"), list("-+0123456789")
)
CoreResolver.add_implicit_resolver(
    _FLOAT,
    re.compile(
        r"^(?:[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"
        r"|[-+]?[0-9]+[eE][-+]?[0-9]+"
        r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"
    ),
    list("-+0123456789."),
)
CoreResolver.add_implicit_resolver(
    _NULL, re.compile(r"^(?:~|null|Null|NULL|)$"), ["~", "n", "N", ""]
)
_RESOLVER = CoreResolver()


class CoreDumper(yaml.SafeDumper):
    """``yaml.dump(..., Dumper=CoreDumper)``: safe YAML whose strings are quoted wherever
    :func:`compose` would read them as something else, and without aliases (a value
    that appears twice is written out twice)."""

    yaml_implicit_resolvers = CoreResolver.yaml_implicit_resolvers

    def ignore_aliases(self, data: Any) -> bool:
        return True


# ------------------------------------------------------------------------- the text


def _size(n: int) -> str:
    return f"{n / (1 << 20):.0f} MiB" if n >= 1 << 20 else f"{n / 1024:.0f} kB"


def read_source(source: str | Path) -> tuple[str, str | None]:
    """``(text, file name)`` of a scenario: a ``str`` holding a newline is the text
    itself (file None), anything else names a file, of which at most MAX_BYTES + 1 bytes
    are read. ScenarioError (one line) for an unreadable, oversized or non-UTF-8 file."""
    if isinstance(source, str) and "\n" in source:
        if len(source) > MAX_BYTES:
            raise ScenarioError(
                [Problem((), f"expected at most {_size(MAX_BYTES)} of text, got more")]
            )
        return source, None
    name = str(source)
    try:
        with Path(source).open("rb") as fh:
            raw = fh.read(MAX_BYTES + 1)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise ScenarioError([Problem((), f"cannot read the file: {reason}", name)]) from None
    if len(raw) > MAX_BYTES:
        raise ScenarioError(
            [Problem((), f"expected a file of at most {_size(MAX_BYTES)}, got a larger one", name)]
        )
    try:
        return raw.decode("utf-8"), name
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        byte = raw[exc.start]
        raise ScenarioError(
            [Problem((), f"cannot read the file: not UTF-8 text (byte 0x{byte:02x})", name, line)]
        ) from None


def _control_character(text: str, file: str | None) -> None:
    """ScenarioError at the first character YAML does not allow, if any."""
    bad = _NON_PRINTABLE.search(text)
    if bad is None:
        return
    start = bad.start()
    line = text.count("\n", 0, start) + 1
    column = start - (text.rfind("\n", 0, start) + 1) + 1
    code = f"U+{ord(bad.group()):04X}"
    raise ScenarioError(
        [
            Problem(
                (),
                f"expected printable text, got the control character {code} (column {column})",
                file,
                line,
            )
        ]
    )


# ---------------------------------------------------------------------------- events


class _Refused(Exception):
    """One problem that stops the reading."""

    def __init__(self, path: Path_, message: str, line: int) -> None:
        super().__init__(message)
        self.problem = Problem(path, message, line=line)


def _line(event: yaml.Event) -> int:
    return int(event.start_mark.line) + 1


def _scalar(event: yaml.ScalarEvent, path: Path_) -> Any:
    """The value of a scalar event (see the module docstring)."""
    text: str = event.value
    if not event.implicit[0]:  # quoted, literal or folded: a string
        return text
    tag = _RESOLVER.resolve(yaml.ScalarNode, text, (True, False))
    if tag == _STR:
        return text
    if tag == _NULL:
        return None
    if tag == _BOOL:
        return text.lower() == "true"
    if tag == _INT:
        digits = len(text.lstrip("+-"))
        if digits > MAX_DIGITS:
            raise _Refused(
                path,
                f"expected an integer of at most {MAX_DIGITS} digits, got one of {digits}",
                _line(event),
            )
        return int(text)
    low = text.lower()
    if low.endswith("inf"):
        return float("-inf") if low.startswith("-") else float("inf")
    if low.endswith("nan"):
        return float("nan")
    return float(text)


def _check_tag(event: yaml.Event, path: Path_) -> None:
    tag = getattr(event, "tag", None)
    if tag not in (None, "!"):
        shown = clip(tag.replace("tag:yaml.org,2002:", "!!"), 40)
        raise _Refused(
            path, f"expected a plain value, got the tag {shown} (tags are not read)", _line(event)
        )


class _Frame:
    """An open mapping or list, its key path, and (mappings) the key awaiting a value."""

    __slots__ = ("container", "key", "path")

    def __init__(self, container: dict[str, Any] | list[Any], path: Path_) -> None:
        self.container = container
        self.path = path
        self.key: str | None = None


def _events(text: str) -> Any:
    loader_cls = yaml.CSafeLoader if getattr(yaml, "__with_libyaml__", False) else yaml.SafeLoader
    return yaml.parse(text, Loader=loader_cls)


def _build(text: str) -> tuple[Any, dict[Path_, int], list[Problem]]:
    """Compose the events of ``text`` into plain data without recursion (see
    :func:`compose`); raises _Refused or yaml.YAMLError."""
    lines: dict[Path_, int] = {}
    dups: list[Problem] = []
    stack: list[_Frame] = []
    root: Any = None
    have_root = False
    documents = 0
    values = 0

    def place(value: Any, event: yaml.Event) -> Path_ | None:
        """Attach a finished value (or a collection just opened) to its parent; the path
        it got (None when it was a mapping key)."""
        nonlocal root, have_root
        if not stack:
            root, have_root = value, True
            lines.setdefault((), _line(event))
            return ()
        top = stack[-1]
        if isinstance(top.container, dict):
            if top.key is None:
                raise AssertionError("a mapping value without a key")  # pragma: no cover
            key, top.key = top.key, None
            top.container[key] = value
            return (*top.path, key)
        top.container.append(value)
        sub = (*top.path, len(top.container) - 1)
        lines.setdefault(sub, _line(event))
        return sub

    def child_path() -> Path_:
        if not stack:
            return ()
        top = stack[-1]
        if isinstance(top.container, dict):
            return (*top.path, top.key if top.key is not None else "")
        return (*top.path, len(top.container))

    for event in _events(text):
        if isinstance(event, yaml.DocumentStartEvent):
            documents += 1
            if documents > 1:
                raise _Refused((), "expected one YAML document, got a second one", _line(event))
            continue
        if isinstance(event, yaml.StreamStartEvent | yaml.StreamEndEvent | yaml.DocumentEndEvent):
            continue
        if isinstance(event, yaml.MappingEndEvent | yaml.SequenceEndEvent):
            stack.pop()
            continue
        values += 1
        if values > MAX_VALUES:
            raise _Refused(
                child_path(), f"expected at most {MAX_VALUES} values in a file, got more",
                _line(event),
            )  # fmt: skip
        if isinstance(event, yaml.AliasEvent):
            raise _Refused(
                child_path(),
                f"expected a value, got the alias *{clip(str(event.anchor), 40)} "
                "(aliases are not read: write the value out)",
                _line(event),
            )
        top = stack[-1] if stack else None
        wants_key = top is not None and isinstance(top.container, dict) and top.key is None
        if wants_key:
            assert top is not None
            if not isinstance(event, yaml.ScalarEvent):
                kind = "a mapping" if isinstance(event, yaml.MappingStartEvent) else "a list"
                raise _Refused(top.path, f"expected a key, got {kind} as a key", _line(event))
            key = str(event.value)
            if len(key) > MAX_KEY_CHARS:
                raise _Refused(
                    (*top.path, key),
                    f"expected a key of at most {MAX_KEY_CHARS} characters, got one of {len(key)}",
                    _line(event),
                )
            sub = (*top.path, key)
            if sub in lines:
                dups.append(
                    Problem(
                        sub,
                        f"expected each key once, got it again (first on line {lines[sub]})",
                        line=_line(event),
                    )
                )
            else:
                lines[sub] = _line(event)
            top.key = key
            continue
        path = child_path()
        _check_tag(event, path)
        if isinstance(event, yaml.ScalarEvent):
            place(_scalar(event, path), event)
            continue
        if len(stack) >= MAX_DEPTH:
            raise _Refused(
                path, f"expected at most {MAX_DEPTH} levels of nesting, got more", _line(event)
            )
        container: dict[str, Any] | list[Any] = (
            {} if isinstance(event, yaml.MappingStartEvent) else []
        )
        at = place(container, event)
        stack.append(_Frame(container, at if at is not None else path))
    return (root if have_root else None), lines, dups


def _yaml_problem(exc: yaml.YAMLError, file: str | None) -> Problem:
    if isinstance(exc, yaml.MarkedYAMLError):
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        column = f" (column {mark.column + 1})" if mark is not None else ""
        what = exc.problem or exc.context or "syntax error"
        if exc.problem and exc.context and exc.context_mark is not None:
            what += f", {exc.context} that starts on line {exc.context_mark.line + 1}"
        return Problem((), f"invalid YAML{column}: {clip(what, 200)}", file, line)
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return Problem((), f"invalid YAML: {clip(first, 200)}", file)


def compose(text: str, file: str | None) -> tuple[Any, dict[Path_, int], list[Problem]]:
    """``(data, lines, duplicate-key problems)`` of scenario text.

    ``data`` is plain dicts, lists and scalars (None for an empty text); ``lines`` the
    1-based line of every key path (the root included); the duplicates are located
    problems (the later value is the one kept). Raises ScenarioError for anything the
    module docstring refuses, and for a YAML syntax error.
    """
    _control_character(text, file)
    try:
        return _build(text)
    except _Refused as stop:
        raise ScenarioError([stop.problem.located(file, stop.problem.line)]) from None
    except yaml.YAMLError as exc:
        raise ScenarioError([_yaml_problem(exc, file)]) from None
