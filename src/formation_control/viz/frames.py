"""The frames of an animation: :class:`FrameRenderer` draws one recorded run on a
FigureCanvasAgg, the static content (axes, obstacles) once, and each frame by
restoring that background and redrawing only the moving artists (blitting): robots,
slots, formation outlines, neighbour links, sonar cones, trails and the time.

Units: lengths in metres, times in seconds, angles in radians unless stated otherwise.
"""

from __future__ import annotations

import math
import textwrap

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from numpy.typing import NDArray

from formation_control import formation
from formation_control.control.pairs import neighbour_pairs
from formation_control.geometry import rect_vertices
from formation_control.sim.sensors import SonarRing
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import SimResult
from formation_control.viz.drawing import (
    OBSTACLE_EDGE,
    OBSTACLE_FACE,
    draw_obstacles,
    obstacle_outline,
    robot_colours,
    run_points,
    run_title,
    set_window,
    window,
)

Array = NDArray[np.float64]

#: Length of the trailing tracks in seconds of *video*; times ``speed`` gives simulated s.
TRAIL_VIDEO_S = 2.5
#: Largest axes box, inches (the figure grows around it by the margins below).
_MAX_AX_IN = (12.0, 6.0)
#: Smallest axes box, inches (a very wide or tall run gets empty space instead).
_MIN_AX_IN = (6.0, 1.8)
#: Figure margins left and right of the axes box, inches.
_MARGIN_IN = (0.55, 0.2)
#: Encoded frame sizes are rounded up to this many pixels (H.264 macro blocks).
_BLOCK = 16
_SONAR_ECHO = (1.0, 0.55, 0.0, 0.30)
_SONAR_FREE = (0.35, 0.55, 0.85, 0.035)
_ARC_POINTS = 9


def _round_robot(setup: Setup) -> bool:
    rb = setup.robot
    return rb.radius > 0 and rb.length == 0 and rb.width == 0


def _ceil_block(pixels: float) -> int:
    return int(math.ceil(pixels / _BLOCK - 1e-9)) * _BLOCK


