"""ORCA (RVO2 through ``pyrvo``) as an external reference controller for the benchmarks.

:class:`OrcaController` implements the simulator's ``Controller`` protocol, so ORCA
drives the same differential-drive robots, through the same wheel limits, as the
fleet controller. One tick:

1. the RVO2 simulator holds one agent per robot, a disc of radius
   ``robot.half_diagonal + margin`` (the circle round the rotated footprint) with the
   robot's body speed limit; its position and velocity are overwritten with the
   measured body centre and the body centre's velocity ``v h + axle_offset omega J h``;
2. obstacles are RVO2 polygons, counter-clockwise (solid): a shape of
   :class:`formation_control.geometry.Shapes` without rounding gives its own corners; a
   rounded one (circle, wall, rounded polygon) the convex hull of its core vertices
   each ringed by a 16-gon *circumscribing* the rounding disc, so the polygon contains
   the true shape. RVO2 cannot remove obstacles, so the simulator is rebuilt whenever
   the obstacle set changes (with ``ground_truth`` sensing: once per run);
3. preferred velocity: towards the slot at the speed limit, slowing linearly within
   ``slow_radius`` (0.3 m) of it, plus the slot's own velocity as feed-forward,
   capped at the speed limit;
4. ``do_step`` computes ORCA's new velocity u (holonomic, m/s);
5. u becomes a differential-drive command. With h the heading, J h its left normal and
   e the angle from h to u, the default ``offset`` conversion is
   ``v = u . h = |u| cos e`` and ``omega = (u . J h) / axle_offset = |u| sin e / l``:
   the heading rule ``omega = k e`` with the gain ``k = |u| sin(e) / (e l)``, chosen so
   that the body centre (the ORCA disc's centre, l = ``axle_offset`` ahead of the axle)
   moves at exactly u (until the limits bite). A u behind the robot gives v < 0: the
   robot **reverses** rather than turning round first. ``omega`` is clipped to the
   robot's ``omega_max``. The plain heading rule (``conversion="heading"``:
   ``v = |u| max(cos e, 0)``, ``omega = turn_gain e``, reverse with a 0.2 rad hysteresis
   beyond +-90 degrees) is kept for robots whose centre is their axle and for
   comparison: with the axle 0.10 m behind the centre, turning in place swings the
   centre round the axle, and near the slot the robot orbits it 0.13-0.19 m away
   instead of arriving (two robots swapping places, turn gain 1-3 1/s);
6. eqs. 7-8 (:func:`laws.dynamics.wheel_speeds`) and :func:`laws.dynamics.limit_wheels` with the
   robot's speed, wheel-speed and acceleration limits, exactly like the fleet
   controller's last stage.

The diagnostics are zero forces and false flags (ORCA has no forces).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from formation_control.control.memory import Diagnostics
from formation_control.geometry import Shapes
from formation_control.laws.dynamics import wheel_command
from formation_control.model import RobotParams
from formation_control.model.state import FleetState, SlotTargets, WheelCommand

Array = NDArray[np.float64]

PYRVO_MISSING = "pyrvo is not installed (pip install 'formation-control[orca]')"


def pyrvo_available() -> bool:
    """True when ``import pyrvo`` works."""
    try:
        import pyrvo  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass(frozen=True)
class OrcaSettings:
    """How ORCA is configured and how its velocity becomes a wheel command."""

    margin: float = 0.02
    """m, added to the footprint's half diagonal for the agent's disc."""
    neighbour_dist: float = 2.1
    """m, agents farther apart are ignored (the paper's neighbour threshold P)."""
    max_neighbours: int = 10
    """at most this many agents are considered per agent."""
    time_horizon: float = 2.0
    """s, ORCA's horizon against other agents."""
    time_horizon_obst: float = 1.0
    """s, ORCA's horizon against obstacles."""
    slow_radius: float = 0.3
    """m, the preferred speed falls linearly to zero within this distance of the slot."""
    turn_gain: float = 3.0
    """1/s, omega = turn_gain * heading error (rad/s per rad)."""
    reverse_hysteresis: float = 0.2
    """rad beyond 90 degrees before a robot switches between forward and reverse."""
    circle_sides: int = 16
    """polygon sides approximating a rounding disc (circles, walls)."""
    still_speed: float = 1e-3
    """m/s, below this ORCA velocity the robot stops instead of turning."""
    conversion: str = "offset"
    """``offset``: v = u . h, omega = (u . J h) / axle_offset, exact for the body centre
    (falls back to ``heading`` for a robot whose centre is its axle); ``heading``:
    v = +-|u| max(cos e, 0), omega = turn_gain e, with reverse and hysteresis."""


@dataclass(frozen=True)
class OrcaMemory:
    """Carried from tick to tick: previous wheel commands ``left``, ``right`` (N,) m/s,
    the driving direction ``reverse`` (N,) bool, the RVO2 simulator (``None`` until the
    first tick) and the key of the obstacle set it was built with.

    The simulator is a cache shared by successive memories: every tick overwrites each
    agent's position, velocity and preferred velocity before ``do_step``, which depends
    on nothing else, so stepping from an older memory gives the same command."""

    left: Array
    right: Array
    reverse: NDArray[np.bool_]
    sim: Any = None
    obstacle_key: bytes = b""


def obstacle_polygons(obstacles: Shapes, sides: int = 16) -> list[Array]:
    """RVO2 outlines of ``obstacles``: one (M, 2) counter-clockwise array per shape, m.

    Unrounded shapes keep their distinct corners (a zero-area core: its two extreme
    points, which RVO2 treats as a segment); rounded shapes are the convex hull of the
    core vertices each ringed by a ``sides``-gon circumscribing the rounding disc. A
    loop over obstacles, run only when the obstacle set changes (each outline needs its
    own convex hull).
    """
    from scipy.spatial import ConvexHull, QhullError

    ang = 2.0 * np.pi * (np.arange(sides) + 0.5) / sides
    ring = np.stack([np.cos(ang), np.sin(ang)], axis=1) / math.cos(math.pi / sides)
    out: list[Array] = []
    for verts, radius in zip(obstacles.vertices, obstacles.radius, strict=True):
        pts = np.unique(verts, axis=0)
        r = float(radius)
        if r <= 0.0:
            try:
                out.append(np.asarray(pts[ConvexHull(pts).vertices]))
                continue
            except (QhullError, ValueError):  # a point or a segment
                if pts.shape[0] >= 2:
                    d = pts - pts.mean(axis=0)
                    axis = np.linalg.svd(d)[2][0]
                    s = d @ axis
                    out.append(np.stack([pts[np.argmin(s)], pts[np.argmax(s)]]))
                    continue
                r = 1e-3  # a point: a tiny polygon
        cloud = (pts[:, None, :] + r * ring[None, :, :]).reshape(-1, 2)
        out.append(np.asarray(cloud[ConvexHull(cloud).vertices]))
    return out


def _wrap(a: Array) -> Array:
    """Angles wrapped to [-pi, pi), rad."""
    return np.asarray((a + np.pi) % (2.0 * np.pi) - np.pi)


def velocity_to_unicycle(
    u: Array,
    theta: Array,
    reverse: NDArray[np.bool_],
    turn_gain: float,
    omega_max: float,
    hysteresis: float,
    still_speed: float,
) -> tuple[Array, Array, NDArray[np.bool_]]:
    """A holonomic velocity ``u`` (N, 2) m/s as a differential-drive command.

    theta (N,) rad: headings; reverse (N,): driving backwards last tick. Returns
    v (N,) m/s, omega (N,) rad/s and the new ``reverse``: e is the angle from the driving
    direction (heading, or reversed heading) to u, v = +-|u| max(cos e, 0),
    omega = turn_gain e clipped to +-omega_max; the direction switches when |e| exceeds
    pi/2 + hysteresis. Below ``still_speed`` the robot stops (v = omega = 0).
    """
    speed = np.linalg.norm(u, axis=1)
    err_fwd = _wrap(np.arctan2(u[:, 1], u[:, 0]) - theta)
    err_rev = _wrap(err_fwd - np.pi)
    current = np.where(reverse, err_rev, err_fwd)
    moving = speed > still_speed
    flip = moving & (np.abs(current) > 0.5 * np.pi + hysteresis)
    rev = np.where(flip, ~reverse, reverse)
    err = np.where(rev, err_rev, err_fwd)
    sign = np.where(rev, -1.0, 1.0)
    v = np.where(moving, sign * speed * np.maximum(np.cos(err), 0.0), 0.0)
    omega = np.where(moving, np.clip(turn_gain * err, -omega_max, omega_max), 0.0)
    return v, omega, rev


def offset_unicycle(
    u: Array, heading: Array, jh: Array, lever: float, omega_max: float
) -> tuple[Array, Array, NDArray[np.bool_]]:
    """The differential-drive command that moves the point ``lever`` (m) ahead of the
    axle (the body centre) at exactly ``u`` (N, 2) m/s.

    That point moves at v h + lever omega J h (h (N, 2) the heading, jh = J h), so
    v = u . h = |u| cos e and omega = (u . J h) / lever = |u| sin e / lever, e the angle
    from the heading to u: the heading rule with the gain k = |u| sin(e) / (e lever).
    u behind the robot gives v < 0: it reverses, without a switch. omega is clipped to
    +-omega_max (rad/s). Returns v (N,) m/s, omega (N,) rad/s and reverse = v < 0.
    """
    v = np.einsum("ij,ij->i", u, heading)
    omega = np.clip(np.einsum("ij,ij->i", u, jh) / lever, -omega_max, omega_max)
    return v, omega, np.asarray(v < 0.0)


def preferred_velocity(
    xy: Array, slots: SlotTargets, speed_max: float, slow_radius: float
) -> Array:
    """(N, 2) m/s: towards the slot at ``speed_max``, slowing linearly within
    ``slow_radius`` (m), plus the slot velocity; the sum capped at ``speed_max``."""
    d = slots.xy - xy
    dist = np.linalg.norm(d, axis=1)
    unit = d / np.maximum(dist, 1e-12)[:, None]
    pref = unit * (speed_max * np.minimum(dist / slow_radius, 1.0))[:, None] + slots.vel
    norm = np.linalg.norm(pref, axis=1)
    scale = np.where(norm > speed_max, speed_max / np.maximum(norm, 1e-12), 1.0)
    return np.asarray(pref * scale[:, None])


@dataclass(frozen=True)
class OrcaController:
    """ORCA driving N differential-drive robots (the ``Controller`` protocol).

    robot : footprint and limits; dt : control period, s (RVO2's time step);
    settings : see :class:`OrcaSettings`. Needs ``pyrvo`` (ImportError otherwise).
    """

    robot: RobotParams
    dt: float
    settings: OrcaSettings = field(default_factory=OrcaSettings)

    def __post_init__(self) -> None:
        if not pyrvo_available():
            raise ImportError(PYRVO_MISSING)

    @property
    def radius(self) -> float:
        """Agent disc radius, m."""
        return self.robot.half_diagonal + self.settings.margin

    def initial_memory(self, state: FleetState) -> OrcaMemory:
        half = 0.5 * self.robot.wheel_base * state.omega
        return OrcaMemory(
            left=state.v - half, right=state.v + half, reverse=np.zeros(state.n, dtype=np.bool_)
        )

    def _build(self, state: FleetState, obstacles: Shapes) -> Any:
        import pyrvo

        s = self.settings
        sim = pyrvo.RVOSimulator(
            self.dt,
            s.neighbour_dist,
            s.max_neighbours,
            s.time_horizon,
            s.time_horizon_obst,
            self.radius,
            self.robot.speed_max,
        )
        # per-agent / per-obstacle C++ API: the loops below are the binding's calls only
        for p in state.xy.tolist():
            sim.add_agent(p)
        for poly in obstacle_polygons(obstacles, s.circle_sides):
            sim.add_obstacle(poly.tolist())
        sim.process_obstacles()
        return sim

    def _unicycle(
        self, u: Array, theta: Array, heading: Array, jh: Array, reverse: NDArray[np.bool_]
    ) -> tuple[Array, Array, NDArray[np.bool_]]:
        """ORCA's velocities u (N, 2) m/s as (v m/s, omega rad/s, reverse), (N,) each."""
        rb, s = self.robot, self.settings
        if s.conversion == "offset" and rb.axle_offset > 0:
            return offset_unicycle(u, heading, jh, rb.axle_offset, rb.omega_max)
        return velocity_to_unicycle(
            u, theta, reverse, s.turn_gain, rb.omega_max, s.reverse_hysteresis, s.still_speed
        )

    def step(
        self,
        state: FleetState,
        slots: SlotTargets,
        obstacles: Shapes,
        memory: OrcaMemory,
        rng: np.random.Generator,
    ) -> tuple[WheelCommand, OrcaMemory, Diagnostics]:
        """One tick for the whole fleet (see the module docstring); ``rng`` is unused."""
        rb, s, n = self.robot, self.settings, state.n
        key = obstacles.vertices.tobytes() + b"|" + obstacles.radius.tobytes()
        sim = memory.sim
        if sim is None or key != memory.obstacle_key:
            sim = self._build(state, obstacles)
        heading = state.heading
        jh = np.stack([-heading[:, 1], heading[:, 0]], axis=1)
        vel = state.v[:, None] * heading + (rb.axle_offset * state.omega)[:, None] * jh
        pref = preferred_velocity(state.xy, slots, rb.speed_max, s.slow_radius)
        # pyrvo is a per-agent C++ API: one call per robot and quantity is unavoidable
        # here; everything around these loops is vectorised
        for i, (p, v, w) in enumerate(
            zip(state.xy.tolist(), vel.tolist(), pref.tolist(), strict=True)
        ):
            sim.set_agent_position(i, p)
            sim.set_agent_velocity(i, v)
            sim.set_agent_pref_velocity(i, w)
        sim.do_step()
        u = np.array([sim.get_agent_velocity(i).to_tuple() for i in range(n)], dtype=float)
        u = u.reshape(n, 2)
        v_new, w_new, reverse = self._unicycle(u, state.theta, heading, jh, memory.reverse)
        limits = (rb.speed_max, rb.wheel_speed_max, rb.accel_max, rb.wheel_base, self.dt)
        cmd = WheelCommand(*wheel_command(v_new, w_new, memory.left, memory.right, *limits))
        new_memory = replace(
            memory, left=cmd.left, right=cmd.right, reverse=reverse, sim=sim, obstacle_key=key
        )
        return cmd, new_memory, _zero(n)


def _zero(n: int) -> Diagnostics:
    """Diagnostics of a controller without forces: (N, 2) zeros, (N,) False flags."""
    z2 = np.zeros((n, 2))
    b = np.zeros(n, dtype=np.bool_)
    return Diagnostics(
        attraction=z2,
        neighbour=z2,
        obstacle=z2,
        disturbance=z2,
        feedback=z2,
        total=z2,
        deadlocked=b,
        new_deadlocks=b,
        feedback_active=b,
        governed=b,
    )
