"""Changing a scenario by key path: ``controller.conflict.kp = 1.0``, ``robots.count = 5``.

A key path is the dotted path of a key in the scenario file (list items by their 0-based
index: ``obstacles.0.center``).  :func:`load_changed` sets each path in the file's data
(creating the mappings on the way when the file leaves them out, e.g. ``conflict:`` under
``controller: {type: default}``) and validates the result like the file itself, so a
misspelt key or a value out of range gives the one-line problems of ``formation
validate``, located on the line of the nearest key the file has.  :func:`check_changed`
also builds the scenario (consistency: slots per robot, start overlaps, ...).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from formation_control.scenario.build import assemble
from formation_control.scenario.errors import Path_, Problem, ScenarioError, dotted
from formation_control.scenario.loader import Source, _validate, parse
from formation_control.scenario.schema import Scenario

__all__ = ["check_changed", "key_path", "load_changed", "set_path"]


def key_path(key: str) -> Path_:
    """``"obstacles.0.center"`` -> ``("obstacles", 0, "center")``; ValueError (one line)
    on an empty key or an empty part."""
    parts = key.strip().split(".")
    if not key.strip() or any(not p for p in parts):
        raise ValueError(f"expected a key path like controller.conflict.kp, got {key!r}")
    return tuple(int(p) if p.isdigit() else p for p in parts)


def set_path(data: Any, path: Path_, value: Any) -> Problem | None:
    """Set ``path`` to ``value`` inside ``data`` (nested dicts and lists, changed in
    place); missing mappings on the way are created.  A Problem (not located) when the
    path runs through a value that is not a mapping or a list, or past a list's end."""
    node = data
    for k, part in enumerate(path):
        last = k == len(path) - 1
        here = path[: k + 1]
        if isinstance(node, dict):
            if last:
                node[part] = value
                return None
            if part not in node or node[part] is None:
                node[part] = {}
            node = node[part]
        elif isinstance(node, list):
            if not isinstance(part, int) or not 0 <= part < len(node):
                return Problem(here, f"expected a list index 0..{len(node) - 1} here, got {part!r}")
            if last:
                node[part] = value
                return None
            node = node[part]
        else:
            shown = repr(node) if isinstance(node, str | int | float) else type(node).__name__
            return Problem(path[:k], f"expected a mapping to set {dotted(path)} in, got {shown}")
    return None


def _changed(
    source: str | Path, changes: Mapping[str, Any], label: str | None
) -> tuple[Scenario | None, Source, list[Problem]]:
    data, src, found = parse(source)
    if label is not None:
        src = Source(label, src.lines)
        found = [p.located(label, p.line) for p in found]
    data = copy.deepcopy(data)
    if not isinstance(data, dict):
        scenario, more = _validate(data, src)
        return scenario, src, found + more
    for key, value in changes.items():
        try:
            path = key_path(key)
        except ValueError as exc:
            found.append(src.locate(Problem((), str(exc))))
            continue
        problem = set_path(data, path, value)
        if problem is not None:
            found.append(src.locate(problem))
    if found:
        return None, src, found
    scenario, more = _validate(data, src)
    return scenario, src, more


def load_changed(
    source: str | Path, changes: Mapping[str, Any], label: str | None = None
) -> Scenario:
    """The validated Scenario of a file (or file text) with ``changes`` (key path ->
    value) applied; raises ScenarioError with every schema problem, located in the file.
    ``label`` names the source in messages (e.g. a built-in's name for its text)."""
    scenario, _, found = _changed(source, changes, label)
    if found or scenario is None:
        raise ScenarioError(found)
    return scenario


def check_changed(
    source: str | Path, changes: Mapping[str, Any], label: str | None = None
) -> list[Problem]:
    """Every problem of the changed scenario: schema, then consistency when the schema
    holds (as ``formation validate`` reports them); [] when it is fine."""
    try:
        scenario, src, found = _changed(source, changes, label)
    except ScenarioError as exc:
        return exc.problems
    if scenario is not None and not found:
        _, consistency = assemble(scenario)
        found = [src.locate(p) for p in consistency]
    return sorted(found, key=lambda p: p.line or 0)
