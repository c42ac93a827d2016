"""Reading scenario files: YAML with line numbers, strict validation, readable errors.

``load_scenario(path_or_text)`` returns a validated
:class:`~formation_control.scenario.schema.Scenario`; :func:`load` also builds it;
:func:`problems` lists *every* problem of a file (what ``formation validate`` prints);
:func:`review` adds the warnings about its world (:mod:`.hazards`).
Each problem becomes one line ``FILE:LINE: key.path: expected ..., got ...``: the YAML
is composed into nodes first so that every key path has the line it starts on, and
pydantic's error locations are mapped back onto the file's keys (union tags removed,
misspelt keys matched against the keys allowed at that level).

``path_or_text``: a :class:`pathlib.Path`, or a ``str`` that is file text when it
contains a newline and a file name otherwise.
"""

from __future__ import annotations

import difflib
import json
import re
import types
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Union, get_args, get_origin

from pydantic import BaseModel, Tag, ValidationError
from pydantic.fields import FieldInfo
from pydantic_core import ErrorDetails

from formation_control.model import MOVED, ControllerParams
from formation_control.scenario.build import assemble
from formation_control.scenario.controllers import ControllerBase
from formation_control.scenario.errors import KEY_CHARS, Path_, Problem, ScenarioError, clip, dotted
from formation_control.scenario.fields import unit_of
from formation_control.scenario.hazards import hazards
from formation_control.scenario.registry import type_name
from formation_control.scenario.schema import Scenario
from formation_control.scenario.yamlread import CoreDumper, compose, read_source
from formation_control.sim.setup import Setup

__all__ = [
    "Source",
    "dump_scenario",
    "load",
    "load_scenario",
    "parse",
    "problems",
    "review",
    "warnings_of",
]


# ---------------------------------------------------------------------------- the source


@dataclass(frozen=True)
class Source:
    """A scenario's text: ``file`` as the user named it (None for text given directly)
    and ``lines``, the 1-based line on which each key path starts."""

    file: str | None
    lines: dict[Path_, int]

    def line(self, path: Path_) -> int | None:
        """Line of ``path`` or of its nearest ancestor in the file."""
        for k in range(len(path), -1, -1):
            found = self.lines.get(tuple(path[:k]))
            if found is not None:
                return found
        return None

    def locate(self, problem: Problem) -> Problem:
        """``problem`` with this file and its line."""
        line = problem.line if problem.line is not None else self.line(problem.path)
        return problem.located(self.file, line)


def parse(source: str | Path) -> tuple[Any, Source, list[Problem]]:
    """``(data, source, duplicate-key problems)`` of a scenario file or text, read
    strictly (:mod:`.yamlread`: YAML 1.2 core scalars, no aliases, bounded size, depth
    and key length).

    Raises ScenarioError (located) for an unreadable file or a YAML syntax error.  A
    file without a ``name:`` gets its stem as the name.
    """
    text, file = read_source(source)
    data, lines, dups = compose(text, file)
    src = Source(file, {(): 1, **lines})
    if isinstance(data, dict) and "name" not in data and file is not None:
        data["name"] = Path(file).stem
    return data, src, [src.locate(p) for p in dups]


# ------------------------------------------------------------- pydantic errors, readable


def _is_union(tp: Any) -> bool:
    return get_origin(_strip(tp)) in (Union, types.UnionType)


def _members(tp: Any) -> list[Any]:
    """The alternatives of a (possibly Annotated, Optional or nested) union, None removed;
    a member keeps its Annotated wrapper (it may carry a pydantic Tag)."""
    if not _is_union(tp):
        return [tp]
    out: list[Any] = []
    for m in get_args(_strip(tp)):
        if m is not type(None):
            out.extend(_members(m) if _is_union(m) else [m])
    return out


def _tag(member: Any) -> str | None:
    """The tag a union member answers to: a pydantic Tag or a model's ``type`` literal."""
    if get_origin(member) is Annotated:
        for meta in get_args(member)[1:]:
            if isinstance(meta, Tag):
                return meta.tag
        member = get_args(member)[0]
    if isinstance(member, type) and issubclass(member, BaseModel) and "type" in member.model_fields:
        try:
            return type_name(member)
        except TypeError:
            return None
    return None


def _strip(tp: Any) -> Any:
    while get_origin(tp) is Annotated:
        tp = get_args(tp)[0]
    return tp


@dataclass
class _Where:
    """Where a pydantic error location points: the key path in the file, the model that
    holds the last key, that key's FieldInfo, and the union tags possible there."""

    path: list[str | int]
    model: type[BaseModel] | None = None
    info: FieldInfo | None = None
    tags: list[str] | None = None


