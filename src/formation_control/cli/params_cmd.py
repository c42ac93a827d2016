"""``formation params [--controller paper|default]``: every controller parameter, grouped
by rule, with its value, unit and description (from
:func:`formation_control.model.describe`)."""

from __future__ import annotations

import argparse
from typing import Any

from formation_control.cli.errors import CLIError

CONTROLLERS = ("paper", "default")


def add_parser(sub: Any) -> None:
    """Register the ``params`` verb on the subparsers action ``sub``."""
    p = sub.add_parser(
        "params",
        help="list the controller parameters of a preset",
        description="Print every ControllerParams parameter, grouped by rule: name, value, "
        "unit and description; a scenario sets one as controller: {GROUP: {NAME: value}}. "
        "A '*' marks values that differ from the paper preset, a '^' values that follow "
        "safety.obstacle_reserve.",
    )
    p.add_argument("--controller", choices=CONTROLLERS, default="default", help="controller preset")
    p.set_defaults(func=run)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "on" if v else "off"
    if isinstance(v, float):
        return format(v, "g")
    return str(v)


def params_table(controller: str) -> str:
    """The parameter table of preset ``controller`` as aligned plain text: ``dt``, then
    one section per group (its name and what it is), its parameters indented."""
    from formation_control.model import GROUPS, ControllerParams, describe, preset, summary

    try:
        values = preset(controller)
        paper = preset("paper")
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    follows = {"detours.clearance": "detour_clearance", "relaxation.margin": "relaxation_margin"}
    sections: dict[str, list[tuple[str, str, str, str]]] = {}
    changed = linked = 0
    for row in describe(ControllerParams):
        path, group = row["name"], row["group"]
        value = values.get(path)
        mark = ""
        if value != paper.get(path):
            mark = " *"
            changed += 1
        shown = _value(value)
        if value is None and path in follows:
            shown = _value(getattr(values, follows[path])) + " ^"
            linked += 1
        name = path.removeprefix(group + ".") if group else path
        unit = row.get("unit", "") or "-"
        sections.setdefault(group, []).append((name, shown + mark, unit, row["description"]))
    head = ("name", "value", "unit", "description")
    every = [r for rows in sections.values() for r in rows]
    widths = [max(len(r[c]) for r in [head, *every]) for c in range(3)]
    widths[0] += 2  # a group's parameters are indented

    def line(r: tuple[str, str, str, str], indent: str = "") -> str:
        cells = [(indent + r[0]).ljust(widths[0]), r[1].ljust(widths[1]), r[2].ljust(widths[2])]
        return "  ".join(cells) + "  " + r[3]

    n = len(every)
    lines = [f"controller preset {controller!r} ({n} parameters in {len(GROUPS)} groups)", ""]
    lines += [line(head), "  ".join("-" * w for w in widths) + "  " + "-" * len(head[3])]
    lines += [line(r) for r in sections.get("", [])]
    for group, rows in sections.items():
        if not group:
            continue
        lines += ["", f"{group} -- {summary(GROUPS[group])}"]
        lines += [line(r, "  ") for r in rows]
    if changed or linked:
        lines.append("")
    if changed:
        lines.append(f"* differs from the paper preset ({changed} parameters)")
    if linked:
        lines.append("^ follows safety.obstacle_reserve (null in the preset)")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Print the table; returns 0."""
    print(params_table(args.controller))
    return 0
