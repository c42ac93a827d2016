"""What the controller carries between ticks and what it reports of each tick.

:class:`ControllerMemory` is the explicit memory of a fleet controller (a run can be
recorded, replayed and tested); :class:`Diagnostics` holds one tick's force components
and flags. Both are plain arrays with robots on the leading axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from formation_control.rules.roadmap import Roadmap

Array = NDArray[np.float64]
Index = NDArray[np.intp]


@dataclass(frozen=True)
class ControllerMemory:
    """Everything the controller carries from one tick to the next (N robots).

    v, omega, left, right : (N,) previous commands (eqs. 5-6 integrate from them).
    rep_prev : (N, 2) previous repulsive force F^ip_t (eq. 10).
    history : (W, N, 2) measured positions over the deadlock window; ``filled`` counts
        valid rows, ``head`` is the next row to write.
    disturbance : (N, 2) active eq. 9 force; hold : (N,) its remaining time, s.
    side : (N,) int8 circulation side around the nearest obstacle (0 = none).
    stuck : (N,) bool deadlock flag of the previous tick (to count new events).
    relax_side, relax_offset : (N,) kept side and (N, 2) current shift of relaxed slots.
    est_xy, est_theta : the pose estimate (None while the estimator is off or unstarted).
    roadmap, roadmap_of : the detour roadmap and the obstacle set it was built for.
    assign : (N,) the slot each robot tracks (None: its own; :mod:`assign`).
    backoff : (N,) seconds each robot has left backing out of a knot (None: off).
    """

    v: Array
    omega: Array
    left: Array
    right: Array
    rep_prev: Array
    history: Array
    filled: int
    head: int
    disturbance: Array
    hold: Array
    side: NDArray[np.int8]
    stuck: NDArray[np.bool_]
    relax_side: NDArray[np.int8]
    relax_offset: Array
    est_xy: Array | None = None
    est_theta: Array | None = None
    roadmap: Roadmap | None = None
    roadmap_of: object = None
    assign: Index | None = None
    backoff: Array | None = None


@dataclass(frozen=True)
class Diagnostics:
    """Per-robot force components (N, 2) and flags (N,) of one step."""

    attraction: Array
    neighbour: Array
    obstacle: Array
    disturbance: Array
    feedback: Array
    total: Array
    deadlocked: NDArray[np.bool_]
    new_deadlocks: NDArray[np.bool_]
    feedback_active: NDArray[np.bool_]
    governed: NDArray[np.bool_]
    slot_index: Index | None = None
    """(N,) the slot each robot tracked this tick (None: its own)."""
