"""What a formation led by a robot remembers of its leader: the leader's filtered path
heading (the formation's frame) and the path it drove (for slots along the path).

A robot leader's measured heading shakes: at rest by noise and by the small turns its
own controller makes, moving by noise. The formation frame of a robot-led formation is
therefore the leader's *path heading*, low-pass filtered over the distance driven
(:class:`HeadingFilter`): ``psi += (1 - exp(-|v| dt / distance)) wrap(theta - psi)``
with theta the leader's measured heading and v its speed, and held (no update) while
``|v| < rest_speed``. The leader's body axis is the frame, whichever way it drives: a
leader that backs up a little to correct itself does not turn its formation round.
Driving the same path more slowly or stopping on the way changes nothing: it is a
filter in arc length, not in time.

The leader's measured position is noisy too (about 1 cm a tick on the platform), and a
noisy path is a longer path: the slots along it would sit ahead of where the leader
drove. So the formation rides on the leader's *filtered position*: each tick it moves by
the measured odometry, ``v dt`` along the measured heading (the axle midpoint moves only
along the heading), then closes ``1 - exp(-dt / position_time)`` of its gap to the
measured position (``position_time`` 0: the raw measurement).

The driven path is a history of the filtered positions, one point each time the leader
has moved ``history_step`` from the last one, kept as far back as the formation's
deepest slot needs. Slots ``follow: path`` sit on it by arc length
(:meth:`LeaderTrack.path_slots`); before the leader has driven that far the path is
extended straight back along the leader's initial heading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from formation_control.model.declare import check_bounds, param

Array = NDArray[np.float64]

HISTORY_MARGIN = 1.0
"""m of driven path kept beyond the deepest slot's arc length."""


@dataclass(frozen=True)
class HeadingFilter:
    """The formation frame of a robot leader (see the module docstring)."""

    distance: float = param(
        0.10,
        "m",
        "distance the robot leader drives for its filtered path heading (the formation's "
        "frame) to close 63 % of a change of direction",
        gt=0.0,
        le=100.0,
    )
    rest_speed: float = param(
        0.01,
        "m/s",
        "below this speed the robot leader is at rest and the formation's frame is held",
        ge=0.0,
        le=10.0,
    )
    position_time: float = param(
        0.5,
        "s",
        "time constant over which the robot leader's filtered position (the formation's "
        "origin and its driven path) closes on the measured one, between odometry "
        "predictions; 0: the raw measured position",
        ge=0.0,
        le=100.0,
    )
    history_step: float = param(
        0.10,
        "m",
        "spacing of the remembered points of the robot leader's driven path (slots that "
        "follow the path); well above the position noise, whose zigzag would otherwise "
        "lengthen the path",
        gt=0.0,
        le=10.0,
    )

    def __post_init__(self) -> None:
        check_bounds(self)


def wrap(a: Array | float) -> Array | float:
    """Angle(s) wrapped to [-pi, pi), rad."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def filter_position(
    est: Array, xy: Array, theta_prev: float, theta: float, speed: float, dt: float, tau: float
) -> Array:
    """The robot leader's filtered position (see the module docstring): the estimate
    est (2,) m moved by the odometry ``speed`` (m/s) x ``dt`` (s) along the mean of the
    last two measured headings (rad), then ``1 - exp(-dt / tau)`` of the way to the
    measured position xy (2,) m; tau (s) 0 gives xy. Returns (2,) m."""
    xy = np.asarray(xy, dtype=np.float64)
    if tau <= 0.0:
        return xy.copy()
    mid = theta_prev + 0.5 * float(wrap(theta - theta_prev))
    pred = est + speed * dt * np.array([math.cos(mid), math.sin(mid)])
    return pred + (1.0 - math.exp(-dt / tau)) * (xy - pred)


class _Path:
    """One leader's driven path: points xy (M, 2) m at arc lengths s (M,) m, growing."""

    def __init__(self, xy: Array, heading: float, keep: float) -> None:
        self.xy = np.array(xy, dtype=np.float64).reshape(1, 2)
        self.s = np.zeros(1)
        self.start_dir = np.array([math.cos(heading), math.sin(heading)])
        self.keep = keep

    def add(self, xy: Array, step: float) -> None:
        d = float(np.hypot(*(xy - self.xy[-1])))
        if d < step:
            return
        self.xy = np.vstack([self.xy, xy])
        self.s = np.append(self.s, self.s[-1] + d)
        old = int(np.searchsorted(self.s, self.s[-1] - self.keep)) - 1
        if old > 0:  # forget what no slot can reach (the start extension goes too)
            self.xy, self.s = self.xy[old:], self.s[old:]
            self.start_dir = self.xy[1] - self.xy[0]
            self.start_dir /= np.hypot(*self.start_dir)

    def points(self, now: Array, ahead: Array, query: Array) -> tuple[Array, Array]:
        """Points (Q, 2) and unit tangents (Q, 2) at arc lengths ``query`` (Q,) m back
        from the leader at ``now`` (2,) (arc length 0 there; negative: behind): linear
        between the remembered points and the leader, straight on along the first
        direction before the first point, straight ahead along ``ahead`` (2,) unit
        beyond the leader."""
        d_now = float(np.hypot(*(now - self.xy[-1])))
        s_pts = np.append(self.s, self.s[-1] + d_now)
        pts = np.vstack([self.xy, now])
        if d_now < 1e-12:
            s_pts, pts = s_pts[:-1], pts[:-1]
        sq = s_pts[-1] + query
        seg = np.diff(pts, axis=0)
        seg_len = np.diff(s_pts)
        if seg.shape[0]:
            dirs = seg / np.maximum(seg_len, 1e-12)[:, None]
        else:
            dirs = self.start_dir[None]
        k = np.clip(np.searchsorted(s_pts, sq, side="right") - 1, 0, max(seg.shape[0] - 1, 0))
        tangent = dirs[k].copy()
        base = pts[k]
        u = sq - s_pts[k]
        before = sq < s_pts[0]
        after = sq > s_pts[-1]
        tangent[before] = self.start_dir
        base = np.where(before[:, None], pts[0], base)
        u = np.where(before, sq - s_pts[0], u)
        tangent[after] = ahead
        base = np.where(after[:, None], pts[-1], base)
        u = np.where(after, sq - s_pts[-1], u)
        return base + u[:, None] * tangent, tangent


