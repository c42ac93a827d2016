"""The trap benchmark's summary: trial ranges, the aggregate of a family or scenario
(:class:`Cell`), summary.md with Wilson intervals and summary.png."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from formation_control.outputs import atomic
from formation_control.sweep.stats import wilson


def trial_range(trials: int | range) -> range:
    """The trials to run: ``n`` means trials 0 .. n-1; a range is taken as it is.
    ValueError (one line) on an empty range, a negative start or a step other than 1."""
    r = range(trials) if isinstance(trials, int) else trials
    if len(r) < 1 or r.start < 0 or r.step != 1:
        raise ValueError(f"trials: expected N >= 1 or a range A:B with 0 <= A < B, got {trials}")
    return r


def describe_trials(trials: range) -> str:
    """``"seeds 0-49"`` for the summary (a trial's seed is its index)."""
    return f"seeds {trials.start}-{trials.stop - 1}"


@dataclass(frozen=True)
class Cell:
    """Aggregate of the trials of one group (family or scenario) and controller."""

    trials: int
    successes: int
    collisions: int
    deadlocks: int
    errors: int
    mean_time_s: float | None
    min_clearance_m: float | None
    median_clearance_m: float | None

    def rate(self, count: int) -> float:
        """count / trials in %."""
        return 100.0 * count / self.trials if self.trials else math.nan


def aggregate(rows: Sequence[dict]) -> Cell:
    """The :class:`Cell` of some results rows."""
    times = [float(r["time_s"]) for r in rows if int(r["success"]) and r["time_s"] != ""]
    clear = sorted(float(r["min_clearance_m"]) for r in rows if r["min_clearance_m"] != "")
    median = None
    if clear:
        mid = len(clear) // 2
        median = clear[mid] if len(clear) % 2 else 0.5 * (clear[mid - 1] + clear[mid])
    return Cell(
        trials=len(rows),
        successes=sum(int(r["success"]) for r in rows),
        collisions=sum(int(r["collision"]) for r in rows),
        deadlocks=sum(int(r["deadlock"]) for r in rows),
        errors=sum(1 for r in rows if r["error"]),
        mean_time_s=sum(times) / len(times) if times else None,
        min_clearance_m=clear[0] if clear else None,
        median_clearance_m=median,
    )


def _pct(x: float) -> str:
    return "n/a" if math.isnan(x) else f"{x:.0f}"


def _num(x: float | None, fmt: str) -> str:
    return "n/a" if x is None else format(x, fmt)


def write_summary(
    rows: Sequence[dict],
    out: Path,
    families: Sequence[str],
    controllers: Sequence[str],
    table: dict[str, tuple[str, ...]],
    trials: int | range,
    skipped: dict[str, str] | None = None,
    wall_s: float | None = None,
    interrupted: bool = False,
    kept: int = 0,
) -> tuple[Path, Path]:
    """Write summary.md and summary.png from the results rows; their paths. ``kept``:
    how many rows an earlier run wrote (``--resume``); the wall time is this run's."""
    skipped = skipped or {}
    trials = trial_range(trials)
    by: dict[tuple[str, str], list[dict]] = {}
    by_scenario: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        by.setdefault((r["family"], r["controller"]), []).append(r)
        by_scenario.setdefault((r["scenario"], r["controller"]), []).append(r)
    cells = {(f, c): aggregate(by.get((f, c), [])) for f in families for c in controllers}
    lines = ["# Trap benchmark", ""]
    total = sum(cell.trials for cell in cells.values())
    expected = len(trials) * sum(len(table[f]) for f in families) * len(controllers)
    status = " (interrupted)" if interrupted else ""
    lines.append(
        f"{total} of {expected} trials{status}: {len(trials)} per scenario and controller "
        f"({describe_trials(trials)}), families {', '.join(families)}; controllers "
        f"{', '.join(controllers) or 'none'}."
        + (f" Wall time {wall_s:.0f} s." if wall_s is not None else "")
        + (
            f" {kept} trials were kept from an earlier run (--resume); the wall time is"
            f" that of the {total - kept} run now."
            if kept
            else ""
        )
    )
    from formation_control.bench.machine import describe_machine

    lines.append(f"\nMachine: {describe_machine()}.")
    for name, reason in skipped.items():
        lines.append(f"\n{name}: {reason}; skipped.")
    lines += [
        "",
        "success: within the time limit every leader reaches its goal and every robot is "
        "within 50 mm of its slot, with zero collision steps; collision: a footprint "
        "overlaps an obstacle or another robot at some step; deadlock: a robot away from "
        "its slot moves less than 0.10 m in 5 s. Rates in % of the trials.",
        "",
        "## Success rate (%) per family",
        "",
        "| family | " + " | ".join(controllers) + " |",
        "|---|" + "---:|" * len(controllers),
    ]
    for f in families:
        vals = [_pct(cells[(f, c)].rate(cells[(f, c)].successes)) for c in controllers]
        lines.append(f"| {f} | " + " | ".join(vals) + " |")
    lines += [
        "",
        "## Per family and controller",
        "",
        "| family | controller | trials | success % [95 % CI] | collision % | deadlock % "
        "| mean time to success s | min clearance m (worst / median) |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    any_errors = False
    for f in families:
        for c in controllers:
            cell = cells[(f, c)]
            lo, hi = wilson(cell.successes, cell.trials)
            succ = f"{_pct(cell.rate(cell.successes))} [{_pct(lo)}-{_pct(hi)}]"
            err = f" ({cell.errors} errors)" if cell.errors else ""
            any_errors |= bool(cell.errors)
            lines.append(
                f"| {f} | {c} | {cell.trials}{err} | {succ} | "
                f"{_pct(cell.rate(cell.collisions))} | {_pct(cell.rate(cell.deadlocks))} | "
                f"{_num(cell.mean_time_s, '.1f')} | {_num(cell.min_clearance_m, '.3f')} / "
                f"{_num(cell.median_clearance_m, '.3f')} |"
            )
    lines += [
        "",
        "## Success rate (%) per scenario",
        "",
        "| family | scenario | " + " | ".join(controllers) + " |",
        "|---|---|" + "---:|" * len(controllers),
    ]
    for f in families:
        for s in table[f]:
            vals = []
            for c in controllers:
                cell = aggregate(by_scenario.get((s, c), []))
                vals.append(_pct(cell.rate(cell.successes)))
            lines.append(f"| {f} | {s} | " + " | ".join(vals) + " |")
    if any_errors:
        lines += ["", "Trials with an error count as failures; see the `error` column."]
    md = atomic.write_text(out / "summary.md", "\n".join(lines) + "\n")
    png = plot_summary(cells, families, controllers, out / "summary.png")
    return md, png


def plot_summary(
    cells: dict[tuple[str, str], Cell],
    families: Sequence[str],
    controllers: Sequence[str],
    path: Path,
) -> Path:
    """Grouped bars (families on x, one bar per controller) of the success, collision and
    deadlock rates, %, in three panels; a PNG at ``path``."""
    import numpy as np
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(max(7.0, 1.3 * len(families) + 3.0), 8.0), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 1, sharex=True)
    x = np.arange(len(families), dtype=float)
    width = 0.8 / max(len(controllers), 1)
    cmap = colormaps["tab10"]
    for ax, (title, attr) in zip(
        axes,
        (("success", "successes"), ("collision", "collisions"), ("deadlock", "deadlocks")),
        strict=True,
    ):
        for k, c in enumerate(controllers):
            vals = [cells[(f, c)].rate(getattr(cells[(f, c)], attr)) for f in families]
            ax.bar(
                x + (k - 0.5 * (len(controllers) - 1)) * width,
                np.nan_to_num(np.asarray(vals, dtype=float)),
                width,
                label=c,
                color=cmap(k % 10),
            )
        ax.set_ylim(0, 105)
        ax.set_ylabel(f"{title} rate / %")
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(ncols=max(1, len(controllers)), loc="lower center", bbox_to_anchor=(0.5, 1.0))
    axes[-1].set_xticks(x, list(families))
    axes[-1].set_xlabel("trap family")
    with atomic.replacing(path) as tmp:
        fig.savefig(tmp, dpi=120)
    return path
