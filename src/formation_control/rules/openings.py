"""Openings, compiled: squeeze through an opening narrower than the formation, or detour
round the obstacles' ends (``controller.detours.openings``).

A formation wider than a door meets the wall with its outer slots behind the wall. Slot
relaxation (:mod:`formation_control.rules.relaxation`) moves a slot that lies inside an
obstacle sideways, to the side of the obstacle's centroid it leans to, and the detour
(:mod:`formation_control.rules.detours`) sends a robot whose straight line to its slot is
blocked along the shortest free path. Beside a short wall both send an outer robot round
the wall's end while the rest file through the door. The choice:

``detour``
    those rules unchanged: relaxation keeps the centroid side, the detour takes the
    shortest free path (round a wall end when that is shorter).
``squeeze``
    file through the opening, then re-form: a slot that has to move aside moves towards
    its leader's line (the formation's centre line, which the leader drives through the
    opening; :func:`toward_sides`), so the relaxed slots queue in file (relaxation's
    spacing), and the slot stays moved aside while its robot is still blocked (its
    straight line to the slot crosses an obstacle): the robot passes the opening before
    its slot returns to its place at the relaxation's rate.
``auto`` (the default)
    squeeze when the detour is more than :data:`RATIO` (2) times as long as the way
    through the opening, robot by robot, when its slot first has to move aside and the
    centroid side is not the side towards the leader's line: D is the robot's shortest
    free path (:func:`route`) to its slot relaxed on the centroid side (round the
    obstacle's far end), O to its slot relaxed towards the leader's line (towards the
    opening). The choice is kept while the slot stays aside. A slot whose centroid side
    already faces the leader's line keeps today's rule (no hold). Beside a short wall
    whose ends lie near the outer slots going round is about as short as filing in, and
    the detour is kept; a long wall, a corridor beside the path or an obstacle that
    reaches far out is passed in file.

A slot on its leader's line (|o_y| <= :data:`LINE_EPS`) has no side towards it and keeps
today's rule. Path lengths come from the roadmap (:func:`route`): the straight line when
it is free, else the detour's path, +inf when neither exists. The kept sides
(memory ``relax_side``) are +-1 (relaxation's) or +-2 (squeezing: the same side, and
the slot is held aside while its robot is blocked).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.rules.detours import detour, line_need, segment_free
from formation_control.rules.field_tiles import lookup
from formation_control.rules.relaxation import approach_offset, relax_slots

Array = NDArray[np.float64]
Bool = NDArray[np.bool_]
Index = NDArray[np.int64]
Int8 = NDArray[np.int8]

__all__ = [
    "AUTO",
    "CODES",
    "DETOUR",
    "LINE_EPS",
    "RATIO",
    "SQUEEZE",
    "blocked_lines",
    "relax_openings",
    "relax_sides",
    "squeeze_rest",
    "route",
    "squeeze_chosen",
    "toward_sides",
]

AUTO = 0
SQUEEZE = 1
DETOUR = 2
CODES = {"auto": AUTO, "squeeze": SQUEEZE, "detour": DETOUR}
"""``detours.openings`` -> the code the compiled step reads."""

RATIO = 2.0
"""``auto`` squeezes when the detour is more than this many times the opening's path."""

LINE_EPS = 1e-9
"""m: a slot whose lateral offset is this small lies on the leader's line."""


@njit(cache=True, error_model="numpy", inline="always")
def squeeze_chosen(mode: int, detour_m: float, opening_m: float, ratio: float) -> bool:
    """Whether a robot squeezes: ``mode`` SQUEEZE (1) when the way through the opening
    exists (``opening_m`` (m) finite), AUTO (0) when it exists and the detour
    ``detour_m`` (m, +inf: none) is more than ``ratio`` times as long, DETOUR (2) never."""
    if not math.isfinite(opening_m):
        return False
    if mode == SQUEEZE:
        return True
    return mode == AUTO and detour_m > ratio * opening_m


@njit(cache=True, error_model="numpy")
def toward_sides(offsets: Array) -> Int8:
    """The side (N,) int8 towards the leader's line of each slot at offsets (N, 2) m
    (leader frame: forward, left): -1 for a slot on the left (o_y > LINE_EPS), +1 on the
    right, 0 on the line. The sign is relaxation's: a slot moves along side * lat."""
    n = offsets.shape[0]
    out = np.zeros(n, dtype=np.int8)
    for r in range(n):
        if offsets[r, 1] > LINE_EPS:
            out[r] = -1
        elif offsets[r, 1] < -LINE_EPS:
            out[r] = 1
    return out


