"""A sweep's report: results.parquet, summary.md and the plots.

Trials are grouped by design point (over every scenario and seed).  Per point: trials,
success, formed and collision rates with 95 % Wilson intervals, the mean tracking error
(``error_mean_mm``) and steady-state error with 95 % bootstrap intervals, the worst and
median minimum clearance.  A trial with an error counts as a failure and is left out of
the error and clearance statistics.

"Best settings" ranks the points by the lower end of the success interval, then by the
collision rate, then by the mean tracking error: a point that succeeded often in many
trials comes before one that succeeded always in few.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from formation_control.sweep import results
from formation_control.sweep.plan import Plan
from formation_control.sweep.stats import bootstrap_mean, wilson

__all__ = ["Group", "group_rows", "write_report"]

BEST = 10  # points in the best-settings table
ALL_POINTS = 60  # up to this many points, the summary lists them all


@dataclass(frozen=True)
class Group:
    """The statistics of some trials (a design point, or a point and a family)."""

    trials: int
    errors: int
    success: int
    formed: int
    collision: int
    error_mm: tuple[float, float, float]  # mean, 95 % bootstrap interval
    steady_mm: tuple[float, float, float]
    clearance_worst_m: float
    clearance_median_m: float

    def rate(self, k: int) -> float:
        return 100.0 * k / self.trials if self.trials else math.nan


def _col(table: pa.Table, name: str) -> np.ndarray:
    return np.asarray(table[name].to_numpy(zero_copy_only=False))


def group_rows(table: pa.Table, mask: np.ndarray) -> Group:
    """The :class:`Group` of the rows selected by ``mask``."""
    ok = mask & (_col(table, "error") == "")
    clear = _col(table, "min_clearance_m")[ok]
    clear = clear[np.isfinite(clear)]
    return Group(
        trials=int(mask.sum()),
        errors=int(mask.sum() - ok.sum()),
        success=int(_col(table, "success")[ok].sum()),
        formed=int(_col(table, "formed")[ok].sum()),
        collision=int(_col(table, "collision")[ok].sum()),
        error_mm=bootstrap_mean(_col(table, "error_mean_mm")[ok]),
        steady_mm=bootstrap_mean(_col(table, "error_steady_mm")[ok]),
        clearance_worst_m=float(clear.min()) if clear.size else math.nan,
        clearance_median_m=float(np.median(clear)) if clear.size else math.nan,
    )


def _pct(x: float) -> str:
    return "n/a" if math.isnan(x) else f"{x:.0f}"


def _rate(g: Group, k: int) -> str:
    lo, hi = wilson(k, g.trials)
    return f"{_pct(g.rate(k))} [{_pct(lo)}-{_pct(hi)}]"


def _mean(m: tuple[float, float, float], fmt: str = ".1f") -> str:
    if math.isnan(m[0]):
        return "n/a"
    return f"{m[0]:{fmt}} [{m[1]:{fmt}}-{m[2]:{fmt}}]"


def _num(x: float, fmt: str = ".3f") -> str:
    return "n/a" if math.isnan(x) else format(x, fmt)


def _n(k: int, noun: str) -> str:
    return f"{k} {noun}" + ("" if k == 1 else "s")


def _value(v: Any) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def _rank(g: Group) -> tuple[float, float, float]:
    lo = wilson(g.success, g.trials)[0]
    err = g.error_mm[0]
    return (
        -(lo if not math.isnan(lo) else -1.0),
        g.rate(g.collision),
        err if not math.isnan(err) else math.inf,
    )


def _table(plan: Plan, groups: dict[int, Group], order: Sequence[int]) -> list[str]:
    keys = plan.keys
    head = [
        "point",
        *keys,
        "trials",
        "success % [95 % CI]",
        "formed %",
        "collision %",
        "tracking error mm [95 % CI]",
        "steady error mm",
        "min clearance m (worst / median)",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---:|" * len(head)]
    for i in order:
        g = groups[i]
        if not g.trials:
            continue
        err = f" ({g.errors} errors)" if g.errors else ""
        vals = [_value(plan.points[i][k]) for k in keys]
        cells = [str(i), *vals, f"{g.trials}{err}", _rate(g, g.success), _rate(g, g.formed),
                 _rate(g, g.collision), _mean(g.error_mm), _mean(g.steady_mm),
                 f"{_num(g.clearance_worst_m)} / {_num(g.clearance_median_m)}"]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def summary_lines(plan: Plan, table: pa.Table, run: Any) -> list[str]:
    """The lines of summary.md."""
    from formation_control.bench.machine import describe_machine

    point_col = _col(table, "point")
    groups = {i: group_rows(table, point_col == i) for i in range(len(plan.points))}
    ran = [i for i in groups if groups[i].trials]
    best = sorted(ran, key=lambda i: _rank(groups[i]))[:BEST]
    seeds = f"seeds {plan.seeds.start}-{plan.seeds.stop - 1}"
    params = ", ".join(f"`{p.key}={p.spec}`" for p in plan.params) or "none"
    fixed = ", ".join(f"`{k}={v}`" for k, v in plan.fixed)
    design = plan.design_name + (
        f" ({plan.samples} samples, seed {plan.design_seed})" if plan.samples else ""
    )
    code = results.code_version()
    lines = [
        "# Sweep",
        "",
        f"{table.num_rows} of {plan.trials} trials: {_n(len(plan.sources), 'scenario')} "
        f"({', '.join(s.label for s in plan.sources)}) x {_n(len(plan.points), 'point')} x "
        f"{len(plan.seeds)} {seeds}. Design {design}; parameters {params}"
        + (f"; fixed {fixed}" if fixed else "")
        + ".",
        "",
        f"This run: {run.run_trials} trials in {run.run_tasks} tasks, wall time "
        f"{run.wall_s:.0f} s"
        + (
            f"; {run.kept_tasks} tasks kept from an earlier run (--resume)"
            if run.kept_tasks
            else ""
        )
        + (f"; {run.failed_tasks} tasks failed (rerun with --resume)" if run.failed_tasks else "")
        + ".",
        "",
        f"Machine: {describe_machine()}. Code: {', '.join(f'{k} {v}' for k, v in code.items())}.",
        "",
        "success: every leader at its goal and every robot within 50 mm of its slot at the "
        "end, no collision; formed: no collision and every robot within 50 mm of its slot "
        "at the end; collision: a footprint overlap at some sample. Rates in % with 95 % "
        "Wilson intervals; tracking error: the mean over robots and samples, mm, with a 95 % "
        "bootstrap interval of its mean over the trials.",
        "",
        "## Best settings",
        "",
        *_table(plan, groups, best),
    ]
    if 1 < len(plan.points) <= ALL_POINTS:
        lines += ["", "## Every point", "", *_table(plan, groups, range(len(plan.points)))]
    families = list(dict.fromkeys(s.family for s in plan.sources))
    if len(families) > 1 and len(plan.points) <= ALL_POINTS:
        fam = _col(table, "family")
        lines += ["", "## Success rate (%) per family", ""]
        lines.append("| point | " + " | ".join([*plan.keys, *families]) + " |")
        lines.append("|" + "---:|" * (1 + len(plan.keys) + len(families)))
        for i in ran:
            cells = [str(i), *(_value(plan.points[i][k]) for k in plan.keys)]
            for f in families:
                g = group_rows(table, (point_col == i) & (fam == f))
                cells.append(f"{_pct(g.rate(g.success))} ({g.trials})")
            lines.append("| " + " | ".join(cells) + " |")
    if any(groups[i].errors for i in ran):
        lines += ["", "Trials with an error count as failures; see the `error` column."]
    return lines


def write_report(out: Path, plan: Plan, run: Any) -> list[Path]:
    """Write results.parquet, summary.md and the plots from the task files; their paths."""
    from formation_control.sweep.plots import write_plots

    table = results.read_table(out, plan, tasks=range(len(plan.tasks())))
    results.write_atomic(out / "results.parquet", table)
    md = out / "summary.md"
    md.write_text("\n".join(summary_lines(plan, table, run)) + "\n")
    return [out / "results.parquet", md, *write_plots(out, plan, table)]
