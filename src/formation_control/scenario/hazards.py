"""Warnings about a scenario's world: things a run can go ahead with, but a user most
likely did not mean. ``formation validate`` and ``formation run`` print them, one line
each (``formation: warning: FILE:LINE: key.path: ...``); the run goes ahead.

* **narrow gap**: two obstacles with a gap between them (clearance > 0) narrower than
  the robot's footprint (its width, rounding included), within reach of a formation's
  path (the gap's middle within the formation's largest slot offset plus the robot's
  half-diagonal of a leader's path): no robot fits through that door.
* **goal slot in an obstacle**: a slot at the leader's final waypoint (the leader's
  pose at the end of its path) inside an obstacle, or so close to one that the robot
  overlaps it at every heading (nearer than half the footprint's shorter side).
* **path through an obstacle**: a leader's path (its rounded corners included) crosses
  an obstacle.

Distances in m. Robot indices count from 0, as in the file's ``leader.robot``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from formation_control import geometry
from formation_control.formation.leader import PolylineLeader
from formation_control.scenario.errors import Path_, Problem
from formation_control.sim.setup import Setup

Array = NDArray[np.float64]

__all__ = ["MAX_EACH", "PATH_STEP", "goal_slots", "hazards", "leader_path"]

MAX_EACH = 10
"""Warnings listed at most of each kind; one more line counts the rest."""
PATH_STEP = 0.05
"""Spacing of the points a leader's path is checked at (m; chords of its arcs)."""
_MAX_POINTS = 40_000  # a longer path is checked at a wider spacing (its lines stay exact)


def _at(p: Array) -> str:
    """``"(x, y)"`` of a point, 0.01 m, without a ``-0.00``."""
    return f"({round(float(p[0]), 2) + 0.0:.2f}, {round(float(p[1]), 2) + 0.0:.2f})"


def _where(g: int, key: str) -> Path_:
    """Key path of section ``key`` of formation ``g``."""
    return (key,) if g == 0 else ("groups", g - 1, key)


def leader_path(leader: PolylineLeader) -> Array:
    """(P, 2) points along ``leader``'s path, start to end, at most :data:`PATH_STEP`
    apart (wider for paths over 1 km): the chords between them follow the path, exactly
    on its straight parts."""
    # Sampled evenly in time: over a trapezoid (or triangle) profile the top speed times
    # the driving time is at most twice the length, so 2 L / PATH_STEP intervals are enough.
    count = int(min(_MAX_POINTS, max(2, np.ceil(2.0 * leader.length / PATH_STEP) + 1)))
    t = np.linspace(leader.start_time, leader.duration, count)
    return np.asarray(leader.sample(t).xy)


def goal_slots(setup: Setup) -> Array:
    """(N, 2) every robot's slot when its leader is at the end of its path, m (along
    the path for the robots that follow it)."""
    xy = np.zeros((setup.n, 2))
    for g, leader in enumerate(setup.leaders):
        members = np.flatnonzero(setup.group == g)
        xy[members] = setup.slots(leader.duration).xy[members]
    return xy


def _near_boxes(lo: Array, hi: Array, box: Array, pad: float) -> tuple[NDArray[np.intp], ...]:
    """(a, k) index pairs whose boxes ``lo..hi`` (A, 2) and ``box`` (K, 4) come within
    ``pad`` (m) of each other."""
    near = (
        (lo[:, None, 0] <= box[None, :, 2] + pad)
        & (hi[:, None, 0] >= box[None, :, 0] - pad)
        & (lo[:, None, 1] <= box[None, :, 3] + pad)
        & (hi[:, None, 1] >= box[None, :, 1] - pad)
    )
    return tuple(np.nonzero(near))


def _capped(found: list[Problem], what: str) -> list[Problem]:
    """The first :data:`MAX_EACH` of ``found``, and a line counting the rest (at the
    section of the first one left out)."""
    if len(found) <= MAX_EACH:
        return found
    rest = len(found) - MAX_EACH
    where = found[MAX_EACH].path[:1]
    return [*found[:MAX_EACH], Problem(where, f"... and {rest} more {what}")]