def _where(loc: tuple[int | str, ...]) -> _Where:
    """Walk ``loc`` through the Scenario schema, dropping the union tags pydantic adds."""
    out = _Where([])
    tp: Any = Scenario
    for el in loc:
        members = _members(tp)
        if len(members) > 1:
            tagged = {t: m for m in members if (t := _tag(m)) is not None}
            if isinstance(el, str) and el in tagged:
                tp = tagged[el]
                continue
        tp = _strip(members[0]) if members else None
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            out.model = tp
            out.info = tp.model_fields.get(str(el))
            out.path.append(el)
            tp = out.info.annotation if out.info is not None else None
        elif get_origin(tp) is list:
            out.path.append(el)
            tp = get_args(tp)[0]
        elif get_origin(tp) is dict:
            out.path.append(el)
            tp = get_args(tp)[1]
        else:
            out.path.append(el)
            tp = None
    members = _members(tp) if tp is not None else []
    tags = [t for m in members if (t := _tag(m)) is not None]
    out.tags = tags or None
    return out


def _show(value: Any) -> str:
    """How a value from the file reads in a message."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(clip(value, 60))
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        text = json.dumps(value)
        return text if len(text) <= 40 else f"a list of {len(value)} items"
    return clip(repr(value), 60)


def _suggest(word: object, choices: list[str]) -> str:
    if len(str(word)) > KEY_CHARS:
        return ""
    close = difflib.get_close_matches(str(word), choices, n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


_TYPES = {
    "int_type": "an integer",
    "int_parsing": "an integer",
    "int_from_float": "an integer",
    "float_type": "a number",
    "float_parsing": "a number",
    "finite_number": "a finite number",
    "bool_type": "true or false",
    "bool_parsing": "true or false",
    "string_type": "a string",
    "list_type": "a list",
    "dict_type": "a mapping",
    "model_type": "a mapping",
    "model_attributes_type": "a mapping",
}
# Strings a YAML 1.1 reader would have taken for a number or a boolean.
_NUMBERISH = re.compile(
    r"^[-+]?(0[0-9_]+|0[xob][0-9a-fA-F_]+|[0-9][0-9_]*(:[0-5]?[0-9])+(\.[0-9_]*)?)$"
)
_WORDS = {"yes", "no", "on", "off", "y", "n"}
_BOUNDS = {
    "greater_than": ">",
    "greater_than_equal": ">=",
    "less_than": "<",
    "less_than_equal": "<=",
}


def _problem(err: ErrorDetails) -> Problem:
    """One pydantic error as a Problem: key path in the file and expected/got."""
    kind = err["type"]
    ctx = err.get("ctx") or {}
    value = err.get("input")
    where = _where(tuple(err["loc"]))
    path: list[str | int] = where.path
    if kind == "extra_forbidden":
        allowed = list(where.model.model_fields) if where.model is not None else []
        word = path[-1] if path else ""
        model = where.model
        if isinstance(model, type) and issubclass(model, ControllerBase) and word in MOVED:
            new = ".".join([dotted(tuple(path[:-1])), MOVED[str(word)]]).lstrip(".")
            return Problem(tuple(path), f"was moved to {new}")
        hint = _suggest(word, allowed)
        if not hint and allowed:
            hint = "; expected one of: " + ", ".join(allowed)
        return Problem(tuple(path), f"unknown key {clip(str(word), KEY_CHARS)!r}{hint}")
    if kind == "missing":
        about = f" ({where.info.description})" if where.info and where.info.description else ""
        return Problem(tuple(path), f"missing required key{about}")
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        tags = where.tags or re.findall(r"'([^']*)'", str(ctx.get("expected_tags", "")))
        choices = ", ".join(tags)
        if isinstance(value, dict):
            path = [*path, "type"]
            if kind == "union_tag_not_found" or "type" not in value:
                return Problem(tuple(path), f"missing required key (one of: {choices})")
            got = value["type"]
            return Problem(
                tuple(path), f"expected one of {choices}, got {_show(got)}{_suggest(got, tags)}"
            )
        return Problem(
            tuple(path), f"expected a mapping with a type ({choices}), got {_show(value)}"
        )
    if kind == "literal_error":
        options = re.findall(r"'([^']*)'", str(ctx.get("expected", "")))
        return Problem(
            tuple(path),
            f"expected {ctx.get('expected')}, got {_show(value)}{_suggest(value, options)}",
        )
    if kind in _TYPES:
        hint = ""
        if isinstance(value, str) and kind.startswith(("int", "float")) and _NUMBERISH.match(value):
            hint = " (numbers are read in decimal only: no octal, hex or base-60 forms)"
        elif isinstance(value, str) and kind.startswith("bool") and value.lower() in _WORDS:
            hint = " (only true and false are booleans)"
        return Problem(tuple(path), f"expected {_TYPES[kind]}, got {_show(value)}{hint}")
    if kind in _BOUNDS:
        bound = next(iter(ctx.values()), "?")
        unit = unit_of(where.info)
        want = f"{_BOUNDS[kind]} {bound:g}" if isinstance(bound, int | float) else str(bound)
        want += f" {unit}" if unit and unit != "1" else ""
        return Problem(tuple(path), f"expected a value {want}, got {_show(value)}")
    if kind == "too_short":
        return Problem(
            tuple(path),
            f"expected at least {ctx.get('min_length')} items, got {ctx.get('actual_length')}",
        )
    if kind == "too_long":
        return Problem(
            tuple(path),
            f"expected at most {ctx.get('max_length')} items, got {ctx.get('actual_length')}",
        )
    if kind == "value_error":
        msg = str(err["msg"])
        return Problem(tuple(path), msg.removeprefix("Value error, "))
    msg = str(err["msg"])
    return Problem(tuple(path), f"expected {msg[:1].lower() + msg[1:]}, got {_show(value)}")


_TOP_KEYS = "robots, formation, leader, ..."


def _validate(data: Any, src: Source) -> tuple[Scenario | None, list[Problem]]:
    if not isinstance(data, dict):
        got = "an empty file" if data is None else _show(data)
        return None, [
            src.locate(Problem((), f"expected a mapping of keys ({_TOP_KEYS}), got {got}"))
        ]
    try:
        return Scenario.model_validate(data), []
    except ValidationError as exc:
        found = [src.locate(_problem(e)) for e in exc.errors(include_url=False)]
        # A missing key is often the consequence of a misspelt one: report that first.
        unique = sorted(dict.fromkeys(found), key=lambda p: p.message.startswith("missing"))
        return None, unique


# ----------------------------------------------------------------------------- public


def review(source: str | Path) -> tuple[list[Problem], list[Problem]]:
    """``(problems, warnings)`` of a scenario, located in the file: every problem
    (schema, then consistency when the schema holds; see :func:`problems`), and, when
    there is none, the warnings about its world (:mod:`.hazards`: narrow gaps, goal slots
    in obstacles, paths through obstacles), which a run goes ahead with."""
    try:
        data, src, found = parse(source)
    except ScenarioError as exc:
        return exc.problems, []
    scenario, schema_problems = _validate(data, src)
    found += schema_problems
    warned: list[Problem] = []
    if scenario is not None:
        built, consistency = assemble(scenario)
        found += [src.locate(p) for p in consistency]
        if built is not None and not found:
            warned = [src.locate(p) for p in hazards(built[0])]
    return sorted(found, key=lambda p: p.line or 0), warned


def problems(source: str | Path) -> list[Problem]:
    """Every problem of a scenario (schema, then consistency when the schema holds),
    located in the file; [] when it is fine."""
    try:
        data, src, found = parse(source)
    except ScenarioError as exc:
        return exc.problems
    scenario, schema_problems = _validate(data, src)
    found += schema_problems
    if scenario is not None:
        _, consistency = assemble(scenario)
        found += [src.locate(p) for p in consistency]
    return sorted(found, key=lambda p: p.line or 0)


def warnings_of(source: str | Path, setup: Setup) -> list[Problem]:
    """The warnings (:mod:`.hazards`) about ``setup``, built from the scenario file or
    text ``source``, located in it."""
    _, src, _ = parse(source)
    return [src.locate(p) for p in hazards(setup)]


def load_scenario(source: str | Path) -> Scenario:
    """The validated Scenario of a file or text; raises ScenarioError (every schema
    problem, located)."""
    data, src, dups = parse(source)
    scenario, found = _validate(data, src)
    found = dups + found
    if found or scenario is None:
        raise ScenarioError(found)
    return scenario


def load(
    source: str | Path, *, trial: int | None = None, **overrides: Any
) -> tuple[Scenario, Setup, ControllerParams, int]:
    """Load and build a scenario: ``(scenario, setup, params, seed)``.

    ``overrides`` replace top-level keys after validation (e.g. ``duration=5.0``, or
    ``controller=controller_spec("paper")``); they are validated again.  ``trial`` applies
    the file's ``jitter:`` for that trial number (see :func:`.build.build`; None: none).
    Raises ScenarioError with every problem, located in the file.
    """
    data, src, dups = parse(source)
    scenario, found = _validate(data, src)
    if scenario is not None and overrides:
        try:
            scenario = Scenario.model_validate({**dict(scenario), **overrides})
        except ValidationError as exc:
            found += [_problem(e) for e in exc.errors(include_url=False)]
            scenario = None
    found = dups + found
    if scenario is None or found:
        raise ScenarioError(found)
    built, consistency = assemble(scenario, trial)
    if built is None:
        raise ScenarioError([src.locate(p) for p in consistency])
    setup, params, seed = built
    return scenario, setup, params, seed


def dump_scenario(scenario: Scenario) -> str:
    """YAML text of a scenario, every field written out (loads back to an equal model)."""
    import yaml

    dumped = scenario.model_dump(mode="json")
    return yaml.dump(dumped, Dumper=CoreDumper, sort_keys=False, allow_unicode=True)
