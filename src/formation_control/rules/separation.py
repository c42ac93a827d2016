"""The separation rule of the default controller, compiled: soft rows asking two robots
estimated closer than ``safety.separation_depth`` to move apart.

Lengths in m, speeds in m/s, rates in 1/s. The rows have the form of the safety filter's
(:mod:`.safety_rows`) and join the ORCA rows (:mod:`.orca`) as soft rows of
:func:`~formation_control.rules.safety_filter.filter_command`.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.rules.safety_rows import contact_row, lever_point

Array = NDArray[np.float64]
Index = NDArray[np.intp]


@njit(cache=True, error_model="numpy")
def separation_rows(
    xy: Array,
    heading: Array,
    pair_i: Index,
    pair_j: Index,
    pair_clear: Array,
    pair_normal: Array,
    pair_pa: Array,
    pair_pb: Array,
    lever: float,
    depth: float,
    rate: float,
    soft_who: Index,
    soft_a: Array,
    soft_b: Array,
) -> tuple[Index, Array, Array]:
    """Separation rows (default's separation rule), appended to the soft rows.

    Inside the reserve the safety rows only forbid approach (b = 0), so the estimate's
    error lets a robot creep into a neighbour; a pair of robots closer than ``depth``
    (m) asks each of its robots to move its contact point apart along the normal at
    rate (1/s) x (depth - clearance) m/s: the row a . (v, omega) <= -rate (depth - c)
    with a the contact row of :func:`contact_row`. They are soft rows, so a robot
    wedged between two bodies meets what it can and never breaks a safety row for them.

    xy, heading (N, 2) body centres (m) and unit headings; pair_i, pair_j (K,) robot
    pairs with clearances pair_clear (K,) m, unit normals pair_normal (K, 2) from j's
    body towards i's and nearest points pair_pa on i's and pair_pb on j's bodies (K, 2),
    m; lever m (axle centre behind the body centre). soft_who (S,), soft_a (S, 2),
    soft_b (S,) the soft rows so far. Returns them followed by the near pairs' rows for
    i, then for j (normal reversed), as (who, a, b m/s); the input arrays themselves
    when no pair is that close."""
    n_pairs = pair_i.shape[0]
    n_near = 0
    for k in range(n_pairs):
        if pair_clear[k] < depth:
            n_near += 1
    if n_near == 0:
        return soft_who, soft_a, soft_b
    m = soft_who.shape[0]
    total = m + 2 * n_near
    who = np.empty(total, np.intp)
    a = np.empty((total, 2))
    b = np.empty(total)
    who[:m] = soft_who
    a[:m] = soft_a
    b[:m] = soft_b
    row = m
    for side in range(2):
        for k in range(n_pairs):
            if not pair_clear[k] < depth:
                continue
            if side == 0:
                me, sign, p = pair_i[k], 1.0, pair_pa[k]
            else:
                me, sign, p = pair_j[k], -1.0, pair_pb[k]
            hx, hy = heading[me, 0], heading[me, 1]
            rx, ry = lever_point(p[0], p[1], xy[me, 0], xy[me, 1], hx, hy, lever)
            a[row, 0], a[row, 1] = contact_row(
                hx, hy, rx, ry, sign * pair_normal[k, 0], sign * pair_normal[k, 1]
            )
            who[row] = me
            b[row] = -rate * (depth - pair_clear[k])
            row += 1
    return who, a, b
