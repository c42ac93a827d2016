"""Drawing primitives shared by the figures (:mod:`.plots`) and the animation frames
(:mod:`.frames`): obstacles, robots, formation outlines, tracks, the window round a run,
and the robots' colours (a palette colour-blind readers can separate).

Lengths are in metres.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import Collection, EllipseCollection, LineCollection, PolyCollection
from matplotlib.patches import Circle, Polygon
from numpy.typing import NDArray

from formation_control import formation
from formation_control.geometry import Shapes, rect_vertices
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import SimResult

Array = NDArray[np.float64]

OBSTACLE_FACE = "0.35"
OBSTACLE_EDGE = "black"


OKABE_ITO = ("#E69F00", "#56B4E9", "#009E73", "#0072B2", "#D55E00", "#CC79A7", "#F0E442")
"""Okabe and Ito's colour-blind-safe palette (orange, sky blue, bluish green, blue,
vermillion, reddish purple, yellow), without its black: black draws the slots and
headings."""


def robot_colours(n: int) -> list[tuple[float, float, float, float]]:
    """RGBA colour of each of ``n`` robots, readers with a colour-vision deficiency
    included: :data:`OKABE_ITO` for up to 7 robots, else evenly along ``cividis`` (a map
    whose lightness rises steadily, so neighbours differ in lightness, not only hue)."""
    from matplotlib import colormaps
    from matplotlib.colors import to_rgba

    if n <= len(OKABE_ITO):
        return [to_rgba(c) for c in OKABE_ITO[:n]]
    cmap = colormaps["cividis"]
    return [cmap(x) for x in np.linspace(0.0, 0.9, n)]


def run_title(setup: Setup, detail: str) -> str:
    """``"name: description (detail)"``, or ``"name (detail)"`` when the description is
    empty or blank."""
    text = setup.description.strip()
    return f"{setup.name}: {text} ({detail})" if text else f"{setup.name} ({detail})"


def obstacle_outline(verts: Array, radius: float, arc_points: int = 48) -> Array:
    """(M, 2) boundary of a rounded convex polygon: vertices (V, 2) + disc of ``radius``."""
    pts = np.unique(verts, axis=0)
    if radius <= 0:
        if pts.shape[0] < 3:
            return pts
        from scipy.spatial import ConvexHull

        return np.asarray(pts[ConvexHull(pts).vertices])
    ang = np.linspace(0.0, 2.0 * np.pi, arc_points, endpoint=False)
    ring = radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    cloud = (pts[:, None, :] + ring[None, :, :]).reshape(-1, 2)
    from scipy.spatial import ConvexHull

    return np.asarray(cloud[ConvexHull(cloud).vertices])


def draw_obstacles(ax: Axes, obstacles: Shapes) -> None:
    for verts, radius, kind in zip(
        obstacles.vertices, obstacles.radius, obstacles.kind, strict=True
    ):
        style = {"facecolor": OBSTACLE_FACE, "edgecolor": OBSTACLE_EDGE, "lw": 1.0, "zorder": 2}
        if kind == "circle":
            ax.add_patch(Circle((float(verts[0, 0]), float(verts[0, 1])), float(radius), **style))
            continue
        outline = obstacle_outline(np.asarray(verts), float(radius))
        if outline.shape[0] >= 3:
            ax.add_patch(Polygon(outline, closed=True, **style))
        else:  # a bare segment or point (wall of zero thickness)
            ax.plot(outline[:, 0], outline[:, 1], color=OBSTACLE_EDGE, lw=3.0, zorder=2)


def draw_robots(
    ax: Axes,
    setup: Setup,
    result: SimResult,
    k: int,
    colours: list[tuple[float, float, float, float]],
    alpha: float,
) -> None:
    """Every robot's footprint at sample k (one collection of polygons, or of circles for
    round robots) and a black heading tick from its centre to its front."""
    rb = setup.robot
    xy, theta = result.xy[k], result.theta[k]
    style: dict[str, Any] = dict(
        facecolors=colours, edgecolors=colours, alpha=alpha, linewidths=1.0, zorder=4
    )
    if rb.radius > 0 and rb.length == 0 and rb.width == 0:
        bodies: Collection = EllipseCollection(
            2.0 * rb.radius, 2.0 * rb.radius, 0.0, units="xy", offsets=xy,
            offset_transform=ax.transData, **style,
        )  # fmt: skip
    else:
        bodies = PolyCollection(list(rect_vertices(xy, theta, rb.length, rb.width)), **style)
    ax.add_collection(bodies)
    heading = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    tip = xy + (0.5 * rb.length + rb.radius) * heading
    ticks = LineCollection(
        list(np.stack([xy, tip], axis=1)), colors="black", linewidths=1.0,
        alpha=min(1.0, alpha + 0.2), zorder=5,
    )  # fmt: skip
    ax.add_collection(ticks)


def draw_formation(ax: Axes, setup: Setup, result: SimResult, k: int, alpha: float) -> None:
    """Every formation's outline (its slots' convex hull, dashed) and its slots (+) at
    sample k: one collection of outlines, one marker line."""
    rings = []
    for g in np.unique(setup.group):
        members = np.flatnonzero(setup.group == g)
        ring = result.slot_xy[k, members[formation.outline_order(setup.offsets[members])]]
        rings.append(np.vstack([ring, ring[:1]]) if ring.shape[0] >= 3 else ring)
    ax.add_collection(
        LineCollection(
            rings, linestyles="--", colors="black", linewidths=1.0, alpha=alpha, zorder=3
        )  # fmt: skip
    )
    ax.plot(
        result.slot_xy[k, :, 0],
        result.slot_xy[k, :, 1],
        ls="none",
        marker="+",
        color="black",
        ms=6,
        alpha=alpha,
        zorder=3,
    )


def draw_tracks(
    ax: Axes, result: SimResult, colours: list[tuple[float, float, float, float]], lw: float
) -> None:
    """Every robot's path over the run, one collection of N polylines."""
    paths = np.ascontiguousarray(np.swapaxes(result.xy, 0, 1))  # (N, T, 2)
    ax.add_collection(LineCollection(list(paths), colors=colours, linewidths=lw, zorder=1))
    ax.update_datalim(result.xy.reshape(-1, 2))
    ax.autoscale_view()