class LeaderTrack:
    """The filtered heading and driven path of each robot leader of a set-up, fed one
    state a tick (:meth:`observe`); built by
    :meth:`formation_control.sim.setup.Setup.new_track`.

    leaders : the leading robot of each formation (-1: a virtual leader, not tracked).
    filters : one :class:`HeadingFilter` per formation.
    depth : per formation, how far back along the path its slots reach, m (0: none
        follows the path).
    initial_xy (N, 2) m, initial_theta (N,) rad : the fleet at the start.
    """

    def __init__(
        self,
        leaders: tuple[int, ...],
        filters: tuple[HeadingFilter, ...],
        depth: tuple[float, ...],
        initial_xy: Array,
        initial_theta: Array,
    ) -> None:
        self.leaders = leaders
        self.filters = filters
        idx = [max(i, 0) for i in leaders]
        self.heading = np.asarray(initial_theta, dtype=np.float64)[idx].copy()
        self.position = np.asarray(initial_xy, dtype=np.float64)[idx].copy()
        self._theta = self.heading.copy()  # the leaders' last measured headings
        self.rate = np.zeros(len(leaders))
        self.paths = [
            _Path(initial_xy[i], float(initial_theta[i]), d + HISTORY_MARGIN) if d > 0 else None
            for i, d in zip(idx, depth, strict=True)
        ]
        self.t: float | None = None

    def observe(self, t: float, xy: Array, theta: Array, v: Array) -> None:
        """Take the fleet's pose at time t (s): xy (N, 2) m, theta (N,) rad, v (N,)
        m/s. A second call for the same t changes nothing."""
        if self.t is not None and t == self.t:
            return
        first = self.t is None
        dt = 0.0 if self.t is None else t - self.t
        self.t = t
        for g, lead in enumerate(self.leaders):  # one leader per formation
            if lead < 0:
                continue
            f, speed = self.filters[g], float(v[lead])
            gap = float(wrap(float(theta[lead]) - self.heading[g]))
            moving = abs(speed) >= f.rest_speed and abs(speed) > 0
            self.rate[g] = abs(speed) / f.distance * gap if moving else 0.0
            if moving and dt > 0:
                self.heading[g] += (1.0 - math.exp(-abs(speed) * dt / f.distance)) * gap
                self.heading[g] = float(wrap(self.heading[g]))
            tau = 0.0 if first else f.position_time  # the first tick starts on the measurement
            self.position[g] = filter_position(
                self.position[g], xy[lead], self._theta[g], float(theta[lead]), speed, dt, tau
            )
            self._theta[g] = float(theta[lead])
            path = self.paths[g]
            if path is not None:
                path.add(self.position[g].copy(), f.history_step)

    def path_slots(
        self, g: int, lead_xy: Array, along: Array, across: Array, speed: float
    ) -> tuple[Array, Array, Array]:
        """Slots (Q, 2) m at (along, across) (Q,) m measured along formation g's driven
        path from its leader at lead_xy (2,) m, moving at speed (m/s): positions, velocities
        (|speed| along the path's tangent) and unit tangents."""
        path = self.paths[g]
        if path is None:
            raise ValueError(f"LeaderTrack: formation {g} keeps no path")
        ahead = np.array([math.cos(self.heading[g]), math.sin(self.heading[g])])
        pts, tangent = path.points(np.asarray(lead_xy, np.float64), ahead, along)
        normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
        return pts + across[:, None] * normal, abs(speed) * tangent, tangent
