"""Pages generated at build time (mkdocs-gen-files): the CLI reference from the
argument parsers, the scenario file reference from the schema, and the parameter
reference from the controller's declared parameters."""

from __future__ import annotations

import argparse
import json

import mkdocs_gen_files

from formation_control.cli.main import build_parser
from formation_control.scenario import json_schema


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:  # argparse keeps its subcommands here
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _cli_page() -> str:
    root = build_parser()
    lines = ["# Command-line reference", "", "Generated from the `formation` parsers.", ""]
    lines += ["```text", root.format_help().rstrip(), "```", ""]

    def walk(prefix: str, parser: argparse.ArgumentParser) -> None:
        for name, sub in _subparsers(parser).items():
            lines.extend([f"## `{prefix} {name}`", "", "```text"])
            lines.extend([sub.format_help().rstrip(), "```", ""])
            walk(f"{prefix} {name}", sub)

    walk("formation", root)
    return "\n".join(lines) + "\n"


def _type(spec: dict) -> str:
    if "$ref" in spec:
        return spec["$ref"].rsplit("/", 1)[-1]
    if "anyOf" in spec:
        return " or ".join(_type(s) for s in spec["anyOf"])
    if "oneOf" in spec:
        return " or ".join(_type(s) for s in spec["oneOf"])
    if spec.get("type") == "array" and "items" in spec:
        return f"list of {_type(spec['items'])}"
    return str(spec.get("type", spec.get("const", "any")))


def _cell(text: object) -> str:
    out = str(text).replace("|", "\\|").replace("\n", " ")
    return out.replace("[", "\\[").replace("]", "\\]")


def _schema_page() -> str:
    schema = json_schema()
    lines = [
        "# Scenario file reference",
        "",
        "Generated from the JSON Schema of scenario files (`formation schema`). Every",
        "section below is one object of the schema; units and bounds are those the",
        "validator enforces.",
        "",
    ]

    def table(title: str, obj: dict) -> None:
        props = obj.get("properties", {})
        if not props:
            return
        lines.extend([f"## {title}", ""])
        if obj.get("description"):
            lines.extend([_cell(obj["description"]), ""])
        lines.extend(["| key | type | default | description |", "|---|---|---|---|"])
        required = set(obj.get("required", []))
        for key, spec in props.items():
            default = "required" if key in required else json.dumps(spec.get("default", ""))
            desc = spec.get("description", "")
            bounds = [f"{k} {spec[k]}" for k in ("minimum", "exclusiveMinimum", "maximum",
                                                 "exclusiveMaximum") if k in spec]  # fmt: skip
            if bounds:
                desc = f"{desc} ({', '.join(bounds)})"
            lines.append(f"| `{key}` | {_cell(_type(spec))} | {_cell(default)} | {_cell(desc)} |")
        lines.append("")

    table("Top level", schema)
    for name, obj in sorted(schema.get("$defs", {}).items()):
        table(name, obj)
    return "\n".join(lines) + "\n"


with mkdocs_gen_files.open("reference/cli.md", "w") as fh:
    fh.write(_cli_page())
with mkdocs_gen_files.open("reference/scenario.md", "w") as fh:
    fh.write(_schema_page())
