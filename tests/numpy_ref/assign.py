"""Slot reassignment within a formation (default): members that have swapped places swap
slots instead of pushing through each other.

The robots of one formation are interchangeable, but the paper ties each follower to
one virtual robot. When two members end up near each other's slots (a crossing
formation or an obstacle pushed them round), each drives straight through the other
and the pair, often with a third member between them, locks in a symmetric deadlock.
Giving each the other's slot removes the conflict; it is the pairwise step of the
minimum-sum-of-squares assignment that makes straight paths to slots collision-free
(Turpin, Michael and Kumar, "CAPT", 2014).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Index = NDArray[np.intp]


def swap_gain(xy: Array, target: Array, i: Index, j: Index) -> Array:
    """Decrease of the summed squared distances robot -> slot if robots i and j (K,)
    exchanged their slots: |x_i - s_i|^2 + |x_j - s_j|^2 - |x_i - s_j|^2 - |x_j - s_i|^2,
    m^2 (K,). xy, target (N, 2): positions and currently assigned slots, m."""

    def sq(a: Array, b: Array) -> Array:
        d = a - b
        return np.asarray(np.einsum("kd,kd->k", d, d))

    return sq(xy[i], target[i]) + sq(xy[j], target[j]) - sq(xy[i], target[j]) - sq(xy[j], target[i])


def greedy_swaps(assign: Index, i: Index, j: Index, gain: Array, threshold: float) -> Index:
    """Slot indices (N,) after exchanging the slots of the pairs (i, j) (K,) whose ``gain``
    (m^2, :func:`swap_gain`) exceeds ``threshold`` and is the largest of every pair
    either robot is in (so each robot swaps at most once per call, in one vectorised
    pass; a pair it beat may swap on a later tick). ``assign[r]`` is the slot robot r
    tracks; the result is again a permutation."""
    ok = gain > threshold
    if not np.any(ok):
        return assign
    i, j, g = i[ok], j[ok], gain[ok]
    best = np.full(assign.shape[0], -np.inf)
    np.maximum.at(best, i, g)
    np.maximum.at(best, j, g)
    win = (g >= best[i]) & (g >= best[j])
    # an exact tie between two pairs sharing a robot: neither swaps this call
    wi, wj = i[win], j[win]
    count = np.bincount(np.concatenate([wi, wj]), minlength=assign.shape[0])
    single = (count[wi] == 1) & (count[wj] == 1)
    wi, wj = wi[single], wj[single]
    out = assign.copy()
    out[wi], out[wj] = assign[wj], assign[wi]
    return out
