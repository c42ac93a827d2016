"""The ``jitter:`` section: small seeded perturbations of the start poses and obstacles,
so that one scenario file gives many slightly different trials.

::

    jitter: {start_xy: 0.03, start_deg: 3, obstacle_xy: 0.03, obstacle_deg: 3}

Applied by :func:`formation_control.scenario.build` only when it is given a trial number
(``build(scenario, trial=k)``); ``trial=None`` (the default, and what ``formation run``
uses) builds the file exactly as written.  For trial k:

* every obstacle is moved by a vector drawn uniformly from the disc of radius
  ``obstacle_xy`` (m) and turned about its centre (the mean of its corners) by an angle
  drawn uniformly from ``[-obstacle_deg, obstacle_deg]`` (degrees; a circle does not
  turn);
* then every robot's start position is moved by a vector uniform in the disc of radius
  ``start_xy`` (m) and its heading turned by an angle uniform in
  ``[-start_deg, start_deg]`` (degrees).

The generator is ``numpy.random.default_rng([trial, JITTER_STREAM])``, drawn obstacle by
obstacle, then robot by robot, so trial k is the same on every machine and independent of
the run's own seed.

A draw is kept only if the start stays valid: every footprint clearance between a robot
and an obstacle or another robot is at least ``min(MIN_GAP, the clearance without
jitter)``.  A rejected draw is drawn again (``TRIES`` times), then with the amplitudes
halved (``SHRINKS`` times), and finally left out (no displacement for that obstacle or
robot, which is the valid unjittered start), so jitter never makes an invalid start.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from formation_control import geometry
from formation_control.model import RobotParams
from formation_control.scenario.base import Spec
from formation_control.scenario.fields import field

Array = NDArray[np.float64]

JITTER_STREAM = 0x6A177E5  # second word of the jitter generator's seed
NUDGE_STREAM = 0x0D6E  # second word of the nudge generator's seed (see :func:`nudge`)
MIN_GAP = 0.01  # m, clearance a jittered start keeps (unless the file's start has less)
TRIES = 20  # draws per amplitude before the amplitude is halved
SHRINKS = 4  # halvings before the perturbation is left out


class Jitter(Spec):
    """Amplitudes of the per-trial perturbations (see :mod:`.jitter`)."""

    start_xy: float = field(0.0, "m", "largest displacement of a start position", ge=0, le=1.0)
    start_deg: float = field(0.0, "deg", "largest change of a start heading", ge=0, le=180.0)
    obstacle_xy: float = field(0.0, "m", "largest displacement of an obstacle", ge=0, le=1.0)
    obstacle_deg: float = field(
        0.0, "deg", "largest rotation of an obstacle about its centre", ge=0, le=180.0
    )


def trial_rng(trial: int) -> np.random.Generator:
    """The jitter generator of trial ``trial`` (>= 0)."""
    if trial < 0:
        raise ValueError(f"expected a trial number >= 0, got {trial}")
    return np.random.default_rng([int(trial), JITTER_STREAM])


def nudge(xy: Array, trial: int, distance: float) -> Array:
    """Start positions ``xy`` (N, 2) m each moved by exactly ``distance`` m in a random
    direction, drawn from the generator ``[trial, NUDGE_STREAM]``: a perturbation apart
    from the trial's own jitter, for checking that a success rate does not hang on the
    exact trajectories (benchmarks/trap_robustness.py). ``distance`` >= 0; 0 returns a
    copy of ``xy``."""
    if not distance >= 0.0:
        raise ValueError(f"nudge distance: expected >= 0 m, got {distance}")
    if trial < 0:
        raise ValueError(f"expected a trial number >= 0, got {trial}")
    out = np.array(xy, dtype=np.float64)
    if distance == 0.0:
        return out
    ang = np.random.default_rng([int(trial), NUDGE_STREAM]).uniform(
        -math.pi, math.pi, size=out.shape[0]
    )
    return out + distance * np.stack([np.cos(ang), np.sin(ang)], axis=1)


def _disc(rng: np.random.Generator, radius: float) -> Array:
    """A point uniform in the disc of ``radius`` (m), (2,)."""
    r = radius * math.sqrt(float(rng.uniform()))
    a = float(rng.uniform(-math.pi, math.pi))
    return np.array([r * math.cos(a), r * math.sin(a)])


def moved(shape: geometry.Shapes, shift: Array, angle: float) -> geometry.Shapes:
    """A one-shape set turned by ``angle`` (rad) about its centroid and moved by
    ``shift`` (2,) m."""
    c = shape.centroid[0]
    cs, sn = math.cos(angle), math.sin(angle)
    rot = np.array([[cs, -sn], [sn, cs]])
    verts = (shape.vertices - c) @ rot.T + c + shift
    return geometry.Shapes(verts, shape.radius, shape.kind)


def _bodies(xy: Array, theta: Array, robot: RobotParams) -> Array:
    return geometry.rect_vertices(xy, theta, robot.length, robot.width)


def _robot_obstacle(body: Array, robot: RobotParams, obstacles: geometry.Shapes) -> Array:
    """(N, K) clearances of footprints (N, 4, 2) to obstacles, m."""
    if len(obstacles) == 0 or body.shape[0] == 0:
        return np.full((body.shape[0], len(obstacles)), np.inf)
    return geometry.footprint_clearance_matrix(
        body, obstacles.vertices, robot.radius, obstacles.radius
    )


def _robot_robot(body: Array, robot: RobotParams) -> Array:
    """(N, N) clearances between footprints, +inf on the diagonal, m."""
    clear = geometry.footprint_clearance_matrix(body, body, robot.radius, robot.radius)
    np.fill_diagonal(clear, np.inf)
    return clear


def apply_jitter(
    jitter: Jitter,
    trial: int,
    xy: Array,
    theta: Array,
    robot: RobotParams,
    obstacles: geometry.Shapes,
) -> tuple[Array, Array, geometry.Shapes]:
    """Jittered ``(xy (N, 2) m, theta (N,) rad, obstacles)`` of trial ``trial`` from a
    valid start (see the module docstring for the rule)."""
    rng = trial_rng(trial)
    n = xy.shape[0]
    base_body = _bodies(xy, theta, robot)
    base = min(
        float(np.min(_robot_obstacle(base_body, robot, obstacles), initial=np.inf)),
        float(np.min(_robot_robot(base_body, robot), initial=np.inf)) if n > 1 else np.inf,
    )
    gap = min(MIN_GAP, base) if math.isfinite(base) else MIN_GAP

    # Obstacles one by one, each clear of the (unjittered) robots.
    shapes = [obstacles[k] for k in range(len(obstacles))]
    for k, shape in enumerate(shapes):
        amp_xy, amp_th = jitter.obstacle_xy, math.radians(jitter.obstacle_deg)
        if amp_xy == 0.0 and amp_th == 0.0:
            continue
        for attempt in range(TRIES * (SHRINKS + 1)):
            scale = 0.5 ** (attempt // TRIES)
            cand = moved(
                shape,
                _disc(rng, amp_xy * scale),
                float(rng.uniform(-amp_th, amp_th)) * scale,
            )
            if n == 0 or float(np.min(_robot_obstacle(base_body, robot, cand))) >= gap:
                shapes[k] = cand
                break
    world = geometry.concat(*shapes) if shapes else obstacles

    # Robots one by one, each clear of the jittered obstacles and of the other robots
    # (those already jittered where they ended up, the rest where they stand).
    new_xy, new_th = xy.copy(), theta.copy()
    amp_xy, amp_th = jitter.start_xy, math.radians(jitter.start_deg)
    if amp_xy == 0.0 and amp_th == 0.0:
        return new_xy, new_th, world
    for i in range(n):
        others = np.arange(n) != i
        other_body = _bodies(new_xy[others], new_th[others], robot)
        for attempt in range(TRIES * (SHRINKS + 1)):
            scale = 0.5 ** (attempt // TRIES)
            p = xy[i] + _disc(rng, amp_xy * scale)
            th = theta[i] + float(rng.uniform(-amp_th, amp_th)) * scale
            body = _bodies(p[None], np.array([th]), robot)
            c_obs = float(np.min(_robot_obstacle(body, robot, world), initial=np.inf))
            c_rob = np.inf
            if n > 1:
                c_rob = float(
                    np.min(
                        geometry.footprint_clearance_matrix(
                            body, other_body, robot.radius, robot.radius
                        )
                    )
                )
            if min(c_obs, c_rob) >= gap:
                new_xy[i], new_th[i] = p, th
                break
    return new_xy, new_th, world
