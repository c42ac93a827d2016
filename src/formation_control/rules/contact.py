"""The contact barrier between robot bodies (default controller), compiled.

Mirrors ``numpy_ref.forces.contact_force``: for a body pair (i, j) at
clearance c below ``distance`` (m), robot i is pushed along the footprint normal (from
j's body towards i's) with magnitude gain * (1/max(c, 1 mm) - 1/distance), N, and robot
j receives the opposite force: the barrier of the obstacles,
:func:`formation_control.laws.obstacles.barrier_magnitude`, between bodies. Lengths in m,
forces in N, ``gain`` in N m.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.laws.obstacles import barrier_magnitude

Array = NDArray[np.float64]
Index = NDArray[np.intp]


@njit(cache=True, error_model="numpy")
def contact_force(
    clearance: Array,
    normal: Array,
    i: Index,
    j: Index,
    gain: float,
    distance: float,
    n: int,
) -> Array:
    """Contact barrier summed per robot (default's contact rule), (n, 2) N.

    Mirrors ``numpy_ref.forces.contact_force``. clearance (K,) m body
    clearances of the pairs (i, j) (K,) int; normal (K, 2) unit vectors from j's body
    towards i's; gain N m; distance m; n robots. Robot i gets +mag * normal, robot j
    -mag * normal (mag: :func:`~formation_control.laws.obstacles.barrier_magnitude`);
    zero beyond ``distance``, with no pairs or with gain 0. As numpy's bincount, the +f
    of every pair on its i and the f of every pair on its j are summed separately (in
    pair order) and then subtracted.
    """
    out = np.zeros((n, 2))
    k = i.shape[0]
    if k == 0 or gain == 0.0:
        return out
    minus = np.zeros((n, 2))
    for p in range(k):
        mag = barrier_magnitude(clearance[p], gain, distance)
        fx = mag * normal[p, 0]
        fy = mag * normal[p, 1]
        out[i[p], 0] += fx
        out[i[p], 1] += fy
        minus[j[p], 0] += fx
        minus[j[p], 1] += fy
    for r in range(n):
        out[r, 0] -= minus[r, 0]
        out[r, 1] -= minus[r, 1]
    return out
