"""Points on a leader's driven path by arc length, and the slots that ride along it.

A virtual leader drives the rounded polyline of
:class:`~formation_control.formation.leader.PolylineLeader`: straight segments and
circular arcs, tabulated per leader (p0, h0, kappa, s0, count as in
:class:`~formation_control.formation.leader.LeaderSet`). :func:`curve_at` gives the point
at any arc length s of that path; before the start (s < 0) and past the end (s > total)
the path goes on straight along the first and the last heading (the first and the last
segments are straight). :func:`path_slot` is a slot measured along and across that path
(``follow: path`` and ``trail`` formations) instead of in the leader's frame.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]
Index = NDArray[np.intp]

STRAIGHT_CURVATURE = 1e-12
"""1/m: a path segment with |curvature| below this is a straight line."""


@njit(cache=True, error_model="numpy", inline="always")
def curve_at(
    s: float, g: int, p0: Array, h0: Array, kappa: Array, s0: Array, count: Index
) -> tuple[float, float, float, float]:
    """The point at arc length s (m) on leader g's path: on segment k (the last whose
    start s0[g, k] <= s, at least 0, at most count[g] - 1), u = s - s0[g, k] along it from
    p0[g, k] (m) with start heading h0[g, k] (rad) and curvature kappa[g, k] (1/m):
    h = h0 + kappa u; p = p0 + (sin h - sin h0, -(cos h - cos h0)) / kappa, or
    p0 + u (cos h0, sin h0) where |kappa| < STRAIGHT_CURVATURE (so s < 0 and s past the
    end continue the straight first and last segments). Returns (x, y, h, kappa)."""
    k = -1
    for q in range(count[g]):  # segment starts are sorted
        if s0[g, q] <= s:
            k = q
        else:
            break
    k = min(max(k, 0), count[g] - 1)
    u = s - s0[g, k]
    kap = kappa[g, k]
    hh0 = h0[g, k]
    h = hh0 + kap * u
    if abs(kap) < STRAIGHT_CURVATURE:
        dx, dy = u * math.cos(hh0), u * math.sin(hh0)
    else:
        dx = (math.sin(h) - math.sin(hh0)) / kap
        dy = -(math.cos(h) - math.cos(hh0)) / kap
    return p0[g, k, 0] + dx, p0[g, k, 1] + dy, h, kap


@njit(cache=True, error_model="numpy", inline="always")
def path_slot(
    s_lead: float,
    spd: float,
    acc_t: float,
    along: float,
    across: float,
    g: int,
    p0: Array,
    h0: Array,
    kappa: Array,
    s0: Array,
    count: Index,
) -> tuple[float, float, float, float, float, float, float, float]:
    """The slot at offset (along, across) (m) measured along leader g's path: with the
    leader at arc length s_lead (m), moving at spd (m/s) and accelerating at acc_t (m/s^2)
    along its path, the slot sits at sigma = s_lead + along on the path
    (:func:`curve_at`: point q, heading h, curvature kappa, tangent t = (cos, sin) h,
    normal n = (-sin, cos) h), displaced ``across`` along n. With f = 1 - across kappa
    (d n / d sigma = -kappa t, and sigma moves at spd):
    slot = q + across n; vel = spd f t; acc = acc_t f t + spd^2 f kappa n;
    heading h, turn rate kappa spd. A leader at rest leaves the slot at rest.
    Returns (x, y, vx, vy, ax, ay, heading, rate)."""
    x, y, h, kap = curve_at(s_lead + along, g, p0, h0, kappa, s0, count)
    c, s_ = math.cos(h), math.sin(h)
    f = 1.0 - across * kap
    cen = spd * spd * f * kap
    return (
        x - across * s_,
        y + across * c,
        spd * f * c,
        spd * f * s_,
        acc_t * f * c - cen * s_,
        acc_t * f * s_ + cen * c,
        h,
        kap * spd,
    )
