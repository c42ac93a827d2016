"""The knot back-off (default controller), compiled.

Mirrors ``numpy_ref.conflict.knot_yield`` (who yields in a knot of pinned
robots) and ``FleetController._backoff`` (the seconds each robot has left backing out).

A robot yields when it is pinned, touches at least one pinned partner (body clearance
below ``touch``, ``ControllerParams.knot.touch``) and its index is below those of all
its touching pinned partners.
This is a per-robot rule over its direct partners, not over connected components: the
lowest index of every knot yields, and so may others (in the chain 0-2-1, robots 0 and
1 both yield, their only partner being 2).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]
Index = NDArray[np.intp]
Bool = NDArray[np.bool_]


@njit(cache=True, error_model="numpy", inline="always")
def knot_touch(pinned_i: bool, pinned_j: bool, clear: float, touch: float) -> bool:
    """Whether a body pair is a link of a knot: both robots pinned and their body
    clearance ``clear`` (m) below ``touch`` m (NaN: no)."""
    return pinned_i and pinned_j and clear < touch


@njit(cache=True, error_model="numpy", inline="always")
def time_left(prev: float, dt: float) -> float:
    """Back-off seconds left after one tick: max(prev - dt, 0), s (NaN stays NaN, as
    np.maximum)."""
    t = prev - dt
    if t < 0.0:
        return 0.0
    return t


@njit(cache=True, error_model="numpy", inline="always")
def is_pinned(
    stuck: bool, v: float, omega: float, left: float, pinned_speed: float, pinned_turn: float
) -> bool:
    """Pinned (default's knot rule): stuck (eq. 9), the last command still
    (|v| < pinned_speed m/s and |omega| < pinned_turn rad/s) and no back-off running
    (left <= 0 s)."""
    return stuck and abs(v) < pinned_speed and abs(omega) < pinned_turn and left <= 0.0


@njit(cache=True, error_model="numpy")
def _yields(pinned: Bool, i: Index, j: Index, clear: Array, keep: Bool, touch: float) -> Bool:
    """knot_yield over the pairs with keep[p]."""
    n = pinned.shape[0]
    lowest = np.full(n, n, np.intp)  # the lowest index among each robot's partners
    for p in range(i.shape[0]):
        if not keep[p]:
            continue
        a = i[p]
        b = j[p]
        if knot_touch(pinned[a], pinned[b], clear[p], touch):
            if b < lowest[a]:
                lowest[a] = b
            if a < lowest[b]:
                lowest[b] = a
    out = np.zeros(n, np.bool_)
    for r in range(n):
        out[r] = lowest[r] < n and r < lowest[r]
    return out


@njit(cache=True, error_model="numpy")
def knot_yield(pinned: Bool, i: Index, j: Index, clear: Array, touch: float) -> Bool:
    """Who backs off in a knot (default's knot rule), (N,) bool.

    Mirrors ``numpy_ref.conflict.knot_yield``. pinned (N,) bool; body pairs
    i, j (K,) int at clearance ``clear`` (K,) m. Pairs with both ends pinned and
    clearance below ``touch`` m (``knot.touch``) touch; a robot yields when it has a
    touching partner and its index is below those of all of them (a pair (r, r) never
    makes r yield). No pairs: nobody yields.
    """
    keep = np.ones(i.shape[0], np.bool_)
    return _yields(pinned, i, j, clear, keep, touch)


@njit(cache=True, error_model="numpy")
def backoff(
    stuck: Bool,
    draw: Bool,
    v_prev: Array,
    omega_prev: Array,
    backoff_prev: Array,
    i: Index,
    j: Index,
    clear: Array,
    group: Index,
    dt: float,
    hold: float,
    pinned_speed: float,
    pinned_turn: float,
    touch: float,
) -> Array:
    """Seconds each robot has left backing out of a knot (default), (N,) s.

    Mirrors ``FleetController._backoff`` while the back-off is on (knot.speed != 0;
    when it is off numpy returns None and this function is not called). stuck, draw (N,)
    bool: eq. 9 deadlock and fresh disturbance draw of this tick; v_prev (N,) m/s and
    omega_prev (N,) rad/s the last commands; backoff_prev (N,) s the previous timers
    (pass zeros where numpy's memory holds None: max(0 - dt, 0) = 0); body pairs i, j
    (K,) int at clearance ``clear`` (K,) m; group (N,) int formation index; dt s;
    hold s (``knot.hold``); pinned_speed m/s and pinned_turn rad/s (``knot.pinned_speed``,
    ``knot.pinned_turn``); touch m (``knot.touch``).

    left = :func:`time_left`; pinned = :func:`is_pinned`; a pinned robot that draws and
    yields (:func:`knot_yield` over the pairs of different formations) gets ``hold``,
    every other robot ``left``.
    """
    n = stuck.shape[0]
    left = np.empty(n)
    pinned = np.empty(n, np.bool_)
    for r in range(n):
        left[r] = time_left(backoff_prev[r], dt)
        pinned[r] = is_pinned(
            stuck[r], v_prev[r], omega_prev[r], left[r], pinned_speed, pinned_turn
        )
    keep = np.empty(i.shape[0], np.bool_)
    for p in range(i.shape[0]):
        keep[p] = group[i[p]] != group[j[p]]
    knot = _yields(pinned, i, j, clear, keep, touch)
    out = np.empty(n)
    for r in range(n):
        out[r] = hold if (draw[r] and pinned[r] and knot[r]) else left[r]
    return out
