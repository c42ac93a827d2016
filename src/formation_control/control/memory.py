"""What the controller carries between ticks and what it reports of each tick.

:class:`ControllerMemory` is the explicit memory of a fleet controller (a run can be
recorded, replayed and tested); :class:`Diagnostics` holds one tick's force components
and flags. Both are plain arrays with robots on the leading axis.
"""

from __future__ import annotations

from dataclasses import dataclass, field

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
    relax_side, relax_offset : (N,) kept side (+-1; +-2 while squeezing through an
        opening, :mod:`formation_control.rules.openings`) and (N, 2) current shift of
        relaxed slots.
    est_xy, est_theta : the pose estimate (None while the estimator is off or unstarted).
    roadmap, roadmap_of : the detour roadmap and the obstacle set it was built for.
    assign : (N,) the slot each robot tracks (None: its own; :mod:`assign`).
    backoff : (N,) seconds each robot has left backing out of a knot (None: off).
    escape : (N,) seconds each robot has left of its wall-pin escape (None: off).
    packed : the arrays of :mod:`formation_control.control.tick` that the fields above
        are rows of, as the tick wrote them (None: :func:`packed` builds them).
    window : the buffer ``history`` is a window of (see :func:`advance_history`; None:
        a buffer of its own).
    pairs : the neighbour list (buf, at) of
        :func:`formation_control.control.pairs.listed_pairs`, shared with the memories
        that follow and updated in place by their ticks (None: no list yet). A cache: it
        never changes the pairs a tick finds, only how fast it finds them.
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
    escape: Array | None = None
    packed: Packed | None = field(default=None, repr=False, compare=False)
    window: Window | None = field(default=None, repr=False, compare=False)
    pairs: PairList | None = field(default=None, repr=False, compare=False)


Packed = tuple[Array, Array, NDArray[np.int8], NDArray[np.bool_], Index]
"""The packed memory of :func:`formation_control.control.tick.control_tick`: (8, N)
floats, (>= 4, N, 2) floats, (2, N) int8, (>= 1, N) bool and (N,) slot indices."""


PairList = tuple[NDArray[np.intp], Array]
"""A neighbour list: buf (2, C + 1) and at (N + 1, 2) (see ``control.pairs.listed_pairs``)."""


Window = tuple[Array, NDArray[np.intp], int]
"""A history buffer (C, N, 2) with C >= W, the number of its rows written (a shared
(1,) counter) and the first row of this memory's window."""


def advance_history(memory: ControllerMemory, row: Array) -> tuple[Array, Window]:
    """The deadlock window one tick on: ``memory.history`` (W, N, 2) without its oldest
    row (row ``memory.head`` of the ring), with ``row`` (N, 2) appended, oldest first
    (so the next memory's ``head`` is 0); and the buffer it is a window of.

    No memory is ever changed: the new window is the next W rows of the same buffer when
    this memory's window ends where the buffer's written rows end (the usual case: each
    memory stepped once), so a tick writes one row; otherwise (the buffer is full, or
    this memory was stepped before) the window is copied into a new buffer of 2 W rows.
    That costs W rows once every W ticks, instead of a copy of the whole window a tick.
    """
    hist, w = memory.history, memory.history.shape[0]
    win = memory.window
    if win is not None and memory.head == 0:
        buf, used, start = win
        end = start + w
        if hist.base is buf and used[0] == end and end < buf.shape[0]:
            buf[end] = row
            used[0] = end + 1
            return buf[start + 1 : end + 1], (buf, used, start + 1)
    buf = np.empty((2 * w,) + hist.shape[1:])
    head = memory.head
    buf[: w - 1 - head] = hist[head + 1 :]  # the ring, oldest first, without its oldest row
    buf[w - 1 - head : w - 1] = hist[:head]
    buf[w - 1] = row
    return buf[:w], (buf, np.array([w], np.intp), 0)


def packed(memory: ControllerMemory) -> Packed:
    """The memory in the packed layout of :mod:`formation_control.control.tick`: the
    arrays the last tick wrote when the fields are still their rows, else new ones."""
    pk = memory.packed
    if pk is not None:
        f1, f2, i8, b, assign = pk
        rows = (memory.v, memory.omega, memory.left, memory.right, memory.hold)
        rows2 = (memory.rep_prev, memory.disturbance, memory.relax_offset)
        if (
            all(r.base is f1 for r in rows)
            and all(r.base is f2 for r in rows2)
            and memory.side.base is i8
            and memory.relax_side.base is i8
            and memory.stuck.base is b
            and (memory.backoff is None or memory.backoff.base is f1)
            and (memory.escape is None or memory.escape.base is f1)
            and (memory.est_xy is None or memory.est_xy.base is f2)
            and (memory.est_theta is None or memory.est_theta.base is f1)
            and (memory.assign is None or memory.assign is assign)
        ):
            return pk
    n = memory.v.shape[0]
    zeros = np.zeros(n)
    f1 = np.empty((8, n))
    cols1 = (memory.v, memory.omega, memory.left, memory.right, memory.hold)
    for row, col in enumerate(cols1):
        f1[row] = col
    f1[5] = zeros if memory.backoff is None else memory.backoff
    f1[6] = zeros if memory.est_theta is None else memory.est_theta
    f1[7] = zeros if memory.escape is None else memory.escape
    f2 = np.zeros((4, n, 2))
    f2[0], f2[1], f2[2] = memory.rep_prev, memory.disturbance, memory.relax_offset
    if memory.est_xy is not None:
        f2[3] = memory.est_xy
    i8 = np.empty((2, n), np.int8)
    i8[0], i8[1] = memory.side, memory.relax_side
    b = np.empty((1, n), np.bool_)
    b[0] = memory.stuck
    assign = np.arange(n) if memory.assign is None else memory.assign
    return f1, f2, i8, b, np.ascontiguousarray(assign, dtype=np.intp)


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