class FrameRenderer:
    """One figure whose moving artists are updated in place for every frame."""

    def __init__(self, setup: Setup, result: SimResult, P: float, dpi: int, speed: float):
        if not dpi > 0:
            raise ValueError(f"dpi must be > 0, got {dpi}")
        if setup.n == 0:
            raise ValueError("cannot animate a run without robots")
        if result.xy.shape[1] != setup.n:
            raise ValueError(f"result has {result.xy.shape[1]} robots, setup {setup.n}")
        self.setup, self.result, self.P = setup, result, float(P)
        rb = setup.robot
        n = setup.n
        dt = float(result.t[1] - result.t[0]) if result.t.size > 1 else 1.0
        self.trail = max(1, round(TRAIL_VIDEO_S * speed / dt))  # samples
        self.colours = robot_colours(n)
        self.front = 0.5 * rb.length + rb.radius  # body centre to front edge, m

        # Body-frame footprint (M, 2) unless it is a plain rectangle (rect_vertices per frame).
        self.template: Array | None = None
        if _round_robot(setup):
            a = np.linspace(0.0, 2.0 * np.pi, 40, endpoint=False)
            self.template = rb.radius * np.stack([np.cos(a), np.sin(a)], axis=1)
        elif rb.radius > 0:
            core = rect_vertices(np.zeros((1, 2)), np.zeros(1), rb.length, rb.width)[0]
            self.template = obstacle_outline(core, rb.radius, arc_points=16)

        # Formation outline: per group, the hull of its slots (global indices), closed.
        self.rings: list[NDArray[np.intp]] = []
        for g in np.unique(setup.group):
            members = np.flatnonzero(setup.group == g)
            order = members[formation.outline_order(setup.offsets[members])]
            if order.size >= 3:
                order = np.append(order, order[0])
            if order.size >= 2:
                self.rings.append(order)

        # Sonar ring.
        self.sonar = result.sonar_ranges
        if self.sonar is not None:
            s = self.sonar.shape[2]
            ring = setup.sensors.sonar or SonarRing(count=s)
            angles = result.sonar_angles
            if angles is None:
                angles = 2.0 * np.pi * np.arange(s) / s
            self.sonar_angles = np.asarray(angles, dtype=np.float64)
            self.half_cone = min(ring.half_cone, np.pi)
            self.max_range = float(ring.max_range)
            self.arc = np.linspace(-self.half_cone, self.half_cone, _ARC_POINTS)

        # Window: the whole run plus a margin; axes box (inches) with the window's aspect.
        points = run_points(setup, result)
        margin = rb.half_diagonal + 0.25
        span = points.max(axis=0) - points.min(axis=0) + 2.0 * margin
        scale = min(_MAX_AX_IN[0] / span[0], _MAX_AX_IN[1] / span[1])  # inches per metre
        ax_in = (max(span[0] * scale, _MIN_AX_IN[0]), max(span[1] * scale, _MIN_AX_IN[1]))
        left, right = _MARGIN_IN[0] * dpi, _MARGIN_IN[1] * dpi  # px
        self.width = _ceil_block(ax_in[0] * dpi + left + right)

        # Margin texts, measured at the final width: title + time stamp on top, legend below.
        fig = Figure(figsize=((self.width + 0.25) / dpi, 4.0), dpi=dpi)
        self.canvas = FigureCanvasAgg(fig)
        self.fig = fig
        renderer = self.canvas.get_renderer()
        pad = 0.08 * dpi  # px
        self.stamp = fig.text(
            1.0 - right / self.width,
            0.0,
            f"t = {result.t[-1]:5.1f} s",
            ha="right",
            va="top",
            fontsize=10,
            family="monospace",
            animated=True,
        )
        room = self.width - left - right - self.stamp.get_window_extent(renderer).width - 2 * pad
        title_text = run_title(setup, f"x{speed:g} real time")
        title = fig.text(left / self.width, 0.0, title_text, ha="left", va="top", fontsize=8)
        chars = len(title_text)
        while title.get_window_extent(renderer).width > room and chars > 20:
            chars = int(chars * 0.9)
            title.set_text(textwrap.fill(title_text, chars))
        legend = self._legend(fig, left / self.width, self.width - left - right, renderer)
        top = max(title.get_window_extent(renderer).height, 14.0 * dpi / 72.0) + 2 * pad
        bottom = legend.get_window_extent(renderer).height + 0.42 * dpi  # + tick labels

        # Final figure size (a multiple of the block size) and axes.
        self.height = _ceil_block(ax_in[1] * dpi + bottom + top)
        # +0.25 px: Agg truncates width * dpi to an int; keep exactly width x height.
        fig.set_size_inches((self.width + 0.25) / dpi, (self.height + 0.25) / dpi)
        title.set_y(1.0 - pad / self.height)
        self.stamp.set_y(1.0 - pad / self.height)
        ax_w, ax_h = self.width - left - right, self.height - bottom - top
        ax = fig.add_axes((left / self.width, bottom / self.height,
                           ax_w / self.width, ax_h / self.height))  # fmt: skip
        self.ax = ax
        set_window(ax, window(points, margin, ax_w / ax_h))
        ax.set_xlabel("x / m", fontsize=8, labelpad=1)
        ax.set_ylabel("y / m", fontsize=8, labelpad=2)
        ax.tick_params(labelsize=7, pad=2)
        ax.grid(True, lw=0.4, alpha=0.4)
        ax.set_axisbelow(True)

        # Static content.
        draw_obstacles(ax, setup.obstacles)

        # Moving artists, drawn in this order on top of the background.
        self.cones = PolyCollection([], edgecolors="none", zorder=1.5, animated=True)
        self.tracks = LineCollection(
            [], colors=self.colours, lw=1.0, alpha=0.8, zorder=1.8, animated=True
        )
        self.links = LineCollection([], colors="0.45", lw=0.7, zorder=2.5, animated=True)
        self.outline = LineCollection(
            [], colors="black", lw=0.9, linestyles="--", alpha=0.8, zorder=6, animated=True
        )
        (self.slots,) = ax.plot(
            [], [], ls="none", marker="x", ms=4.5, mew=1.0, color="black", zorder=6.2, animated=True
        )
        self.bodies = PolyCollection(
            [],
            facecolors=self.colours,
            edgecolors="black",
            linewidths=0.6,
            alpha=0.9,
            zorder=4,
            animated=True,
        )
        self.ticks = LineCollection([], colors="black", lw=1.4, zorder=5, animated=True)
        for coll in (self.cones, self.tracks, self.links, self.outline, self.bodies, self.ticks):
            ax.add_collection(coll, autolim=False)
        # Slots and outline on top of the bodies: the tracking error stays visible.
        self.moving = [self.cones, self.tracks, self.links, self.bodies, self.ticks,
                       self.outline, self.slots]  # fmt: skip

        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(fig.bbox)

    def _legend(self, fig: Figure, x0: float, room: float, renderer: RendererAgg) -> Legend:
        """The legend below the axes, in as few rows as fit into ``room`` pixels."""
        n = self.setup.n
        shown = n if n <= 10 else 0  # a large fleet: no per-robot entries
        handles: list[Line2D | Patch] = [
            Patch(facecolor=self.colours[i], edgecolor="black", lw=0.6, label=f"robot {i + 1}")
            for i in range(shown)
        ]
        handles += [
            Line2D([], [], ls="none", marker="x", color="black", ms=4.5, label="slot"),
            Line2D([], [], ls="--", color="black", lw=0.9, label="formation"),
            Line2D([], [], color="0.45", lw=0.7, label=f"neighbours (< {self.P:g} m)"),
        ]
        if len(self.setup.obstacles):
            handles.append(
                Patch(facecolor=OBSTACLE_FACE, edgecolor=OBSTACLE_EDGE, label="obstacle")
            )
        if self.sonar is not None:
            handles += [
                Patch(facecolor=_SONAR_ECHO, label="sonar echo"),
                Patch(facecolor=_SONAR_FREE, edgecolor="0.7", lw=0.5, label="sonar, no echo"),
            ]
        for ncols in range(len(handles), 0, -1):
            legend = fig.legend(
                handles=handles,
                loc="lower left",
                bbox_to_anchor=(x0, 0.0),
                ncols=ncols,
                fontsize=7,
                frameon=False,
                handlelength=1.6,
                columnspacing=1.2,
                borderaxespad=0.2,
            )
            if ncols == 1 or legend.get_window_extent(renderer).width <= room:
                return legend
            legend.remove()
        raise AssertionError("unreachable")

    # -------------------------------------------------------------------- one frame

    def footprints(self, k: int) -> Array:
        """(N, M, 2) footprint outlines at sample k, m."""
        xy, th = self.result.xy[k], self.result.theta[k]
        if self.template is None:
            rb = self.setup.robot
            return rect_vertices(xy, th, rb.length, rb.width)
        c, s = np.cos(th)[:, None], np.sin(th)[:, None]
        tx, ty = self.template[:, 0], self.template[:, 1]
        return np.stack([xy[:, :1] + c * tx - s * ty, xy[:, 1:] + s * tx + c * ty], axis=2)

    def update(self, k: int) -> None:
        """Set every moving artist to sample ``k``."""
        r = self.result
        xy, th = r.xy[k], r.theta[k]
        heading = np.stack([np.cos(th), np.sin(th)], axis=1)

        self.bodies.set_verts(list(self.footprints(k)))
        self.ticks.set_segments(list(np.stack([xy, xy + self.front * heading], axis=1)))
        k0 = max(0, k - self.trail)
        self.tracks.set_segments([r.xy[k0 : k + 1, i] for i in range(xy.shape[0])])
        i, j = neighbour_pairs(xy, self.P)
        self.links.set_segments(list(np.stack([xy[i], xy[j]], axis=1)))
        slots = r.slot_xy[k]
        self.outline.set_segments([slots[ring] for ring in self.rings])
        self.slots.set_data(slots[:, 0], slots[:, 1])
        if self.sonar is not None:
            ranges = np.nan_to_num(self.sonar[k], nan=self.max_range)  # (N, S)
            ranges = np.clip(ranges, 0.0, self.max_range)
            a = th[:, None, None] + self.sonar_angles[None, :, None] + self.arc  # (N, S, A)
            rim = np.stack([np.cos(a), np.sin(a)], axis=3) * ranges[..., None, None]
            rim = rim + xy[:, None, None, :]
            apex = np.broadcast_to(xy[:, None, None, :], (*ranges.shape, 1, 2))
            wedges = np.concatenate([apex, rim], axis=2).reshape(-1, _ARC_POINTS + 1, 2)
            echo = ranges.reshape(-1) < self.max_range * (1.0 - 1e-6)
            self.cones.set_verts(list(wedges))
            self.cones.set_facecolor([_SONAR_ECHO if e else _SONAR_FREE for e in echo])
        self.stamp.set_text(f"t = {r.t[k]:5.1f} s")

    def render(self, k: int) -> memoryview:
        """RGBA pixels (height, width, 4) of the frame at sample ``k``; the buffer is reused
        by the next call."""
        self.update(k)
        self.canvas.restore_region(self.background)
        for artist in self.moving:
            self.ax.draw_artist(artist)
        self.fig.draw_artist(self.stamp)
        return self.canvas.buffer_rgba()

    def frame_array(self, k: int) -> NDArray[np.uint8]:
        """(height, width, 3) RGB copy of the frame at sample ``k``."""
        return np.asarray(self.render(k))[:, :, :3].copy()


# ---------------------------------------------------------------------------- writers
