"""The built-in scenarios shipped in ``formation_control/scenario/builtin/*.yaml`` and
the trap benchmark's ``builtin/traps/*.yaml`` (see :mod:`formation_control.scenario.trap_families`).

Every built-in has a plain name, its file's stem: ``entity``, ``wedge_walls``, ...,
``collinear_3``, ``antipodal_32``.  A trap may also be named with its folder,
``traps/collinear_3``.  Listings give the general scenarios first, then the traps, each
part sorted (numbers in names by value: ``antipodal_8`` before ``antipodal_16``).

Read through :mod:`importlib.resources`, so they are found in an installed wheel as
well as in a source tree.
"""

from __future__ import annotations

import difflib
import re
from importlib import resources
from importlib.abc import Traversable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from formation_control.model import ControllerParams
    from formation_control.scenario.schema import Scenario
    from formation_control.sim.setup import Setup

__all__ = [
    "TRAPS_FOLDER",
    "builtin_names",
    "builtin_text",
    "describe_builtins",
    "load_builtin",
    "trap_names",
    "unknown_builtin",
]

TRAPS_FOLDER = "traps"  # sub-folder of builtin/ holding the trap benchmark's files


def _folder() -> Traversable:
    return resources.files("formation_control.scenario").joinpath("builtin")


def _natural(name: str) -> list[str | int]:
    """Sort key comparing the digit runs of a name by value."""
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name)]


def _stems(folder: Traversable) -> list[str]:
    if not folder.is_dir():
        return []
    found = (p.name.removesuffix(".yaml") for p in folder.iterdir() if p.name.endswith(".yaml"))
    return sorted(found, key=_natural)


def trap_names() -> list[str]:
    """Names of the trap scenarios (``builtin/traps/*.yaml``), sorted."""
    return _stems(_folder().joinpath(TRAPS_FOLDER))


def builtin_names() -> list[str]:
    """Names of every built-in scenario: the general ones sorted, then the traps sorted."""
    return _stems(_folder()) + trap_names()


def _file(name: str) -> Traversable | None:
    """The file of built-in ``name`` (plain or ``traps/NAME``), None if there is none."""
    plain = name.removeprefix(TRAPS_FOLDER + "/")
    if name == plain and plain in _stems(_folder()):
        return _folder().joinpath(f"{plain}.yaml")
    if plain in trap_names():
        return _folder().joinpath(TRAPS_FOLDER, f"{plain}.yaml")
    return None


def unknown_builtin(name: str) -> str:
    """The message for a name that is not a built-in (with a suggestion)."""
    general, traps = _stems(_folder()), trap_names()
    plain = name.removeprefix(TRAPS_FOLDER + "/")
    close = difflib.get_close_matches(plain, general + traps, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    listed = ", ".join(general)
    if traps:
        listed += f", or one of the {len(traps)} traps listed by formation scenarios"
    return f"expected a built-in scenario ({listed}), got {name!r}{hint}"


def builtin_text(name: str) -> str:
    """The YAML text of built-in ``name`` (plain, or ``traps/NAME`` for a trap); KeyError
    with a readable message if unknown."""
    found = _file(name)
    if found is None:
        raise KeyError(unknown_builtin(name))
    return found.read_text(encoding="utf-8")


def describe_builtins() -> dict[str, str]:
    """``{name: first line of its description}`` of every built-in."""
    from formation_control.scenario.yamlread import compose

    out = {}
    for name in builtin_names():
        data = compose(builtin_text(name), name)[0] or {}
        lines = str(data.get("description") or "").strip().splitlines()
        out[name] = lines[0] if lines else ""
    return out


def load_builtin(
    name: str, *, trial: int | None = None, **overrides: Any
) -> tuple[Scenario, Setup, ControllerParams, int]:
    """Load and build built-in ``name``: ``(scenario, setup, params, seed)`` (see
    :func:`formation_control.scenario.loader.load` for ``trial`` and ``overrides``)."""
    from formation_control.scenario.loader import load

    return load(builtin_text(name), trial=trial, **overrides)
