"""Eq. 4 compiled: the resultant force of each robot, a plain sum of signed parts.

Per element: :func:`finite_or_zero` (the guard that keeps NaN and infinities away from the
wheel commands). Fleet level: :func:`resultant`, which mirrors
``numpy_ref.forces.resultant``. numpy's ``resultant(*parts)`` takes the parts
as separate arguments; here they arrive stacked as one (P, N, 2) array, summed in the
order given, starting from 0.0 as numpy does.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]


@njit(cache=True, error_model="numpy")
def finite_or_zero(a: float) -> float:
    """Eq. 4's guard for one force component (N): ``a`` if finite, else 0.0
    (``np.nan_to_num(a, nan=0.0, posinf=0.0, neginf=0.0)``)."""
    return a if np.isfinite(a) else 0.0


@njit(cache=True, error_model="numpy")
def resultant(parts: Array) -> Array:
    """Eq. 4: F_i = F_iR + sum_j F_ij - sum_k F_ik (+ eq. 9/10 terms), for the fleet.

    parts (P, N, 2): every force term already signed (obstacle repulsion pointing away
    from the obstacle), N. Returns their sum (N, 2), N, with non-finite components set to
    0 (:func:`finite_or_zero`). P = 0 (no parts, which numpy's ``resultant`` refuses)
    gives zeros.
    """
    n = parts.shape[1]
    out = np.empty((n, 2))
    for r in range(n):
        for d in range(2):
            total = 0.0
            for p in range(parts.shape[0]):
                total = total + parts[p, r, d]
            out[r, d] = finite_or_zero(total)
    return out
