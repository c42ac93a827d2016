"""The scenarios a sweep runs: files, built-ins by name, trap families by name.

Each FILE argument of ``formation sweep`` is, in this order of precedence: a scenario
file on disk; a built-in scenario (``entity``, ``door_3``, ``traps/door_3``); a trap
family (``door``: its scenarios ``door_3`` and ``door_5``, see
:data:`formation_control.scenario.trap_families.FAMILIES`); or ``traps``, every trap
family.  The text of
each scenario is read once, here, and travels with the tasks, so workers on other
machines need no access to the files, and editing a file changes the design's
fingerprint (``--resume`` then refuses to mix the two).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

__all__ = ["ALL_TRAPS", "ScenarioSource", "resolve"]

ALL_TRAPS = "traps"


@dataclass(frozen=True)
class ScenarioSource:
    """One scenario: ``label`` names it in messages and in the results (the path as
    given, or the built-in's name); ``family`` groups it (a trap family, else the
    scenario's label); ``text`` is the file's YAML."""

    label: str
    family: str
    text: str

    @property
    def digest(self) -> str:
        """sha256 of the text (the manifest's record of what ran)."""
        return hashlib.sha256(self.text.encode("utf-8")).hexdigest()


def _families() -> dict[str, tuple[str, ...]]:
    from formation_control.scenario.trap_families import FAMILIES

    return FAMILIES


def resolve(arg: str) -> list[ScenarioSource]:
    """The scenarios named by one FILE argument; ValueError (one line) when it is none of
    a readable file, a built-in, a trap family or ``traps``."""
    from formation_control.scenario.library import builtin_names, builtin_text, unknown_builtin

    path = Path(arg)
    if path.is_file():
        try:
            return [ScenarioSource(arg, arg, path.read_text(encoding="utf-8"))]
        except (OSError, UnicodeDecodeError) as exc:
            raise ValueError(f"{arg}: cannot read the file: {exc}") from None
    families = _families()
    plain = arg.removeprefix("traps/")
    family_of = {name: fam for fam, names in families.items() for name in names}
    if arg in builtin_names() or (arg != plain and plain in family_of):
        return [ScenarioSource(plain, family_of.get(plain, plain), builtin_text(arg))]
    if arg in families:
        return [ScenarioSource(n, arg, builtin_text(n)) for n in families[arg]]
    if arg == ALL_TRAPS:
        return [ScenarioSource(n, f, builtin_text(n)) for f, ns in families.items() for n in ns]
    if path.suffix in (".yaml", ".yml") or "/" in arg:
        raise ValueError(f"{arg}: cannot read the file: no such file")
    raise ValueError(
        f"{arg}: not a scenario file, built-in, trap family ({', '.join(families)}) or "
        f"'{ALL_TRAPS}'; {unknown_builtin(arg)}"
    )


def resolve_all(args: list[str]) -> list[ScenarioSource]:
    """Every FILE argument's scenarios in order; a scenario named twice is run once."""
    out: dict[str, ScenarioSource] = {}
    for arg in args:
        for src in resolve(arg):
            out.setdefault(src.label, src)
    return list(out.values())