def _paths(setup: Setup) -> tuple[list[Problem], list[Array]]:
    """Warnings for leader paths through obstacles, and every leader's path points."""
    obs = setup.obstacles
    box = obs.bounds() if len(obs) else np.zeros((0, 4))
    found: list[Problem] = []
    points = []
    for g, leader in enumerate(setup.leaders):
        pts = leader_path(leader)
        points.append(pts)
        if len(obs) == 0:
            continue
        seg, k = _near_boxes(np.minimum(pts[:-1], pts[1:]), np.maximum(pts[:-1], pts[1:]), box, 0.0)
        if seg.size == 0:
            continue
        chords = np.stack([pts[seg], pts[seg + 1]], axis=1)  # (P, 2, 2) segments
        clear = geometry.clearance(chords, 0.0, obs.vertices[k], obs.radius[k])[0]
        hit = clear <= 0.0
        for kk in np.unique(k[hit]):
            first = int(seg[hit & (k == kk)].min())
            found.append(
                Problem(
                    _where(g, "leader"),
                    f"the path runs through obstacle {int(kk)} (near {_at(pts[first + 1])}): the "
                    "robots leave their slots to pass it",
                )
            )
    return _capped(found, "paths through obstacles"), points


def _goals(setup: Setup) -> list[Problem]:
    """Warnings for goal slots inside (or at every heading touching) an obstacle."""
    obs, rb = setup.obstacles, setup.robot
    if len(obs) == 0 or setup.n == 0 or not setup.leaders:
        return []
    goal = goal_slots(setup)
    half = 0.5 * min(rb.length, rb.width) + rb.radius
    i, k = _near_boxes(goal, goal, obs.bounds(), half)
    if i.size == 0:
        return []
    clear = geometry.clearance(goal[i][:, None, :], 0.0, obs.vertices[k], obs.radius[k])[0]
    found = []
    for r, kk, c in zip(i, k, clear, strict=True):
        if c >= half:
            continue
        g = int(setup.group[r])
        where = f"the goal slot of robot {int(r)} at {_at(goal[r])}"
        if c <= 0.0:
            text = f"{where} lies inside obstacle {int(kk)}"
        else:
            text = (
                f"{where} is {c:.3f} m from obstacle {int(kk)}, under half the robot's "
                f"footprint ({half:.3f} m): the robot overlaps it at every heading"
            )
        found.append(Problem(_where(g, "formation"), text))
    return _capped(found, "goal slots in obstacles")


def _gaps(setup: Setup, points: list[Array]) -> list[Problem]:
    """Warnings for gaps between obstacles narrower than the robot, near a path."""
    obs, rb = setup.obstacles, setup.robot
    k = len(obs)
    if k < 2 or not points:
        return []
    width = rb.width + 2.0 * rb.radius
    box = obs.bounds()
    a, b = _near_boxes(box[:, :2], box[:, 2:], box, width)
    keep = a < b
    a, b = a[keep], b[keep]
    if a.size == 0:
        return []
    clear, _, pa, pb = geometry.pairwise_clearance(obs, obs, a, b)
    narrow = (clear > 0.0) & (clear < width)
    if not np.any(narrow):
        return []
    from scipy.spatial import cKDTree  # only here: validation of a world with narrow gaps

    mid = 0.5 * (pa[narrow] + pb[narrow])
    reached = np.zeros(mid.shape[0], dtype=bool)
    for g, pts in enumerate(points):
        members = setup.offsets[setup.group == g]
        extent = float(np.max(np.linalg.norm(members, axis=1))) if members.size else 0.0
        dist, _ = cKDTree(pts).query(mid, distance_upper_bound=np.inf)
        reached |= dist <= extent + rb.half_diagonal + PATH_STEP
    found = []
    for ka, kb, c, m in zip(a[narrow][reached], b[narrow][reached], clear[narrow][reached],
                            mid[reached], strict=True):  # fmt: skip
        found.append(
            Problem(
                ("obstacles", int(ka)),
                f"the gap between obstacles {int(ka)} and {int(kb)} near {_at(m)} is "
                f"{c:.3f} m wide, narrower than the robot ({width:.3f} m): "
                "no robot fits through it",
            )
        )
    return _capped(found, "narrow gaps")


def hazards(setup: Setup) -> list[Problem]:
    """Every warning about ``setup``'s world (see the module docstring), unlocated: the
    key paths are the file's (``obstacles.K``, ``leader``, ``formation``, ``groups.G.*``)."""
    paths, points = _paths(setup)
    return [*_gaps(setup, points), *_goals(setup), *paths]
