"""Slot exchange within a formation (default controller), compiled.

Mirrors ``numpy_ref.assign.swap_gain``, ``numpy_ref.assign.greedy_swaps``
and ``FleetController._reassign`` (only pairs of one formation exchange). The greedy
rule is one pass, not a sorted sweep: a pair whose gain exceeds the threshold swaps when
its gain is the largest (>=) of every qualifying pair either robot is in, and no other
such winning pair shares a robot (an exact tie between two pairs sharing a robot: neither
swaps this call). Lengths in m, gains in m^2.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]
Index = NDArray[np.intp]
Bool = NDArray[np.bool_]


@njit(cache=True, error_model="numpy", inline="always")
def _sq(ax: float, ay: float, bx: float, by: float) -> float:
    """|a - b|^2, m^2."""
    dx = ax - bx
    dy = ay - by
    return dx * dx + dy * dy


@njit(cache=True, error_model="numpy", inline="always")
def pair_swap_gain(
    xix: float,
    xiy: float,
    xjx: float,
    xjy: float,
    six: float,
    siy: float,
    sjx: float,
    sjy: float,
) -> float:
    """Gain of exchanging two robots' slots (default's exchange rule), m^2.

    |x_i - s_i|^2 + |x_j - s_j|^2 - |x_i - s_j|^2 - |x_j - s_i|^2 for robot positions
    x_i, x_j and their current slots s_i, s_j (m): the decrease of the summed squared
    distances robot -> slot. Positive when the exchange shortens them.
    """
    return (
        _sq(xix, xiy, six, siy)
        + _sq(xjx, xjy, sjx, sjy)
        - _sq(xix, xiy, sjx, sjy)
        - _sq(xjx, xjy, six, siy)
    )


@njit(cache=True, error_model="numpy")
def swap_gain(xy: Array, target: Array, i: Index, j: Index) -> Array:
    """Gains (K,) m^2 of exchanging the slots of the pairs (i, j) (K,) int.

    Mirrors ``numpy_ref.assign.swap_gain`` (:func:`pair_swap_gain` per
    pair). xy (N, 2) robot positions m; target (N, 2) their current slots m.
    """
    k = i.shape[0]
    out = np.empty(k)
    for p in range(k):
        a = i[p]
        b = j[p]
        out[p] = pair_swap_gain(
            xy[a, 0],
            xy[a, 1],
            xy[b, 0],
            xy[b, 1],
            target[a, 0],
            target[a, 1],
            target[b, 0],
            target[b, 1],
        )
    return out


@njit(cache=True, error_model="numpy")
def _greedy(assign: Index, i: Index, j: Index, cand: Index, gain: Array) -> Index:
    """greedy_swaps over the candidate pairs cand (C,) (indices into i, j, ascending),
    whose gains gain (C,) exceed the threshold."""
    out = assign.copy()
    if cand.shape[0] == 0:
        return out
    n = assign.shape[0]
    best = np.full(n, -np.inf)
    for c in range(cand.shape[0]):
        a, b, g = i[cand[c]], j[cand[c]], gain[c]
        if g > best[a]:
            best[a] = g
        if g > best[b]:
            best[b] = g
    win = np.zeros(cand.shape[0], np.bool_)
    count = np.zeros(n, np.intp)
    for c in range(cand.shape[0]):
        a, b = i[cand[c]], j[cand[c]]
        if gain[c] >= best[a] and gain[c] >= best[b]:
            win[c] = True
            count[a] += 1
            count[b] += 1
    for c in range(cand.shape[0]):
        a, b = i[cand[c]], j[cand[c]]
        if win[c] and count[a] == 1 and count[b] == 1:
            out[a] = assign[b]
            out[b] = assign[a]
    return out


@njit(cache=True, error_model="numpy")
def greedy_swaps(assign: Index, i: Index, j: Index, gain: Array, threshold: float) -> Index:
    """Slot indices (N,) int after the greedy exchanges (default's exchange rule).

    Mirrors ``numpy_ref.assign.greedy_swaps`` (see the module docstring for
    the rule). assign (N,) int the slot each robot tracks; pairs i, j (K,) int; gain
    (K,) m^2 (:func:`swap_gain`); threshold m^2. Returns a new array (a permutation when
    ``assign`` is one); unchanged values when no gain exceeds the threshold.
    """
    cand = np.flatnonzero(gain > threshold)
    return _greedy(assign, i, j, cand, gain[cand])


@njit(cache=True, error_model="numpy")
def reassign(
    xy: Array,
    slot_xy: Array,
    i: Index,
    j: Index,
    current: Index,
    group: Index,
    keeps: Bool,
    threshold: float,
) -> Index:
    """The slot each robot tracks this tick (default's exchange rule), (N,) int.

    Mirrors ``FleetController._reassign`` while reassign_slots is on: the pairs (i, j)
    (K,) int of one formation (group[i] == group[j], group (N,) int), neither of which
    keeps its slot (keeps (N,) bool: a robot leader, whose own pose carries its
    formation, never takes a follower's slot), whose exchange of
    their current slots shortens the summed squared distances by more than
    ``threshold`` m^2 (``exchange.min_gain``) exchange them (:func:`greedy_swaps`). xy (N, 2)
    robot positions m; slot_xy (N, 2) the formation's slots m, unpermuted; current (N,)
    int the slot each robot tracked so far (np.arange(N) where numpy's memory holds
    None). Returns a new array.
    """
    k = i.shape[0]
    cand = np.empty(k, np.intp)  # the pairs whose gain exceeds the threshold, in order
    gain = np.empty(k)
    c = 0
    for p in range(k):
        a = i[p]
        b = j[p]
        if group[a] == group[b] and not keeps[a] and not keeps[b]:
            sa = current[a]
            sb = current[b]
            g = pair_swap_gain(
                xy[a, 0],
                xy[a, 1],
                xy[b, 0],
                xy[b, 1],
                slot_xy[sa, 0],
                slot_xy[sa, 1],
                slot_xy[sb, 0],
                slot_xy[sb, 1],
            )
            if g > threshold:
                cand[c] = p
                gain[c] = g
                c += 1
    return _greedy(current, i, j, cand[:c], gain[:c])
