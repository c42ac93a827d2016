"""Neighbour search: every pair of robots closer than P, each pair once.

One function, :func:`neighbour_pairs`, hides the method so that a spatial index
can replace all-pairs for large fleets without touching the controller: below
``ALL_PAIRS_MAX`` robots it tests all pairs, above it queries scipy's cKDTree.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Index = NDArray[np.intp]

ALL_PAIRS_MAX = 256


def all_pairs(xy: NDArray[np.float64], radius: float) -> tuple[Index, Index]:
    """Pairs (i < j) with ||xy_i - xy_j|| < radius by testing all N(N-1)/2 pairs.

    xy (N, 2), m. Returns two (K,) index arrays in lexicographic order.
    """
    n = xy.shape[0]
    i, j = np.triu_indices(n, k=1)
    d2 = np.sum((xy[i] - xy[j]) ** 2, axis=1)
    keep = d2 < radius * radius
    return i[keep].astype(np.intp), j[keep].astype(np.intp)


def tree_pairs(xy: NDArray[np.float64], radius: float) -> tuple[Index, Index]:
    """Same result as :func:`all_pairs` through a k-d tree (scipy.spatial.cKDTree)."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(xy).query_pairs(radius, output_type="ndarray")
    if len(pairs) == 0:
        empty = np.zeros(0, dtype=np.intp)
        return empty, empty
    pairs = np.sort(pairs, axis=1)
    # query_pairs uses <=; keep the strict inequality of the paper's d_ij < P
    d2 = np.sum((xy[pairs[:, 0]] - xy[pairs[:, 1]]) ** 2, axis=1)
    pairs = pairs[d2 < radius * radius]
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    pairs = pairs[order]
    return pairs[:, 0].astype(np.intp), pairs[:, 1].astype(np.intp)


def neighbour_pairs(xy: NDArray[np.float64], radius: float) -> tuple[Index, Index]:
    """Every pair (i < j) of robots closer than ``radius`` (the paper's P), each once."""
    if xy.shape[0] <= ALL_PAIRS_MAX:
        return all_pairs(xy, radius)
    return tree_pairs(xy, radius)