def snapshot_step(result: SimResult) -> int:
    """Samples between faded snapshots: the time the formation needs for ~0.4 m."""
    t = result.t
    if t.shape[0] < 2:
        return 1
    dt = float(t[1] - t[0])
    centre = result.slot_xy.mean(axis=1)
    speed = np.linalg.norm(np.diff(centre, axis=0), axis=1) / dt
    moving = speed[speed > 1e-3]
    v = float(np.median(moving)) if moving.size else 0.0
    seconds = 3.0 if v <= 0 else float(np.clip(0.4 / v, 1.0, 10.0))
    return max(1, round(seconds / dt))


def window(points: Array, margin: float, aspect: float) -> tuple[float, float, float, float]:
    """Bounding box of ``points`` (M, 2) plus ``margin`` (m), grown to width/height ``aspect``
    about its centre (so that an equal-aspect axes box of that shape is filled)."""
    lo = points.min(axis=0) - margin
    hi = points.max(axis=0) + margin
    w, h = float(hi[0] - lo[0]), float(hi[1] - lo[1])
    cx, cy = 0.5 * float(lo[0] + hi[0]), 0.5 * float(lo[1] + hi[1])
    if w / h < aspect:
        w = h * aspect
    else:
        h = w / aspect
    return cx - 0.5 * w, cx + 0.5 * w, cy - 0.5 * h, cy + 0.5 * h


def nearby_obstacle_corners(obstacles: Shapes, points: Array, reach: float) -> list[Array]:
    """Bounding-box corners (2, 2) of the obstacles whose boxes come within ``reach`` (m)
    of the bounding box of ``points`` (M, 2): drawn whole in a close-up."""
    if not len(obstacles):
        return []
    lo = points.min(axis=0) - reach
    hi = points.max(axis=0) + reach
    b = obstacles.bounds()
    near = np.all(b[:, :2] <= hi, axis=1) & np.all(b[:, 2:] >= lo, axis=1)
    return [np.stack([row[:2], row[2:]]) for row in b[near]]


def set_window(ax: Axes, window: tuple[float, float, float, float]) -> None:
    x0, x1, y0, y1 = window
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")


# ------------------------------------------------------------------------ trajectory


def run_points(setup: Setup, result: SimResult) -> Array:
    """(M, 2) points the pictures of a run must show: every robot position and slot of
    the run, and the corners of the obstacles' bounding boxes, m."""
    pts = [result.xy.reshape(-1, 2), result.slot_xy.reshape(-1, 2)]
    if len(setup.obstacles):
        bnd = setup.obstacles.bounds()
        pts += [bnd[:, :2], bnd[:, 2:]]
    return np.vstack(pts)
