"""Virtual leaders: a point that follows a polyline at a given speed, and the slots
(virtual robots of eq. 1) that ride with it.

Corners of the polyline are rounded by circular arcs of radius ``turn_radius``
(shrunk where a leg is too short), so the leader's heading, and with it every
slot, turns continuously. The speed profile ramps up from rest at ``accel``,
cruises at ``speed`` and, if ``stop_at_end``, ramps down to stop on the last
waypoint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.formation.path import curve_at, path_slot
from formation_control.model.state import SlotTargets

Array = NDArray[np.float64]
Index = NDArray[np.intp]


@dataclass(frozen=True)
class LeaderSample:
    """Leader kinematics at M instants: xy (M,2) m, heading (M,) rad, speed (M,) m/s,
    accel (M,) m/s^2 along the path, curvature (M,) 1/m."""

    xy: Array
    heading: Array
    speed: Array
    accel: Array
    curvature: Array


class PolylineLeader:
    """A virtual leader moving along a polyline with rounded corners.

    Parameters
    ----------
    waypoints : (M, 2) with M >= 2, consecutive points distinct, m.
    speed : cruise speed, m/s (> 0).
    accel : ramp acceleration from rest and to rest, m/s^2 (> 0).
    turn_radius : radius of the arcs that round the corners, m.
    start_time : the leader waits at the first waypoint until then, s.
    stop_at_end : decelerate to stop on the last waypoint (else keep speed to the end
        and stop there abruptly).
    """

    def __init__(
        self,
        waypoints: object,
        speed: float,
        accel: float = 0.1,
        turn_radius: float = 0.5,
        start_time: float = 0.0,
        stop_at_end: bool = True,
    ) -> None:
        w = np.asarray(waypoints, dtype=float)
        if w.ndim != 2 or w.shape[1] != 2 or w.shape[0] < 2:
            raise ValueError(
                f"leader waypoints: expected at least two [x, y] points, got {w.shape}"
            )
        if not np.all(np.isfinite(w)):
            raise ValueError("leader waypoints: all values must be finite")
        seg = np.diff(w, axis=0)
        seg_len = np.linalg.norm(seg, axis=1)
        if np.any(seg_len < 1e-9):
            k = int(np.argmax(seg_len < 1e-9))
            raise ValueError(f"leader waypoints: points {k} and {k + 1} coincide")
        if not speed > 0 or not accel > 0 or not turn_radius >= 0:
            raise ValueError("leader: speed and accel must be > 0 and turn_radius >= 0")
        self.waypoints = w
        self.cruise = float(speed)
        self.accel = float(accel)
        self.start_time = float(start_time)
        self.stop_at_end = stop_at_end
        self._build(w, seg / seg_len[:, None], seg_len, float(turn_radius))

    # -- geometry -------------------------------------------------------------------
    def _build(self, w: Array, d: Array, seg_len: Array, radius: float) -> None:
        m = w.shape[0]
        trim = np.zeros(m)  # tangent length cut from each interior corner
        radii = np.zeros(m)
        turn = np.zeros(m)
        for k in range(1, m - 1):
            cross = d[k - 1, 0] * d[k, 1] - d[k - 1, 1] * d[k, 0]
            phi = float(np.arctan2(cross, float(d[k - 1] @ d[k])))
            turn[k] = phi
            if abs(phi) < 1e-9 or radius == 0:
                continue
            t_len = radius * np.tan(abs(phi) / 2.0)
            t_max = 0.5 * min(seg_len[k - 1], seg_len[k])
            t_len = min(t_len, t_max)
            trim[k] = t_len
            radii[k] = t_len / np.tan(abs(phi) / 2.0)
        starts, heads, lens, curvs = [], [], [], []
        for k in range(m - 1):
            a = w[k] + d[k] * trim[k]
            b = w[k + 1] - d[k] * trim[k + 1]
            head = float(np.arctan2(d[k, 1], d[k, 0]))
            starts.append(a)
            heads.append(head)
            lens.append(float(np.linalg.norm(b - a)))
            curvs.append(0.0)
            if k + 1 < m - 1 and radii[k + 1] > 0:
                starts.append(b)
                heads.append(head)
                lens.append(radii[k + 1] * abs(turn[k + 1]))
                curvs.append(np.sign(turn[k + 1]) / radii[k + 1])
        self._p0 = np.array(starts)
        self._h0 = np.array(heads)
        self._len = np.array(lens)
        self._kappa = np.array(curvs)
        self._s0 = np.concatenate([[0.0], np.cumsum(self._len)[:-1]])
        self.length = float(np.sum(self._len))

    # -- timing ---------------------------------------------------------------------
    def _constants(self) -> tuple[float, float, float, float, float, float]:
        """(a, vmax, t1, cruise_t, t2, t3) of the trapezoid profile (triangular if short)."""
        a, vmax, total = self.accel, self.cruise, self.length
        ramp = vmax / a
        if self.stop_at_end:
            if a * ramp**2 > total:  # triangular profile
                ramp = float(np.sqrt(total / a))
                vmax = a * ramp
            cruise_t = (total - a * ramp**2) / vmax
        else:
            ramp = min(ramp, float(np.sqrt(2 * total / a)))
            vmax = a * ramp
            cruise_t = max((total - 0.5 * a * ramp**2) / vmax, 0.0)
        t1, t2 = ramp, ramp + cruise_t
        t3 = t2 + (ramp if self.stop_at_end else 0.0)
        return a, vmax, t1, cruise_t, t2, t3

    @property
    def duration(self) -> float:
        """Time at which the leader reaches the last waypoint, s."""
        ramp = self.cruise / self.accel
        if self.stop_at_end:
            if self.accel * ramp**2 > self.length:
                return self.start_time + 2 * np.sqrt(self.length / self.accel)
            return self.start_time + 2 * ramp + (self.length - self.accel * ramp**2) / self.cruise
        return self.start_time + ramp + (self.length - 0.5 * self.accel * ramp**2) / self.cruise

    def _profile_row(self) -> Array:
        """(8,) [start, a, vmax, t1, cruise_t, t2, t3, total] of :func:`trapezoid`."""
        return np.array([self.start_time, *self._constants(), self.length])

    def sample(self, t: object) -> LeaderSample:
        """Leader kinematics at times ``t`` (scalar or (M,)), arrays of shape (M, ...)."""
        tt = np.ascontiguousarray(np.atleast_1d(np.asarray(t, dtype=np.float64)).ravel())
        xy, h, speed, acc, kap = sample_leaders(
            tt,
            np.zeros(tt.shape[0], dtype=np.intp),
            self._p0[None],
            self._h0[None],
            self._kappa[None],
            self._s0[None],
            self._profile_row()[None],
            np.array([self._len.shape[0]], dtype=np.intp),
        )
        return LeaderSample(xy, h, speed, acc, kap)


# ---------------------------------------------------------------- compiled formulas
@njit(cache=True, error_model="numpy", inline="always")
def trapezoid(
    t: float,
    start: float,
    a: float,
    vmax: float,
    t1: float,
    cruise_t: float,
    t2: float,
    t3: float,
    total: float,
) -> tuple[float, float, float]:
    """Arc length s (m), speed (m/s) and acceleration (m/s^2) along the path of one
    leader's trapezoid speed profile at time t (s): at rest until ``start``, then with
    tau = t - start: s = a tau^2/2 while tau < t1 (ramp up), a t1^2/2 + vmax (tau - t1)
    while tau < t2 (cruise), then the ramp down at -a; from tau >= t3 at rest on s =
    total. Speed never below 0, s never above total; the acceleration is 0 at rest."""
    tau = max(t - start, 0.0)
    if tau < t1:
        s, speed, acc = 0.5 * a * tau**2, a * tau, a
    elif tau < t2:
        s, speed, acc = 0.5 * a * t1**2 + vmax * (tau - t1), vmax, 0.0
    else:
        r = tau - t2
        s = 0.5 * a * t1**2 + vmax * cruise_t + vmax * r - 0.5 * a * r**2
        speed, acc = vmax - a * r, -a
    done = tau >= t3
    s = total if done else min(s, total)
    speed = 0.0 if done else max(speed, 0.0)
    if done or (tau <= 0 and t <= start):
        acc = 0.0
    if start > 0 and t < start:
        acc = 0.0
    return s, speed, acc


@njit(cache=True, error_model="numpy", inline="always")
def leader_at(
    t: float, g: int, p0: Array, h0: Array, kappa: Array, s0: Array, prof: Array, count: Index
) -> tuple[float, float, float, float, float, float]:
    """Leader g at time t (s): its :func:`trapezoid` arc length s, clipped to [0, total],
    gives the point (x, y), heading h and curvature kappa of :func:`.path.curve_at`.
    Tables as in :class:`LeaderSet`. Returns (x, y, h, speed, accel, kappa)."""
    pr = prof[g]
    s, spd, acc = trapezoid(t, pr[0], pr[1], pr[2], pr[3], pr[4], pr[5], pr[6], pr[7])
    s = min(max(s, 0.0), pr[7])
    x, y, h, kap = curve_at(s, g, p0, h0, kappa, s0, count)
    return x, y, h, spd, acc, kap


@njit(cache=True, error_model="numpy")
def sample_leaders(
    times: Array,
    rows: Index,
    p0: Array,
    h0: Array,
    kappa: Array,
    s0: Array,
    prof: Array,
    count: Index,
) -> tuple[Array, Array, Array, Array, Array]:
    """:func:`leader_at` of leader rows[m] at times[m], m < M (the fleet function of
    :meth:`PolylineLeader.sample` and :meth:`LeaderSet.sample`). Tables as in
    :class:`LeaderSet`. Returns xy (M, 2) m, heading (M,) rad, speed (M,) m/s,
    accel (M,) m/s^2, curvature (M,) 1/m."""
    m_n = times.shape[0]
    xy = np.empty((m_n, 2))
    heading = np.empty(m_n)
    speed = np.empty(m_n)
    accel = np.empty(m_n)
    curv = np.empty(m_n)
    for m in range(m_n):
        x, y, h, spd, acc, kap = leader_at(times[m], rows[m], p0, h0, kappa, s0, prof, count)
        xy[m, 0], xy[m, 1] = x, y
        heading[m], speed[m], accel[m], curv[m] = h, spd, acc, kap
    return xy, heading, speed, accel, curv


@njit(cache=True, error_model="numpy", inline="always")
def rigid_slot(
    px: float,
    py: float,
    psi: float,
    spd: float,
    acc_t: float,
    kap: float,
    ox: float,
    oy: float,
) -> tuple[float, float, float, float, float, float, float]:
    """The slot at offset (ox, oy) (m, leader frame) of a leader at (px, py) (m) with
    heading psi (rad), speed spd (m/s), acceleration acc_t (m/s^2) along its path and
    curvature kap (1/m); psi_dot = kap spd, psi_ddot = kap acc_t, t = (cos, sin) psi,
    n = J t, J the 90-degree rotation:
    slot = p + R(psi) o; vel = spd t + psi_dot J R(psi) o;
    acc = acc_t t + spd^2 kap n + psi_ddot J R(psi) o - psi_dot^2 R(psi) o.
    Returns (x, y, vx, vy, ax, ay, psi_dot)."""
    c, s_ = math.cos(psi), math.sin(psi)
    rox, roy = c * ox - s_ * oy, s_ * ox + c * oy
    jx, jy = -roy, rox
    wdot = kap * spd
    wddot = kap * acc_t
    cen = spd**2 * kap
    w2 = wdot**2
    return (
        px + rox,
        py + roy,
        spd * c + wdot * jx,
        spd * s_ + wdot * jy,
        acc_t * c + cen * -s_ + wddot * jx - w2 * rox,
        acc_t * s_ + cen * c + wddot * jy - w2 * roy,
        wdot,
    )


@njit(cache=True, error_model="numpy")
def slot_arrays(
    t: float,
    p0: Array,
    h0: Array,
    kappa: Array,
    s0: Array,
    prof: Array,
    count: Index,
    group: Index,
    offsets: Array,
    follow: NDArray[np.bool_],
    xy: Array,
    vel: Array,
    acc: Array,
    heading: Array,
    rate: Array,
) -> None:
    """Slots of N robots at time t (s) (the fleet function of :func:`slot_targets`):
    robot i is :func:`rigid_slot` at offsets[i] (N, 2) of leader group[i] (N,)
    (:func:`leader_at`, once per leader), or, where follow[i] (N,), the
    :func:`.path.path_slot` at offsets[i] = (along, across) along that leader's path.
    Tables as in :class:`LeaderSet`.
    Writes xy (N, 2) m, vel (N, 2) m/s, acc (N, 2) m/s^2, heading (N,) rad and
    rate (N,) rad/s into the arrays given (allocated by the caller: cheaper than
    returning new arrays to Python). A group index outside the leaders raises
    IndexError."""
    if offsets.shape[0] != group.shape[0] or follow.shape[0] != group.shape[0]:
        raise ValueError("slot_targets: group (N,), offsets (N, 2) and follow (N,) differ in N")
    g_n = prof.shape[0]
    lead = np.empty((g_n, 6))
    for g in range(g_n):
        lead[g, 0], lead[g, 1], lead[g, 2], lead[g, 3], lead[g, 4], lead[g, 5] = leader_at(
            t, g, p0, h0, kappa, s0, prof, count
        )
    for i in range(group.shape[0]):
        g = group[i]
        if g < 0 or g >= g_n:
            raise IndexError("slot_targets: group index outside the leaders")
        ld = lead[g]
        if follow[i]:
            pr = prof[g]
            s = trapezoid(t, pr[0], pr[1], pr[2], pr[3], pr[4], pr[5], pr[6], pr[7])[0]
            s = min(max(s, 0.0), pr[7])
            xy[i, 0], xy[i, 1], vel[i, 0], vel[i, 1], acc[i, 0], acc[i, 1], h, w = path_slot(
                s, ld[3], ld[4], offsets[i, 0], offsets[i, 1], g, p0, h0, kappa, s0, count
            )
            heading[i], rate[i] = h, w
            continue
        xy[i, 0], xy[i, 1], vel[i, 0], vel[i, 1], acc[i, 0], acc[i, 1], rate[i] = rigid_slot(
            ld[0], ld[1], ld[2], ld[3], ld[4], ld[5], offsets[i, 0], offsets[i, 1]
        )
        heading[i] = ld[2]


# ---------------------------------------------------------------- many leaders at once
class LeaderSet:
    """Many leaders sampled at one instant without a Python loop over them.

    The segments of every leader are padded into (G, S) tables (p0 (G, S, 2) segment
    starts, m; h0 (G, S) start headings, rad; kappa (G, S) curvatures, 1/m; s0 (G, S)
    arc lengths at the starts, m, padding +inf; count (G,) segments per leader) and the
    profile constants into prof (G, 8) [start, a, vmax, t1, cruise_t, t2, t3, total];
    :meth:`sample` evaluates the same compiled formulas as :meth:`PolylineLeader.sample`,
    so the results are identical to sampling each leader in turn.
    """

    def __init__(self, leaders: list[PolylineLeader]) -> None:
        self.leaders = leaders
        g = len(leaders)
        s_max = max((len(ld._len) for ld in leaders), default=1)
        self._p0 = np.zeros((g, s_max, 2))
        self._h0 = np.zeros((g, s_max))
        self._kappa = np.zeros((g, s_max))
        self._s0 = np.full((g, s_max), np.inf)
        self._prof = np.zeros((g, 8))
        for k, ld in enumerate(leaders):  # once, at construction
            m = len(ld._len)
            self._p0[k, :m] = ld._p0
            self._h0[k, :m] = ld._h0
            self._kappa[k, :m] = ld._kappa
            self._s0[k, :m] = ld._s0
            self._prof[k] = ld._profile_row()
        self._count = np.array([len(ld._len) for ld in leaders], dtype=np.intp)
        self._rows = np.arange(g, dtype=np.intp)

    def sample(self, t: float) -> LeaderSample:
        """Kinematics of every leader at time t, (G, ...) arrays."""
        tt = np.full(len(self.leaders), float(t))
        xy, h, speed, acc, kap = sample_leaders(
            tt, self._rows, self._p0, self._h0, self._kappa, self._s0, self._prof, self._count
        )
        return LeaderSample(xy, h, speed, acc, kap)


def _as(a: object, dtype: type, ndim: int) -> np.ndarray:
    """a as a C-contiguous array of ``dtype`` (itself when it already is one)."""
    if isinstance(a, np.ndarray) and a.dtype == dtype and a.flags.c_contiguous:
        return a
    out: np.ndarray = np.ascontiguousarray(a, dtype=dtype)
    return out.reshape(-1, 2) if ndim == 2 else out.reshape(-1)


def slot_targets(
    leaders: list[PolylineLeader] | LeaderSet,
    group: NDArray[np.intp],
    offsets: Array,
    t: float,
    follow: NDArray[np.bool_] | None = None,
) -> SlotTargets:
    """Slots of N robots at time t: robot i rides at ``offsets[i]`` (leader frame) of leader
    ``group[i]``.

    For leader position p, heading psi, speed s, acceleration a along the path and
    curvature kappa (so psi_dot = kappa s and, on arcs, psi_ddot = kappa a):
    slot = p + R(psi) o; vel = s t + psi_dot R(psi) J o;
    acc = a t + s^2 kappa n + psi_ddot R(psi) J o - psi_dot^2 R(psi) o,
    with t, n the path tangent and normal and J the 90-degree rotation
    (:func:`rigid_slot`). Robots with ``follow[i]`` (N,) bool (default: none) ride
    along the leader's path instead (:func:`.path.path_slot`). ``leaders`` may be a
    :class:`LeaderSet` (built once: large fleets, every tick) or a list (a LeaderSet is
    built for the call).
    Shapes: group (N,), offsets (N, 2); returns (N, ...) arrays.
    """
    ls = leaders if isinstance(leaders, LeaderSet) else LeaderSet(list(leaders))
    grp = _as(group, np.intp, 1)
    n = grp.shape[0]
    xy, vel, acc = np.empty((n, 2)), np.empty((n, 2)), np.empty((n, 2))
    heading, rate = np.empty(n), np.empty(n)
    slot_arrays(
        float(t),
        ls._p0,
        ls._h0,
        ls._kappa,
        ls._s0,
        ls._prof,
        ls._count,
        grp,
        _as(offsets, np.float64, 2),
        np.zeros(n, np.bool_) if follow is None else np.ascontiguousarray(follow, np.bool_),
        xy,
        vel,
        acc,
        heading,
        rate,
    )
    return SlotTargets(xy=xy, vel=vel, acc=acc, heading=heading, rate=rate)