@njit(cache=True, error_model="numpy")
def route(
    a: Array,
    b: Array,
    origin: Array,
    index: Index,
    tiles: Array,
    nodes: Array,
    dist: Array,
    clearance: float,
    cell: float,
    tol: float,
    capture: float,
) -> tuple[Array, Array]:
    """Where a robot at a heads to reach b and how far it is, for M pairs a, b (M, 2) m:
    the detour's aim and length (:func:`~formation_control.rules.detours.detour`) where
    the straight line is blocked and a free path exists, b and |b - a| where the straight
    line is free (the batch's segment test, the detour's need), and length +inf where
    neither. Returns aim (M, 2) m and length (M,) m."""
    aim, length, blocked = detour(
        a, b, origin, index, tiles, nodes, dist, clearance, cell, tol, capture
    )
    shut = blocked_lines(a, b, origin, index, tiles, clearance, cell, tol)
    for r in range(a.shape[0]):
        if shut[r] and not blocked[r]:
            length[r] = np.inf
    return aim, length


@njit(cache=True, error_model="numpy")
def blocked_lines(
    a: Array,
    b: Array,
    origin: Array,
    index: Index,
    tiles: Array,
    clearance: float,
    cell: float,
    tol: float,
) -> Bool:
    """Whether each straight line a -> b ((M, 2) each, m) is blocked: the roadmap's
    field falls below the detour's need (:func:`~formation_control.rules.detours.line_need`,
    to within ``tol``) somewhere on it, as the detour's test of a robot's line to its
    slot. Returns (M,) bool."""
    m = a.shape[0]
    c_a = lookup(a, origin, index, tiles, cell)
    c_b = lookup(b, origin, index, tiles, cell)
    need = np.empty(m)
    for r in range(m):
        need[r] = line_need(clearance, c_a[r], c_b[r])
    return ~segment_free(a, b, need, origin, index, tiles, cell, tol)


@njit(cache=True, error_model="numpy")
def _rows(x: Array, pick: NDArray[np.intp]) -> Array:
    """Rows ``pick`` of x (N, 2), a new (M, 2) array."""
    out = np.empty((pick.shape[0], 2))
    for b in range(pick.shape[0]):
        out[b, 0] = x[pick[b], 0]
        out[b, 1] = x[pick[b], 1]
    return out


@njit(cache=True, error_model="numpy")
def relax_sides(
    mode: int,
    side_prev: Int8,
    toward: Int8,
    xy: Array,
    slot_xy: Array,
    slot_vel: Array,
    heading: Array,
    verts: Array,
    radius: Array,
    centroid: Array,
    inflate: float,
    lookahead: float,
    spacing: float,
    origin: Array,
    index: Index,
    tiles: Array,
    nodes: Array,
    dist: Array,
    clearance: float,
    cell: float,
    tol: float,
    ratio: float,
    rest_slack: float,
) -> Int8:
    """The sides (N,) int8 slot relaxation starts from (its ``side`` argument): the kept
    sides ``side_prev``, and where none is kept (0) the side ``toward`` (N,) the leader's
    line (:func:`toward_sides`) for robots that squeeze.

    DETOUR: side_prev unchanged (relaxation's centroid rule). SQUEEZE: every unset side
    is toward. AUTO: the slots (N, 2) relaxed from side_prev (centroid side) and from the
    toward sides (:func:`~formation_control.rules.relaxation.relax_slots`, arguments as
    there); robot r squeezes where its new slot took different sides in the two, with D
    and O the :func:`route` lengths from xy[r] (m) to the two relaxed slots and
    :func:`squeeze_chosen` (``ratio``). The roadmap as in
    :mod:`formation_control.rules.detours`.
    """
    n = side_prev.shape[0]
    out = side_prev.copy()
    if mode == DETOUR:
        return out
    want = side_prev.copy()
    for r in range(n):
        if want[r] == 0:
            want[r] = toward[r]
    if mode == SQUEEZE:
        return want
    q_out, s_out = relax_slots(
        slot_xy, slot_vel, heading, verts, radius, centroid, inflate, lookahead, side_prev,
        spacing, rest_slack,
    )  # fmt: skip
    q_in, s_in = relax_slots(
        slot_xy, slot_vel, heading, verts, radius, centroid, inflate, lookahead, want, spacing,
        rest_slack,
    )  # fmt: skip
    pick = np.empty(n, dtype=np.intp)
    m = 0
    for r in range(n):
        if side_prev[r] == 0 and s_out[r] != 0 and s_in[r] != 0 and s_out[r] != s_in[r]:
            pick[m] = r
            m += 1
    if m == 0:
        return out
    pick = pick[:m]
    x = _rows(xy, pick)
    _, d_len = route(
        x, _rows(q_out, pick), origin, index, tiles, nodes, dist, clearance, cell, tol, 0.0
    )
    _, o_len = route(
        x, _rows(q_in, pick), origin, index, tiles, nodes, dist, clearance, cell, tol, 0.0
    )
    for b in range(m):
        if squeeze_chosen(AUTO, d_len[b], o_len[b], ratio):
            out[pick[b]] = toward[pick[b]]
    return out


