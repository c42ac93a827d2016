"""Trap scenarios: conflict and deadlock benchmark families, and how a trial is scored.

The scenarios are built-in scenario files, ``scenario/builtin/traps/<family>_<n>.yaml``
(``n``: robots per formation, or the number of single robots for ``antipodal``), loaded
by their plain name (``collinear_3``; ``traps/collinear_3`` works too) and listed by
``formation scenarios``.  Every file has a ``jitter:`` section, so trial k of a scenario
(:func:`trial_setup`) is the file with its start poses and obstacles perturbed by the
generator of trial k (a few centimetres and degrees; see
:mod:`formation_control.scenario.jitter`).  Run trial k with ``simulate(setup, params,
seed=k)`` and score it with :func:`evaluate`.

Families (:data:`FAMILIES`), 0.30 x 0.30 m robots, leaders at 0.12 m/s, platform noise:

``collinear``
    a disc of radius 0.30 m centred on the formation's straight path (robot, obstacle
    and goal in line: the classic local minimum of potential fields).
``u_trap``
    a U of three walls opening towards the formation; the path leads into it and on to
    a goal 4 m past its closed end.
``gnron``
    "goal not reachable with obstacle nearby": the goal is so close to an obstacle that a
    front slot lies 0.23 m from its surface (the robot on that slot, facing the
    formation's heading, keeps a body clearance of 0.08 m; every slot is reachable at
    any heading, since the robot's half-diagonal is 0.212 m).
``door``
    a wall across the path with a 0.60 m door; the formation is 1.0 m wide (slot to
    slot), so it must pass in file and re-form.
``narrow_door``
    a short wall across the path with a 0.60 m door, its ends 0.30-0.35 m beyond the
    outer slots of a formation 1.6 or 1.8 m wide (a line of 3 or 5): driving round a wall
    end is possible (``controller.detours.openings`` chooses, see
    :mod:`formation_control.rules.openings`).
``head_on``
    two formations, each with its own leader, swap places head-on along one line.
``antipodal``
    8, 16 or 32 single robots on a circle of radius 2.5, 3.5 or 5 m, each a one-robot
    formation whose leader drives straight through the centre to the antipode.
``clutter``
    a random field of discs and rectangles covering 8 % of a 10 x 4 m strip
    (:func:`clutter_obstacles`, seed 0), start and goal areas kept clear.
``slalom``
    a trail of 4 (0.6 m apart along the path) weaving round four posts of radius 0.2 m,
    a U-turn of radius 0.6 m round each.
``corridor``
    a line of 5 and a wedge of 5 (1.6 and 1.4 m wide, slot to slot) through a corridor 1.2 m wide
    and 6 m long whose mouth is flanked by walls across the path: the formation files
    in, runs along the corridor's walls and re-forms past its end.

Scoring (:func:`evaluate`; distances in m, times in s):

* **collision**: at some sample the rotated footprints overlap an obstacle or each other
  (clearance <= 0, :func:`~formation_control.sim.metrics.robot_robot_clearance` and
  :func:`~formation_control.sim.metrics.robot_obstacle_clearance`; a non-finite clearance
  counts as a collision).
* **success**: no collision, and at the final sample of the run (its duration is the
  time limit) every leader has reached its goal (the end of its path:
  ``leader.duration <= t``) and every robot is within :data:`SUCCESS_RADIUS` (50 mm) of
  its slot (``SimResult.slot_xy``: with slot exchange, the slot it tracks, so every slot
  is filled).  ``time_s`` is then the first sample time from which both hold to the end
  of the run; None when the trial did not succeed.
* **deadlock**: in some window of :data:`DEADLOCK_WINDOW` (5 s) a robot stays farther
  than :data:`DEADLOCK_ERROR` (0.10 m) from its slot at every sample and never gets
  :data:`DEADLOCK_MOTION` (0.10 m) or more away from where it was at the window's start.
* **min_clearance_m**: the smallest footprint clearance, robot-robot or robot-obstacle,
  over the run (m; +inf with one robot and no obstacle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from formation_control import geometry
from formation_control.model import ControllerParams
from formation_control.sim import metrics
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import SimResult

Array = NDArray[np.float64]

__all__ = [
    "DEADLOCK_ERROR",
    "DEADLOCK_MOTION",
    "DEADLOCK_WINDOW",
    "FAMILIES",
    "SUCCESS_RADIUS",
    "TrialOutcome",
    "antipodal_groups",
    "clutter_obstacles",
    "evaluate",
    "trial_setup",
]

FAMILIES: dict[str, tuple[str, ...]] = {
    "collinear": ("collinear_3", "collinear_5"),
    "u_trap": ("u_trap_3", "u_trap_5"),
    "gnron": ("gnron_3", "gnron_5"),
    "door": ("door_3", "door_5"),
    "head_on": ("head_on_3", "head_on_5"),
    "antipodal": ("antipodal_8", "antipodal_16", "antipodal_32"),
    "clutter": ("clutter_3", "clutter_5"),
    "slalom": ("slalom_4",),
    "narrow_door": ("narrow_door_3", "narrow_door_5"),
    "corridor": ("corridor_line_5", "corridor_wedge_5"),
}
"""Family -> names of its scenarios (loadable by :func:`trial_setup` and the scenario
library), fewest robots first."""

SUCCESS_RADIUS = 0.05  # m, a robot this close to its slot has arrived
DEADLOCK_ERROR = 0.10  # m, a robot farther than this from its slot is away from it
DEADLOCK_MOTION = 0.10  # m, ... and stuck when it moves less than this ...
DEADLOCK_WINDOW = 5.0  # s, ... over this long

# The antipodal family: robots -> circle radius (m).
ANTIPODAL_RADII = {8: 2.5, 16: 3.5, 32: 5.0}


def trial_setup(name: str, trial: int, nudge: float = 0.0) -> tuple[Setup, ControllerParams]:
    """Set-up and controller parameters of trial ``trial`` (>= 0) of trap ``name`` (e.g.
    ``"collinear_3"``): the built-in file with its jitter drawn from the generator of that
    trial.  The parameters are the file's (``controller: {type: default}``).  ``nudge``
    (m, >= 0) moves every start a further ``nudge`` in a random direction
    (:func:`formation_control.scenario.jitter.nudge`)."""
    from dataclasses import replace

    from formation_control.scenario import load_builtin
    from formation_control.scenario.jitter import nudge as nudge_starts

    if trial < 0:
        raise ValueError(f"expected a trial number >= 0, got {trial}")
    _, setup, params, _ = load_builtin(name, trial=trial)
    if nudge:
        xy = nudge_starts(setup.initial.xy, trial, nudge)
        setup = replace(setup, initial=replace(setup.initial, xy=xy))
    return setup, params


@dataclass(frozen=True)
class TrialOutcome:
    """The score of one trial (see the module docstring for the rules).

    success : every leader at its goal and every robot within 50 mm of its slot at the end,
        without any collision.
    collision : some footprint overlapped an obstacle or another footprint at some sample.
    deadlock : some robot, more than 0.10 m from its slot, moved less than 0.10 m in 5 s.
    time_s : first time from which the success condition held to the end, s (None
        unless success).
    min_clearance_m : smallest footprint clearance to anything over the run, m.
    """

    success: bool
    collision: bool
    deadlock: bool
    time_s: float | None
    min_clearance_m: float


def _clearance_per_sample(setup: Setup, result: SimResult) -> Array:
    """(T+1,) smallest footprint clearance to a robot or obstacle at each sample, m."""
    n_t = result.t.shape[0]
    rr = metrics.min_robot_clearance(result, setup)
    ro = metrics.robot_obstacle_clearance(result, setup)
    out = np.minimum(np.full(n_t, np.inf), rr)
    if ro.shape[1]:
        out = np.minimum(out, ro.min(axis=1))
    bad = np.isnan(rr) | np.isnan(ro).any(axis=1)
    return np.where(bad, np.nan, out)


def _deadlocked(result: SimResult) -> bool:
    """True when a robot away from its slot stays put for a deadlock window."""
    t = result.t
    if t.shape[0] < 2:
        return False
    dt = float(t[1] - t[0])
    w = int(round(DEADLOCK_WINDOW / dt))
    m = t.shape[0] - w  # windows k .. k + w, k = 0 .. m - 1
    if w < 1 or m < 1:
        return False
    near = ~(result.error > DEADLOCK_ERROR)  # (T+1, N); NaN counts as near (not scored)
    count = np.concatenate([np.zeros((1, near.shape[1])), np.cumsum(near, axis=0)])
    away = (count[w + 1 : w + 1 + m] - count[:m]) == 0  # (m, N): away at every sample
    if not np.any(away):
        return False
    xy = result.xy
    reach = np.zeros(away.shape)
    for j in range(1, w + 1):
        step = np.linalg.norm(xy[j : j + m] - xy[:m], axis=2)
        reach = np.fmax(reach, step)
    still = reach < DEADLOCK_MOTION
    return bool(np.any(away & still))


def evaluate(setup: Setup, result: SimResult) -> TrialOutcome:
    """Score a run of ``setup`` (see the module docstring): success, collision, deadlock,
    time to success (s) and the smallest footprint clearance (m)."""
    t = np.asarray(result.t, dtype=np.float64)
    clear = _clearance_per_sample(setup, result)
    collision = bool(np.any(~(clear > 0.0)))
    finite = clear[~np.isnan(clear)]
    min_clear = float(np.min(finite)) if finite.size else math.inf
    done_at = max((ld.duration for ld in setup.leaders), default=-math.inf)
    arrived = np.all(result.error <= SUCCESS_RADIUS, axis=1) & (t >= done_at - 1e-9)
    success = bool(t.size and arrived[-1] and not collision)
    time_s: float | None = None
    if success:
        late = np.flatnonzero(~arrived)
        time_s = float(t[late[-1] + 1]) if late.size else float(t[0])
    return TrialOutcome(
        success=success,
        collision=collision,
        deadlock=_deadlocked(result),
        time_s=time_s,
        min_clearance_m=min_clear,
    )


# ------------------------------------------------------------------ scenario generators


def antipodal_groups(n: int, radius: float, speed: float = 0.12) -> list[dict[str, Any]]:
    """The ``groups:`` of the antipodal scenario: ``n`` one-robot formations, robot i
    starting at angle 2 pi i / n on the circle of ``radius`` (m) about the origin, its
    leader driving straight to the antipode at ``speed`` (m/s).  Coordinates rounded to
    0.1 mm, so the files hold exactly these values."""
    out = []
    for i in range(n):
        a = 2.0 * math.pi * i / n
        x, y = round(radius * math.cos(a), 4) + 0.0, round(radius * math.sin(a), 4) + 0.0
        out.append(
            {
                "count": 1,
                "formation": {"type": "custom", "offsets": [[0.0, 0.0]]},
                "leader": {
                    "type": "waypoints",
                    "waypoints": [[x, y], [-x + 0.0, -y + 0.0]],
                    "speed": speed,
                },
            }
        )
    return out


def clutter_obstacles(
    seed: int = 0,
    strip: tuple[float, float, float, float] = (0.0, -2.0, 10.0, 2.0),
    density: float = 0.08,
    keep_clear: tuple[tuple[float, float], ...] = ((0.0, 0.0), (10.0, 0.0)),
    clear_radius: float = 1.0,
    gap: float = 0.05,
) -> list[dict[str, Any]]:
    """A seeded random field of discs and rectangles as ``obstacles:`` entries.

    Parameters
    ----------
    seed : seed of ``numpy.random.default_rng``.
    strip : ``(xmin, ymin, xmax, ymax)`` the obstacles lie inside (m).
    density : fraction of the strip's area to cover; obstacles are added until the covered
        area reaches it (the last one may overshoot by its own area).
    keep_clear : centres of discs of ``clear_radius`` (m) no obstacle enters (the start
        and the goal of the leader).
    gap : smallest distance between two obstacles (m), so none overlap and the covered
        area is the sum of their areas.

    Each obstacle is a disc (radius 0.15-0.35 m) or a rectangle (sides 0.20-0.60 m, any
    angle) with equal probability; values are rounded (mm, 0.1 degree) before they are
    checked, so the files hold exactly what was checked.
    """
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = strip
    target = density * (x1 - x0) * (y1 - y0)
    clear = geometry.concat(*(geometry.circle(c, clear_radius) for c in keep_clear))
    placed: list[geometry.Shapes] = []
    out: list[dict[str, Any]] = []
    covered = 0.0
    for _ in range(100000):
        if covered >= target:
            break
        if rng.uniform() < 0.5:
            r = round(float(rng.uniform(0.15, 0.35)), 3)
            c = [round(float(rng.uniform(x0 + r, x1 - r)), 3)]
            c.append(round(float(rng.uniform(y0 + r, y1 - r)), 3))
            shape = geometry.circle(c, r)
            entry: dict[str, Any] = {"type": "circle", "center": c, "radius": r}
            area = math.pi * r * r
        else:
            ln = round(float(rng.uniform(0.2, 0.6)), 3)
            wd = round(float(rng.uniform(0.2, 0.6)), 3)
            ang = round(float(rng.uniform(-90.0, 90.0)), 1)
            c = [round(float(rng.uniform(x0, x1)), 3), round(float(rng.uniform(y0, y1)), 3)]
            shape = geometry.rectangle(c, ln, wd, math.radians(ang))
            box = shape.bounds()[0]
            if box[0] < x0 or box[1] < y0 or box[2] > x1 or box[3] > y1:
                continue
            entry = {"type": "rectangle", "center": c, "length": ln, "width": wd}
            entry["angle_deg"] = ang
            area = ln * wd
        if _min_clearance(shape, clear) <= 0.0:
            continue
        if placed and _min_clearance(shape, geometry.concat(*placed)) < gap:
            continue
        placed.append(shape)
        out.append(entry)
        covered += area
    return out


def _min_clearance(shape: geometry.Shapes, others: geometry.Shapes) -> float:
    """Smallest clearance (m) between a one-shape set and every shape of ``others``."""
    k = len(others)
    clear = geometry.pairwise_clearance(shape, others, np.zeros(k, np.intp), np.arange(k))[0]
    return float(np.min(clear))


def obstacle_area(entries: list[dict[str, Any]]) -> float:
    """Summed area (m^2) of ``circle`` and ``rectangle`` obstacle entries."""
    total = 0.0
    for e in entries:
        if e["type"] == "circle":
            total += math.pi * e["radius"] ** 2
        elif e["type"] == "rectangle":
            total += e["length"] * e["width"]
        else:
            raise ValueError(f"expected circle or rectangle entries, got {e['type']!r}")
    return total
