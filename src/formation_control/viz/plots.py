"""Figures of one recorded run: the formation's trajectory (Fig. 1 style) and the
tracking error over time (with the paper's Table 1 values).

Figures are drawn on a :class:`matplotlib.figure.Figure` with a ``FigureCanvasAgg``
attached, so nothing here touches pyplot's global state or needs a display.  Lengths
are in metres, times in seconds, errors in millimetres.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from numpy.typing import NDArray

from formation_control.outputs import atomic
from formation_control.sim import metrics
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import SimResult
from formation_control.viz.drawing import (
    OBSTACLE_EDGE,
    OBSTACLE_FACE,
    draw_formation,
    draw_obstacles,
    draw_robots,
    draw_tracks,
    nearby_obstacle_corners,
    robot_colours,
    run_points,
    run_title,
    set_window,
    snapshot_step,
    window,
)

Array = NDArray[np.float64]

__all__ = ["errors_figure", "panel_times", "plot_errors", "plot_trajectory", "trajectory_figure"]

_DPI = 130

LEGEND_ROBOTS = 12
"""Robots named one by one in a legend; a larger fleet gets one entry."""


def _fleet_label(n: int) -> str:
    return f"robots 1-{n} (colour by number, dark to light)"


def _save(fig: Figure, path: str | Path) -> Path:
    out = Path(path)
    FigureCanvasAgg(fig)
    with atomic.replacing(out) as tmp:
        fig.savefig(tmp, dpi=_DPI)
    return out


# ----------------------------------------------------------------------- panel choice


LARGE_FLEET = 40
"""Above this many robots a close-up shows a square of :data:`CLOSE_UP_SIDE` round one
robot (the one closest to an obstacle), not the whole fleet."""
CLOSE_UP_SIDE = 8.0
"""m: the side of a large fleet's close-up."""


def panel_times(setup: Setup, result: SimResult) -> tuple[list[int], list[str], int]:
    """Sample indices and labels of the three trajectory panels, and the robot a large
    fleet's close-ups follow.

    With obstacles: the sample of minimum robot-obstacle clearance ("at the obstacle") and
    the samples a third of the way from the start to it ("before") and from it to the end
    ("after"); the robot is the one of that minimum. Without obstacles: samples at 1/4,
    1/2 and 3/4 of the run, and the robot nearest the fleet's centre at the middle one.
    """
    n_t = result.t.shape[0]
    last = max(n_t - 1, 0)
    if len(setup.obstacles) and setup.n:
        ro = metrics.robot_obstacle_clearance(result, setup)
        k = int(np.argmin(ro.min(axis=1)))
        ks = [round(k - k / 3.0), k, round(k + (last - k) / 3.0)]
        robot = int(np.argmin(ro[k]))
        return ks, ["before the obstacle", "at the obstacle", "after the obstacle"], robot
    ks = [round(last * f) for f in (0.25, 0.5, 0.75)]
    xy = result.xy[ks[1]] if setup.n else np.zeros((1, 2))
    robot = int(np.argmin(np.linalg.norm(xy - xy.mean(axis=0), axis=1)))
    return ks, ["", "", ""], robot


# ------------------------------------------------------------------------ trajectory


def plot_trajectory(setup: Setup, result: SimResult, path: str | Path) -> Path:
    """Draw :func:`trajectory_figure` to ``path`` (PNG); returns the path."""
    return _save(trajectory_figure(setup, result), path)


