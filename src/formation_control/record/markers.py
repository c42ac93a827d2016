"""The markers of a recording: obstacles, formation outlines and robot footprints
(``visualization_msgs/msg/Marker``; see :mod:`formation_control.record.rosbag`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from formation_control.formation import outline_order
from formation_control.geometry import Shapes
from formation_control.model import RobotParams
from formation_control.record.messages import Messages
from formation_control.sim.setup import Setup

__all__ = [
    "LINE_WIDTH",
    "MARKER_HEIGHT",
    "footprint_markers",
    "formation_markers",
    "obstacle_markers",
    "outlines",
]

Array = NDArray[np.float64]

MARKER_HEIGHT = 0.2
"""Height of the obstacle and footprint CYLINDER / CUBE markers, m."""
LINE_WIDTH = 0.02
"""Width of the LINE_STRIP markers (polygons, formation outline), m."""

_OBSTACLE_COLOR = (0.85, 0.25, 0.2, 0.8)
_FOOTPRINT_COLOR = (0.3, 0.3, 0.3, 0.6)
_FORMATION_COLORS = (
    (0.12, 0.47, 0.71, 1.0),
    (1.0, 0.5, 0.05, 1.0),
    (0.17, 0.63, 0.17, 1.0),
    (0.58, 0.4, 0.74, 1.0),
)


def _distinct(verts: Array) -> Array:
    """Vertices without consecutive repeats (the padding of a Shapes row)."""
    keep = np.ones(len(verts), dtype=bool)
    keep[1:] = np.any(verts[1:] != verts[:-1], axis=1)
    out = verts[keep]
    if len(out) > 1 and np.array_equal(out[0], out[-1]):
        out = out[:-1]
    return out


def _points(m: Messages, xy: Array | list[list[float]], closed: bool) -> list[Any]:
    pts = [m.point(float(p[0]), float(p[1])) for p in xy]
    if closed and len(pts) >= 3:
        pts.append(pts[0])
    return pts


def obstacle_markers(m: Messages, obstacles: Shapes, header: Any) -> list[Any]:
    """One marker per obstacle (``ns`` "obstacles", ``id`` its index): circle ->
    CYLINDER, rectangle -> CUBE (rounding added to its size), polygon -> closed
    LINE_STRIP, wall -> LINE_STRIP as wide as the wall is thick."""
    out = []
    h = MARKER_HEIGHT
    for j, kind in enumerate(obstacles.kind):
        verts = _distinct(obstacles.vertices[j])
        r = float(obstacles.radius[j])
        common: dict[str, Any] = {"color": _OBSTACLE_COLOR}
        if kind == "circle":
            c = verts[0]
            pose = m.pose(float(c[0]), float(c[1]), 0.0, z=h / 2)
            out.append(
                m.marker(
                    header, "obstacles", j, "CYLINDER", scale=(2 * r, 2 * r, h), pose=pose, **common
                )
            )
        elif kind == "rectangle":
            v = obstacles.vertices[j][:4]  # rear-right, front-right, front-left, rear-left
            c = v.mean(axis=0)
            along, across = v[1] - v[0], v[2] - v[1]
            length, width = float(np.hypot(*along)), float(np.hypot(*across))
            if length > 0:
                yaw = math.atan2(along[1], along[0])
            elif width > 0:
                yaw = math.atan2(across[1], across[0]) - math.pi / 2
            else:
                yaw = 0.0
            pose = m.pose(float(c[0]), float(c[1]), yaw, z=h / 2)
            scale = (length + 2 * r, width + 2 * r, h)
            out.append(m.marker(header, "obstacles", j, "CUBE", scale=scale, pose=pose, **common))
        elif kind == "wall":
            pts = _points(m, obstacles.vertices[j][:2], closed=False)
            scale = (max(2 * r, LINE_WIDTH), 0.0, 0.0)
            out.append(
                m.marker(header, "obstacles", j, "LINE_STRIP", scale=scale, points=pts, **common)
            )
        else:  # polygon
            pts = _points(m, verts, closed=True)
            scale = (LINE_WIDTH, 0.0, 0.0)
            out.append(
                m.marker(header, "obstacles", j, "LINE_STRIP", scale=scale, points=pts, **common)
            )
    return out


def outlines(setup: Setup) -> list[list[int]]:
    """Per formation group, the robot indices along its outline (closing index included)."""
    out: list[list[int]] = []
    for g in range(int(setup.group.max()) + 1 if setup.n else 0):
        members = np.flatnonzero(setup.group == g)
        if members.size == 0:
            out.append([])
            continue
        order = members[outline_order(setup.offsets[members])].tolist()
        if len(order) >= 3:
            order.append(order[0])
        out.append([int(i) for i in order])
    return out


def formation_markers(
    m: Messages, groups: list[list[int]], slot_k: list[list[float]], header: Any
) -> list[Any]:
    """The formation outline of each group (``ns`` "formation", ``id`` the group) through
    the slots of one sample, a LINE_STRIP."""
    return [
        m.marker(
            header,
            "formation",
            g,
            "LINE_STRIP",
            scale=(LINE_WIDTH, 0.0, 0.0),
            color=_FORMATION_COLORS[g % len(_FORMATION_COLORS)],
            points=_points(m, [slot_k[i] for i in idx], closed=False),
        )
        for g, idx in enumerate(groups)
        if idx
    ]


def footprint_markers(
    m: Messages, robot: RobotParams, frames: list[str], stamp_ns: int
) -> list[Any]:
    """One marker per robot (``ns`` "footprint", ``id`` the robot's index) in its own
    base_link frame, frame-locked so that viewers move it with the frame's transform: a
    CUBE of the footprint's length (along +x) and width, rounding added, or a CYLINDER for
    a round robot; ``MARKER_HEIGHT`` high, standing on z = 0."""
    h = MARKER_HEIGHT
    if robot.length == 0 and robot.width == 0:
        kind, scale = "CYLINDER", (2 * robot.radius, 2 * robot.radius, h)
    else:
        r2 = 2 * robot.radius
        kind, scale = "CUBE", (robot.length + r2, robot.width + r2, h)
    return [
        m.marker(
            m.header(stamp_ns, frame),
            "footprint",
            i,
            kind,
            scale=scale,
            color=_FOOTPRINT_COLOR,
            pose=m.pose(0.0, 0.0, 0.0, z=h / 2),
            frame_locked=True,
        )
        for i, frame in enumerate(frames)
    ]
