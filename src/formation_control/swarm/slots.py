"""Slot targets of N robots from G leaders, compiled (the same formulas as
:meth:`formation_control.reference.LeaderSet.sample` and
:func:`formation_control.reference.slot_targets`, without numpy temporaries)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.reference import LeaderSet
from formation_control.state import SlotTargets

Array = NDArray[np.float64]
Index = NDArray[np.intp]


@njit(cache=True, error_model="numpy")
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
    """Arc length (m), speed (m/s), acceleration (m/s^2) of one leader's trapezoid speed
    profile at time t (:func:`formation_control.reference._trapezoid`)."""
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


@njit(cache=True, error_model="numpy")
def _slots(
    t: float,
    p0: Array,
    h0: Array,
    kappa: Array,
    s0: Array,
    consts: Array,
    start: Array,
    total: Array,
    count: Index,
    group: Index,
    offsets: Array,
) -> tuple[Array, Array, Array, Array, Array]:
    g_n = start.shape[0]
    lx = np.empty(g_n)
    ly = np.empty(g_n)
    lc = np.empty(g_n)
    ls = np.empty(g_n)
    lspd = np.empty(g_n)
    lacc = np.empty(g_n)
    lkap = np.empty(g_n)
    lpsi = np.empty(g_n)
    for g in range(g_n):
        s, spd, acc = trapezoid(
            t,
            start[g],
            consts[0, g],
            consts[1, g],
            consts[2, g],
            consts[3, g],
            consts[4, g],
            consts[5, g],
            total[g],
        )
        s = min(max(s, 0.0), total[g])
        k = -1
        for q in range(s0.shape[1]):
            if s0[g, q] <= s:
                k += 1
        k = min(max(k, 0), count[g] - 1)
        u = s - s0[g, k]
        kap = kappa[g, k]
        hh0 = h0[g, k]
        h = hh0 + kap * u
        if abs(kap) < 1e-12:
            dx, dy = u * math.cos(hh0), u * math.sin(hh0)
        else:
            dx = (math.sin(h) - math.sin(hh0)) / kap
            dy = -(math.cos(h) - math.cos(hh0)) / kap
        lx[g], ly[g] = p0[g, k, 0] + dx, p0[g, k, 1] + dy
        lc[g], ls[g], lpsi[g] = math.cos(h), math.sin(h), h
        lspd[g], lacc[g], lkap[g] = spd, acc, kap
    n = group.shape[0]
    xy = np.empty((n, 2))
    vel = np.empty((n, 2))
    acc_out = np.empty((n, 2))
    heading = np.empty(n)
    rate = np.empty(n)
    for i in range(n):
        g = group[i]
        c, s_ = lc[g], ls[g]
        spd, at, kap = lspd[g], lacc[g], lkap[g]
        ox, oy = offsets[i, 0], offsets[i, 1]
        rox, roy = c * ox - s_ * oy, s_ * ox + c * oy
        jx, jy = -roy, rox
        wdot = kap * spd
        wddot = kap * at
        xy[i, 0], xy[i, 1] = lx[g] + rox, ly[g] + roy
        vel[i, 0], vel[i, 1] = spd * c + wdot * jx, spd * s_ + wdot * jy
        cen = spd**2 * kap
        w2 = wdot**2
        acc_out[i, 0] = at * c + cen * -s_ + wddot * jx - w2 * rox
        acc_out[i, 1] = at * s_ + cen * c + wddot * jy - w2 * roy
        heading[i] = lpsi[g]
        rate[i] = wdot
    return xy, vel, acc_out, heading, rate


def slot_targets(leaders: LeaderSet, group: Index, offsets: Array, t: float) -> SlotTargets:
    """Slots of N robots at time t (as :func:`formation_control.reference.slot_targets`
    with a LeaderSet, equal to round-off): group (N,), offsets (N, 2)."""
    ls = leaders
    xy, vel, acc, heading, rate = _slots(
        float(t),
        ls._p0,
        ls._h0,
        ls._kappa,
        ls._s0,
        np.ascontiguousarray(ls._consts),
        ls._start.astype(np.float64),
        ls._total.astype(np.float64),
        ls._count.astype(np.intp),
        np.ascontiguousarray(group, dtype=np.intp),
        np.ascontiguousarray(offsets, dtype=np.float64),
    )
    return SlotTargets(xy=xy, vel=vel, acc=acc, heading=heading, rate=rate)