def trajectory_figure(setup: Setup, result: SimResult) -> Figure:
    """The run's trajectory, Fig. 1 style.

    An overview of the full tracks (one colour per robot), the obstacles and the formation
    at the three panel times, and three close-ups (before / at / after the obstacle, see
    :func:`panel_times`) with the oriented footprints at the panel time, two faded earlier
    snapshots, the formation outline through the slots (dashed) and the slots (+).  A wide
    run puts the overview on top of the close-ups, a compact one beside them.  Axes in
    metres, equal aspect.
    """
    n = setup.n
    colours = robot_colours(n)
    ks, labels, focus = panel_times(setup, result)
    step = snapshot_step(result)
    rb = setup.robot

    all_pts = run_points(setup, result)
    margin = rb.half_diagonal + 0.15
    span = all_pts.max(axis=0) - all_pts.min(axis=0) + 2.0 * margin
    data_aspect = float(span[0] / span[1])

    panel_in = 4.3  # close-up panel size, inches
    if data_aspect >= 2.0:  # wide: overview on top
        width = 3.0 * panel_in
        over_h = float(np.clip(width / data_aspect, 1.6, 5.0))
        over_aspect = width / over_h
        fig = Figure(figsize=(width, over_h + panel_in + 1.6), layout="constrained")
        grid = fig.add_gridspec(2, 3, height_ratios=[over_h, panel_in])
        overview = fig.add_subplot(grid[0, :])
        panels = [fig.add_subplot(grid[1, c]) for c in range(3)]
    else:  # compact: four panels in a row
        over_aspect = float(np.clip(data_aspect, 0.6, 1.6))
        fig = Figure(figsize=(panel_in * (3.0 + over_aspect), panel_in + 1.4), layout="constrained")
        grid = fig.add_gridspec(1, 4, width_ratios=[over_aspect, 1.0, 1.0, 1.0])
        overview = fig.add_subplot(grid[0, 0])
        panels = [fig.add_subplot(grid[0, c]) for c in range(1, 4)]

    # Overview.
    draw_tracks(overview, result, colours, lw=1.2)
    draw_obstacles(overview, setup.obstacles)
    for k in ks:
        draw_robots(overview, setup, result, k, colours, alpha=0.85)
        draw_formation(overview, setup, result, k, alpha=0.8)
        c = result.xy[k].mean(axis=0)
        overview.annotate(
            f"{result.t[k]:.1f} s",
            xy=(float(c[0]), float(c[1])),
            xytext=(0, 16) if data_aspect >= 2.0 else (18, 0),
            textcoords="offset points",
            ha="center" if data_aspect >= 2.0 else "left",
            va="bottom" if data_aspect >= 2.0 else "center",
            fontsize=8,
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "0.6", "alpha": 0.85},
            zorder=6,
        )
    set_window(overview, window(all_pts, margin, over_aspect))
    overview.set_title("full tracks", fontsize=10)
    overview.set_xlabel("x / m")
    overview.set_ylabel("y / m")
    overview.grid(True, lw=0.4, alpha=0.5)

    # Close-ups.
    for ax, k, label in zip(panels, ks, labels, strict=True):
        draw_tracks(ax, result, colours, lw=0.8)
        draw_obstacles(ax, setup.obstacles)
        earlier = [(k - 2 * step, 0.15), (k - step, 0.3)]
        shown = [j for j, _ in earlier if j >= 0]
        for j, alpha in earlier:
            if j >= 0:
                draw_robots(ax, setup, result, j, colours, alpha=alpha)
                draw_formation(ax, setup, result, j, alpha=0.25)
        draw_robots(ax, setup, result, k, colours, alpha=0.9)
        draw_formation(ax, setup, result, k, alpha=0.9)
        if n > LARGE_FLEET:  # a square round one robot
            half = 0.5 * CLOSE_UP_SIDE
            pts_k = result.xy[k, focus] + np.array([[-half, -half], [half, half]])
        else:
            pts_k = np.vstack([result.xy[[*shown, k]].reshape(-1, 2), result.slot_xy[k]])
            pts_k = np.vstack([pts_k, *nearby_obstacle_corners(setup.obstacles, pts_k, 0.3)])
        set_window(ax, window(pts_k, margin, 1.0))
        when = f"t = {result.t[k]:.1f} s"
        ax.set_title(f"{label}, {when}" if label else when, fontsize=10)
        ax.set_xlabel("x / m")
        ax.set_ylabel("y / m")
        ax.grid(True, lw=0.4, alpha=0.5)

    handles: list[Line2D | Patch] = [
        Line2D([], [], color=colours[i], lw=2.0, label=f"robot {i + 1}") for i in range(n)
    ]
    if n > LEGEND_ROBOTS:  # a large fleet: one entry for the colour scale
        handles = [Line2D([], [], color=colours[n // 2], lw=2.0, label=_fleet_label(n))]
    handles.append(Line2D([], [], color="black", ls="--", marker="+", label="formation slots"))
    if len(setup.obstacles):
        handles.append(Patch(facecolor=OBSTACLE_FACE, edgecolor=OBSTACLE_EDGE, label="obstacle"))
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 8), fontsize=9)
    detail = f"noise {setup.noise.name}; faded snapshots every {step * _dt(result):.1f} s"
    fig.suptitle(run_title(setup, detail), fontsize=11)
    return fig


def _dt(result: SimResult) -> float:
    return float(result.t[1] - result.t[0]) if result.t.shape[0] > 1 else 0.0


# ---------------------------------------------------------------------------- errors


def plot_errors(setup: Setup, result: SimResult, path: str | Path) -> Path:
    """Draw :func:`errors_figure` to ``path`` (PNG); returns the path."""
    return _save(errors_figure(setup, result), path)


def close_up_top(err_mm: Array, t: Array, setup: Setup, paper_max_mm: float | None = None) -> float:
    """Upper limit (mm) of the close-up of the small errors.

    ``max(2.5 x threshold, 3 x the 95th percentile of the steady-state errors of the
    robots that settle, 1.25 x the paper's largest value)``: a robot settles when its own
    steady-state p95 is below the recovery threshold, so a robot that never recovers
    leaves the scale alone (its line leaves the panel). err_mm (T+1, N) mm, t (T+1,) s."""
    thr_mm = setup.recovery_threshold * 1000.0
    top = 2.5 * thr_mm
    steady = np.zeros(t.shape, dtype=bool)
    for a, b in setup.steady_windows:
        steady |= (t >= a) & (t <= b)
    if steady.any() and err_mm.shape[1]:
        window = err_mm[steady]
        settled = np.percentile(window, 95, axis=0) < thr_mm  # NaN: not settled
        if settled.any():
            top = max(top, 3.0 * float(np.percentile(window[:, settled], 95)))
    if paper_max_mm is not None:
        top = max(top, 1.25 * paper_max_mm)
    return top


def errors_figure(setup: Setup, result: SimResult) -> Figure:
    """The tracking error (mm) of every robot over time.

    Top: the full range.  Bottom: a close-up of the small errors (scale:
    :func:`close_up_top`; robots above it at the end are named in the panel) with the
    recovery threshold (dotted), the grey steady-state windows, the hatched interval in
    which a robot passes an obstacle (clearance below ``setup.passing_radius``), the
    recovery instant and, when ``setup.paper_table`` is set, the paper's Table 1 values
    as open markers at ``setup.table_times``.
    """
    t = result.t
    err_mm = metrics.tracking_error(result) * 1000.0
    n = setup.n
    colours = robot_colours(n)
    thr_mm = setup.recovery_threshold * 1000.0

    passing_span: tuple[float, float] | None = None
    recovery: float | None = None
    if len(setup.obstacles) and n:
        ro = metrics.robot_obstacle_clearance(result, setup)
        near = np.flatnonzero(np.any(ro < setup.passing_radius, axis=1))
        t_pass = metrics.passing_time(result, setup)
        if near.size and t_pass is not None:
            passing_span = (float(t[near[0]]), t_pass)
        recovery = metrics.recovery_time(result.error, t, t_pass, setup.recovery_threshold)

    paper: list[tuple[int, Array, Array]] = []
    for i in range(n):
        vals = setup.paper_table.get(f"E{i + 1}")
        if vals:
            m = min(len(vals), len(setup.table_times))
            paper.append((i, np.asarray(setup.table_times[:m], float), np.asarray(vals[:m], float)))

    fig = Figure(figsize=(11.0, 7.5), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=[1.0, 1.3])
    paper_max = max(float(v.max()) for _, _, v in paper) if paper else None
    zoom_top = close_up_top(err_mm, t, setup, paper_max)

    for ax in (top, bottom):
        for j, (a, b) in enumerate(setup.steady_windows):
            ax.axvspan(
                a,
                b,
                color="0.5",
                alpha=0.15,
                lw=0,
                label="steady-state window" if j == 0 else None,
            )
        if passing_span is not None:
            ax.axvspan(
                *passing_span,
                facecolor="none",
                edgecolor="0.55",
                hatch="///",
                lw=0,
                label="passing the obstacle",
            )
            if recovery is not None:
                ax.axvline(
                    passing_span[1] + recovery,
                    color="black",
                    ls="-.",
                    lw=1.0,
                    label=f"recovered (+{recovery:.1f} s)",
                )
        for i in range(n):
            name = f"robot {i + 1}" if n <= LEGEND_ROBOTS else (_fleet_label(n) if i == 0 else None)
            ax.plot(t, err_mm[:, i], color=colours[i], lw=1.0, label=name)
        ax.axhline(
            thr_mm, color="black", ls=":", lw=1.2, label=f"recovery threshold {thr_mm:.0f} mm"
        )
        for j, (i, p_times, p_vals) in enumerate(paper):
            ax.plot(
                p_times,
                p_vals,
                ls="none",
                marker="o",
                mfc="none",
                mec=colours[i],
                mew=1.5,
                ms=7,
                label="paper Table 1" if j == 0 else None,
            )
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.set_ylabel("tracking error / mm")

    top.set_ylim(bottom=0.0)
    top.set_title(
        f"{setup.name}: tracking error |p_i - p_i*| (noise {setup.noise.name})", fontsize=11
    )
    bottom.set_ylim(0.0, zoom_top)
    above = [i for i in range(n) if t.size and not err_mm[-1, i] <= zoom_top]
    if above:
        shown = ", ".join(str(i + 1) for i in above[:8]) + (", ..." if len(above) > 8 else "")
        bottom.text(
            0.99,
            0.97,
            f"above this scale at the end: robot{'s' if len(above) > 1 else ''} {shown}",
            transform=bottom.transAxes,
            ha="right",
            va="top",
            fontsize=8,
        )
    bottom.set_title("close-up of the small errors", fontsize=10)
    bottom.set_xlabel("time / s")
    if t.size:
        pad = 0.01 * float(t[-1] - t[0])
        bottom.set_xlim(float(t[0]) - pad, float(t[-1]) + pad)
    handles, names = top.get_legend_handles_labels()
    fig.legend(handles, names, loc="outside lower center", ncols=min(len(names), 5), fontsize=8)
    if paper:
        # Open markers: paper; our value at the same time is on the line of the same colour.
        bottom.text(
            0.01,
            0.97,
            "o = paper's Table 1 (same colour per robot)",
            transform=bottom.transAxes,
            va="top",
            fontsize=8,
        )
    return fig