@njit(cache=True, error_model="numpy")
def relax_openings(
    mode: int,
    xy: Array,
    slot_xy: Array,
    slot_vel: Array,
    heading: Array,
    verts: Array,
    radius: Array,
    centroid: Array,
    inflate: float,
    lookahead: float,
    side: Int8,
    spacing: float,
    offset: Array,
    rate: float,
    dt: float,
    toward: Int8,
    origin: Array,
    index: Index,
    tiles: Array,
    nodes: Array,
    dist: Array,
    clearance: float,
    cell: float,
    tol: float,
    ratio: float,
    rest_slack: float,
) -> tuple[Array, Array, Int8, Array]:
    """Slot relaxation with the openings' choice (modes AUTO and SQUEEZE; DETOUR is
    :func:`~formation_control.rules.relaxation.relax` itself), composed as ``relax``:
    relaxed slots from the starting sides of :func:`relax_sides`, approached by the
    offset at ``rate``.

    Arguments as ``relaxation.relax`` (side (N,) int8 the kept sides, +-2: squeezing),
    plus xy (N, 2) m the robots, toward (N,) int8 (:func:`toward_sides`), the roadmap
    (clearance, cell, tol as in :mod:`formation_control.rules.detours`) and ``ratio``.
    A slot whose side was chosen towards the leader's line by the openings' rule (this
    tick or kept as +-2) is squeezing; a squeezing slot no longer inside an obstacle
    keeps its offset (the offset's target is its last value) and its side while its
    robot's straight line to the slot is blocked (:func:`blocked_lines`). Returns slot
    xy + offset (N, 2), slot vel + offset rate (N, 2), the new sides (N,) int8 and
    offsets (N, 2).
    """
    n = side.shape[0]
    kept = np.sign(side).astype(np.int8)
    start = relax_sides(
        mode, kept, toward, xy, slot_xy, slot_vel, heading, verts, radius, centroid,
        inflate, lookahead, spacing, origin, index, tiles, nodes, dist, clearance, cell,
        tol, ratio, rest_slack,
    )  # fmt: skip
    relaxed, new_side = relax_slots(
        slot_xy, slot_vel, heading, verts, radius, centroid, inflate, lookahead, start, spacing,
        rest_slack,
    )  # fmt: skip
    want = relaxed - slot_xy
    shut = blocked_lines(xy, slot_xy, origin, index, tiles, clearance, cell, tol)
    for r in range(n):
        squeezing = abs(side[r]) == 2 or (kept[r] == 0 and start[r] != 0)
        if not squeezing:
            continue
        if new_side[r] != 0:
            new_side[r] = 2 * new_side[r]
        elif abs(side[r]) == 2 and shut[r]:
            new_side[r] = side[r]
            want[r, 0] = offset[r, 0]
            want[r, 1] = offset[r, 1]
    new, vel = approach_offset(offset, want, rate, dt)
    return slot_xy + new, slot_vel + vel, new_side, new


@njit(cache=True, error_model="numpy")
def squeeze_rest(
    rest_target: Array, rest_relaxed: Array, i: NDArray[np.intp], j: NDArray[np.intp], side: Int8
) -> Array:
    """Eq. 2's rest length (K,) m of each neighbour pair (i, j) (K,): where either robot
    is squeezing (|side| == 2, side (N,) int8 the new relaxation sides), the rest length
    from the relaxed slots ``rest_relaxed`` (K,) m (the file the slots queue in), else
    the one from the detour targets ``rest_target`` (K,) m. A robot filing through an
    opening is then not pushed away from the robot ahead of it by its formation's
    abreast spacing."""
    out = rest_target.copy()
    for k in range(i.shape[0]):
        if abs(side[i[k]]) == 2 or abs(side[j[k]]) == 2:
            out[k] = rest_relaxed[k]
    return out
