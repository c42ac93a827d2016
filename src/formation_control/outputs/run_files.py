"""Output files of one experiment run: summary, Table 1 (CSV and Markdown), raw arrays
and the two figures.

Importing this module does not import matplotlib; :func:`write_outputs` imports the
plotting module only when it draws.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from formation_control.outputs import atomic
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import SimResult

__all__ = ["table_columns", "write_outputs", "write_table_csv", "write_table_md"]

OUTPUT_FILES = (
    "summary.json",
    "table1.csv",
    "table1.md",
    "trajectory.npz",
    "trajectory.png",
    "errors.png",
)


def table_columns(n_robots: int, rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """Column order of Table 1: ``time_s, E1, E1_paper, E2, E2_paper, ...`` (the
    ``_paper`` columns only when some row has them)."""
    cols = ["time_s"]
    for i in range(1, n_robots + 1):
        cols.append(f"E{i}")
        if any(f"E{i}_paper" in r for r in rows):
            cols.append(f"E{i}_paper")
    return cols


def _cell(value: Any, fmt: str) -> str:
    if value is None:
        return ""
    return format(float(value), fmt)


def write_table_csv(path: Path, n_robots: int, rows: Sequence[Mapping[str, Any]]) -> Path:
    """Table 1 as CSV (header + one line per row; errors in mm, empty cell = no value)."""
    cols = table_columns(n_robots, rows)
    buf = io.StringIO(newline="")
    writer = csv.writer(buf)
    writer.writerow(cols)
    for r in rows:
        writer.writerow([_cell(r.get(c), "") for c in cols])
    return atomic.write_text(path, buf.getvalue())


def write_table_md(
    path: Path, n_robots: int, rows: Sequence[Mapping[str, Any]], caption: str
) -> Path:
    """Table 1 as Markdown, laid out like the paper's: ``Time/s | E1/mm (ours) |
    E1/mm (paper) | ...`` with one decimal, under a caption line."""
    cols = table_columns(n_robots, rows)
    heads = []
    for c in cols:
        if c == "time_s":
            heads.append("Time/s")
        elif c.endswith("_paper"):
            heads.append(f"{c[: -len('_paper')]}/mm (paper)")
        else:
            heads.append(f"{c}/mm (ours)")
    lines = [caption, "", "| " + " | ".join(heads) + " |"]
    lines.append("|" + "|".join("---:" for _ in heads) + "|")
    for r in rows:
        cells = [_cell(r.get("time_s"), "g")]
        cells += [_cell(r.get(c), ".1f") or "-" for c in cols[1:]]
        lines.append("| " + " | ".join(cells) + " |")
    if not rows:
        lines.append("")
        lines.append("(no table times inside the run)")
    return atomic.write_text(path, "\n".join(lines) + "\n")


def write_outputs(
    outdir: str | Path,
    setup: Setup,
    result: SimResult,
    summary: Mapping[str, Any],
    table_rows: Sequence[Mapping[str, Any]],
    *,
    tables: bool = True,
    arrays: bool = True,
    plots: bool = True,
) -> list[Path]:
    """Write every output file of one run into ``outdir`` (created if missing), each
    under a temporary name first (:mod:`formation_control.outputs.atomic`): whole or absent.

    Files: ``summary.json`` (``summary``, indent 2), ``table1.csv`` and ``table1.md``
    (``table_rows`` from :func:`formation_control.sim.metrics.table1`), ``trajectory.npz``
    (compressed: every SimResult array, ``obstacle_vertices`` (K, V, 2) m,
    ``obstacle_radius`` (K,) m, ``obstacle_kind`` (K,) str, ``offsets`` (N, 2) m, ``group``
    (N,), with ``t`` (T+1,) s among the result arrays), ``trajectory.png`` and
    ``errors.png``.  Returns the paths written, in that order.  ``tables``, ``arrays``
    and ``plots`` False leave out the tables, the npz and the figures (summary.json is
    always written).
    """
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    n = setup.n
    written: list[Path] = []

    text = json.dumps(summary, indent=2, allow_nan=False) + "\n"
    written.append(atomic.write_text(out / "summary.json", text))

    if tables:
        written.append(write_table_csv(out / "table1.csv", n, table_rows))
        caption = (
            "Table 1 - tracking error E_i (mm) of experiment "
            f"{summary.get('experiment', setup.name)}"
            f", controller {summary.get('controller', '?')}, noise {setup.noise.name}"
            f", seed {summary.get('seed', '?')}"
        )
        written.append(write_table_md(out / "table1.md", n, table_rows, caption))

    if arrays:
        data: dict[str, Any] = dict(result.arrays())
        data["obstacle_vertices"] = np.asarray(setup.obstacles.vertices)
        data["obstacle_radius"] = np.asarray(setup.obstacles.radius)
        data["obstacle_kind"] = np.asarray(setup.obstacles.kind, dtype=np.str_).reshape(-1)
        data["offsets"] = np.asarray(setup.offsets)
        data["group"] = np.asarray(setup.group)
        data["t"] = np.asarray(result.t)
        p = out / "trajectory.npz"
        with atomic.replacing(p) as tmp:
            np.savez_compressed(tmp, **data)
        written.append(p)

    if plots:
        from formation_control.viz import plots as figures

        written.append(figures.plot_trajectory(setup, result, out / "trajectory.png"))
        written.append(figures.plot_errors(setup, result, out / "errors.png"))
    return written
