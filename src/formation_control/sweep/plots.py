"""A sweep's plots: response curves for one parameter, heatmaps for two.

``response_<key>.png``
    for each parameter with two or more levels: success and collision rate (%, 95 %
    Wilson intervals), mean tracking error (mm, 95 % bootstrap interval) and minimum
    clearance (m, median with the worst as a marker) against the parameter, over every
    other parameter, scenario and seed; the trial count of each level written above it.
    A parameter with more than :data:`MAX_LEVELS` values (random or Latin-hypercube
    designs) is binned into :data:`BINS` quantile bins.
``heatmap_<key1>__<key2>.png``
    when exactly two parameters have two or more levels: the same four quantities as
    heatmaps over the two, each cell labelled with its value and trial count;
    ``heatmap_success_by_family.png`` adds the success rate per scenario family when
    there are several.

Figures are drawn on a :class:`matplotlib.figure.Figure` with a ``FigureCanvasAgg``,
never through pyplot's global state.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from formation_control.sweep.plan import Plan
from formation_control.sweep.report import Group, group_rows
from formation_control.sweep.stats import wilson

__all__ = ["levels", "write_plots"]

MAX_LEVELS = 12
BINS = 8
_DPI = 120
_PANELS = ("success %", "collision %", "tracking error mm", "min clearance m")


def levels(values: np.ndarray) -> tuple[list[str], np.ndarray, np.ndarray | None]:
    """``(labels, level index of each row, numeric x of each level or None)``."""
    distinct = list(dict.fromkeys(values.tolist()))
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in distinct)
    if numeric:
        distinct.sort()
    if len(distinct) <= MAX_LEVELS:
        pos = {repr(v): k for k, v in enumerate(distinct)}
        index = np.array([pos[repr(v)] for v in values.tolist()], dtype=np.intp)
        labels = [f"{v:.4g}" if isinstance(v, float) else str(v) for v in distinct]
        xs = np.asarray(distinct, dtype=float) if numeric else None
        return labels, index, xs
    x = values.astype(float)
    edges = np.unique(np.quantile(x, np.linspace(0.0, 1.0, BINS + 1)))
    index = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
    centres = np.array([np.median(x[index == k]) for k in range(len(edges) - 1)])
    labels = [f"{a:.3g}-{b:.3g}" for a, b in zip(edges[:-1], edges[1:], strict=True)]
    return labels, index, centres


def _quantities(g: Group) -> list[tuple[float, float, float]]:
    """(value, low, high) of the four panels."""
    s = (g.rate(g.success), *wilson(g.success, g.trials))
    c = (g.rate(g.collision), *wilson(g.collision, g.trials))
    clear = (g.clearance_median_m, g.clearance_worst_m, g.clearance_median_m)
    return [s, c, g.error_mm, clear]


def _figure(w: float, h: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _slug(key: str) -> str:
    return key.replace("/", "_")


def response_curve(table: pa.Table, key: str, path: Path, title: str) -> Path:
    """The four panels against ``key`` (see the module docstring)."""
    labels, index, xs = levels(np.asarray(table[key].to_numpy(zero_copy_only=False)))
    groups = [group_rows(table, index == k) for k in range(len(labels))]
    x = xs if xs is not None else np.arange(len(labels), dtype=float)
    fig = _figure(7.5, 8.0)
    axes = fig.subplots(4, 1, sharex=True)
    for p, ax in enumerate(axes):
        q = np.array([_quantities(g)[p] for g in groups], dtype=float)
        lo, hi = q[:, 0] - q[:, 1], q[:, 2] - q[:, 0]
        if p == 3:  # median, with the worst trial as a marker below it
            ax.plot(x, q[:, 0], "o-", color="C0", label="median")
            ax.plot(x, q[:, 1], "v", color="C3", label="worst")
            ax.legend(loc="best", fontsize="small")
        else:
            ax.errorbar(x, q[:, 0], yerr=np.nan_to_num(np.vstack([lo, hi])), fmt="o-", capsize=3)
        if p < 2:
            ax.set_ylim(-3, 110)
        ax.set_ylabel(_PANELS[p])
        ax.grid(alpha=0.3)
    for xi, g in zip(x, groups, strict=True):
        axes[0].annotate(f"n={g.trials}", (xi, 103), ha="center", fontsize="x-small")
    axes[-1].set_xticks(x, labels, rotation=30 if len(labels) > 6 else 0)
    axes[-1].set_xlabel(key)
    axes[0].set_title(title, fontsize="medium")
    fig.savefig(path, dpi=_DPI)
    return path


def _grid(table: pa.Table, k1: str, k2: str) -> tuple[list[str], list[str], np.ndarray, np.ndarray]:
    l1, i1, _ = levels(np.asarray(table[k1].to_numpy(zero_copy_only=False)))
    l2, i2, _ = levels(np.asarray(table[k2].to_numpy(zero_copy_only=False)))
    return l1, l2, i1, i2


def _heat(
    ax: Any,
    values: np.ndarray,
    counts: np.ndarray,
    l1: list[str],
    l2: list[str],
    label: str,
    fmt: str,
    vmin: float | None,
    vmax: float | None,
    cmap: str,
) -> None:
    im = ax.imshow(values, origin="lower", aspect="auto", cmap=cmap, vmin=vmin, vmax=vmax)
    ax.figure.colorbar(im, ax=ax, label=label, shrink=0.9)
    ax.set_yticks(range(len(l1)), l1)
    ax.set_xticks(range(len(l2)), l2)
    finite = values[np.isfinite(values)]
    mid = 0.5 * (finite.min() + finite.max()) if finite.size else 0.0
    for a in range(len(l1)):
        for b in range(len(l2)):
            v = values[a, b]
            text = ("n/a" if math.isnan(v) else format(v, fmt)) + f"\nn={counts[a, b]}"
            dark = not math.isnan(v) and (v < mid if cmap != "viridis_r" else v > mid)
            ax.text(b, a, text, ha="center", va="center", fontsize="x-small",
                    color="white" if dark else "black")  # fmt: skip


def heatmap(table: pa.Table, k1: str, k2: str, path: Path, title: str) -> Path:
    """Four heatmaps over (``k1`` rows, ``k2`` columns)."""
    l1, l2, i1, i2 = _grid(table, k1, k2)
    shape = (len(l1), len(l2))
    counts = np.zeros(shape, dtype=int)
    vals = np.full((4, *shape), np.nan)
    for a in range(shape[0]):
        for b in range(shape[1]):
            g = group_rows(table, (i1 == a) & (i2 == b))
            counts[a, b] = g.trials
            if g.trials:
                q = _quantities(g)
                vals[:, a, b] = [q[0][0], q[1][0], q[2][0], g.clearance_worst_m]
    fig = _figure(11.0, 8.5)
    axes = fig.subplots(2, 2).ravel()
    spec = [("success %", ".0f", 0, 100, "viridis"), ("collision %", ".0f", 0, 100, "viridis_r"),
            ("tracking error mm (mean)", ".1f", None, None, "viridis_r"),
            ("min clearance m (worst)", ".3f", None, None, "viridis")]  # fmt: skip
    for p, (ax, (label, fmt, lo, hi, cmap)) in enumerate(zip(axes, spec, strict=True)):
        _heat(ax, vals[p], counts, l1, l2, label, fmt, lo, hi, cmap)
        ax.set_ylabel(k1)
        ax.set_xlabel(k2)
        ax.set_title(label, fontsize="medium")
    fig.suptitle(title, fontsize="medium")
    fig.savefig(path, dpi=_DPI)
    return path


def heatmap_by_family(table: pa.Table, k1: str, k2: str, path: Path, title: str) -> Path:
    """The success rate over (``k1``, ``k2``), one panel per family."""
    l1, l2, i1, i2 = _grid(table, k1, k2)
    fam = np.asarray(table["family"].to_numpy(zero_copy_only=False))
    families = list(dict.fromkeys(fam.tolist()))
    cols = min(4, len(families))
    rows = math.ceil(len(families) / cols)
    fig = _figure(3.6 * cols + 1.0, 3.0 * rows + 0.8)
    axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    for ax, f in zip(axes, families, strict=False):
        counts = np.zeros((len(l1), len(l2)), dtype=int)
        vals = np.full(counts.shape, np.nan)
        for a in range(len(l1)):
            for b in range(len(l2)):
                g = group_rows(table, (i1 == a) & (i2 == b) & (fam == f))
                counts[a, b] = g.trials
                vals[a, b] = g.rate(g.success)
        _heat(ax, vals, counts, l1, l2, "success %", ".0f", 0, 100, "viridis")
        ax.set_title(f, fontsize="medium")
        ax.set_ylabel(k1, fontsize="small")
        ax.set_xlabel(k2, fontsize="small")
    for ax in axes[len(families) :]:
        ax.set_visible(False)
    fig.suptitle(title, fontsize="medium")
    fig.savefig(path, dpi=_DPI)
    return path


def write_plots(out: Path, plan: Plan, table: pa.Table) -> list[Path]:
    """Every plot the design allows (see the module docstring); their paths."""
    if table.num_rows == 0:
        return []
    varied = [k for k in plan.keys if len(set(map(repr, table[k].to_pylist()))) > 1]
    n = table.num_rows
    scen = f"{len(plan.sources)} scenario" + ("s" if len(plan.sources) > 1 else "")
    title = f"{n} trials, {scen}, seeds {plan.seeds.start}-{plan.seeds.stop - 1}"
    paths = [response_curve(table, k, out / f"response_{_slug(k)}.png", title) for k in varied]
    if len(varied) == 2:
        k1, k2 = varied
        paths.append(heatmap(table, k1, k2, out / f"heatmap_{_slug(k1)}__{_slug(k2)}.png", title))
        if len(set(table["family"].to_pylist())) > 1:
            path = out / "heatmap_success_by_family.png"
            paths.append(heatmap_by_family(table, k1, k2, path, title))
    return paths
