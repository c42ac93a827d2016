"""Detours, compiled: the per-tick query of the roadmap round the obstacles.

The rule is described in :mod:`formation_control.rules.roadmap` (its numpy reference,
for the tests, is ``tests/numpy_ref/detour.py``). The roadmap itself (clearance field,
nodes, node-to-node shortest paths) is built once per obstacle set by
``roadmap.build_roadmap`` and arrives here as arrays: origin (2,) m, the field's tile
table (S, 3) int64 and tiles (K, T, T) m (``roadmap.Roadmap``, read through
:mod:`.field_tiles`), nodes (V, 2) m, dist (V, V) m (inf: no path), the required
clearance m, and the constants CELL and TOL (m) of :mod:`.roadmap`. A segment whose box
meets no stored tile reads +inf throughout and is clear without a sample
(:func:`~formation_control.rules.field_tiles.no_stored_tile`).

``segment_free`` samples every segment of a batch at the same fractions, as many as the
batch's longest segment needs (numpy samples the whole batch at once); the detour rule
samples its batches the same way (the lines to the goals; the blocked robots' lines to
and from the nodes). Sampling each line as its own length needs instead lets a line
graze a door post between samples (the door family fell from 95 to 88 %).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.laws.attraction import unit
from formation_control.rules.field_tiles import (
    lookup,
    lookup_point,
    no_stored_tile,
)

Array = NDArray[np.float64]
Bool = NDArray[np.bool_]
Index = NDArray[np.int64]


__all__ = [
    "detour",
    "best_path",
    "detour_targets",
    "line_need",
    "next_node",
    "sample_count",
    "segment_clear",
    "segment_free",
]


@njit(cache=True, error_model="numpy", inline="always")
def sample_count(longest: float, cell: float) -> int:
    """Samples per segment for a batch whose longest segment is ``longest`` m (>= 0):
    one every half cell, ends included, at least 2 (Roadmap.segment_free)."""
    return max(2, int(math.ceil(longest / (0.5 * cell))) + 1)


@njit(cache=True, error_model="numpy", inline="always")
def line_need(clearance: float, c_a: float, c_b: float) -> float:
    """Clearance (m) a straight line between two points must keep: the roadmap's
    ``clearance``, or less where an end point (clearances c_a, c_b m) starts closer."""
    return min(clearance, min(c_a, c_b))


@njit(cache=True, error_model="numpy", inline="always")
def segment_clear(
    ax: float,
    ay: float,
    bx: float,
    by: float,
    steps: int,
    threshold: float,
    origin: Array,
    index: Index,
    tiles: Array,
    cell: float,
) -> bool:
    """Whether the field stays >= ``threshold`` (m) at ``steps`` points (>= 2) evenly
    spaced from (ax, ay) to (bx, by), ends included, at the fractions of
    np.linspace(0, 1, steps) (q / (steps - 1), the last exactly 1). A segment whose box
    meets no stored tile (:func:`no_stored_tile`, tried when it spans fewer tiles than
    ``steps``) reads +inf throughout: clear for any threshold that is not NaN, with no
    sample taken."""
    if threshold <= np.inf and no_stored_tile(
        ax, ay, bx, by, steps // 2, origin, index, tiles.shape[1], cell
    ):
        return True
    ex = bx - ax
    ey = by - ay
    step = 1.0 / (steps - 1)
    for q in range(steps):
        s = 1.0 if q == steps - 1 else q * step + 0.0
        if not lookup_point(ax + s * ex, ay + s * ey, origin, index, tiles, cell) >= threshold:
            return False
    return True


@njit(cache=True, error_model="numpy")
def segment_free(
    a: Array,
    b: Array,
    need: Array,
    origin: Array,
    index: Index,
    tiles: Array,
    cell: float,
    tol: float,
) -> Bool:
    """Roadmap.segment_free over a batch: whether each segment a -> b ((M, 2) each, m)
    keeps the clearance ``need`` (M,) m to within ``tol`` m, sampled at the count the
    batch's longest segment needs (:func:`sample_count`). Returns (M,) bool."""
    m = a.shape[0]
    longest = 0.0
    for r in range(m):
        dx = b[r, 0] - a[r, 0]
        dy = b[r, 1] - a[r, 1]
        longest = max(longest, math.sqrt(dx * dx + dy * dy))
    steps = sample_count(longest, cell)
    out = np.empty(m, dtype=np.bool_)
    for r in range(m):
        out[r] = segment_clear(
            a[r, 0], a[r, 1], b[r, 0], b[r, 1], steps, need[r] - tol, origin, index, tiles, cell
        )
    return out


@njit(cache=True, error_model="numpy")
def best_path(
    d_x: Array,
    d_g: Array,
    dist: Array,
    free_x: NDArray[np.int8],
    free_g: NDArray[np.int8],
) -> tuple[int, int, float]:
    """The node pair (a, c) of smallest d_x[a] + dist[a, c] + d_g[c] (first minimum in
    row-major order) over the pairs whose segments x -> a and c -> goal are free, as
    ``free_x`` / ``free_g`` (V,) record it: 1 free, 0 blocked, -1 not yet checked.

    d_x, d_g (V,) m the straight distances robot -> node and node -> goal, dist (V, V) m.
    An unchecked segment counts as free, so the sum is a lower bound of the pair's true
    length; the caller checks the segments of the pair returned and calls again until
    both are known free (the minimum is then exact: a check only ever turns a sum into
    +inf, and a pair before it in row-major order has a larger bound). Returns
    (a, c, length); length +inf: no free path."""
    v = d_x.shape[0]
    best = np.inf
    first = 0
    last = 0
    for a in range(v):
        if free_x[a] == 0:
            continue
        for c in range(v):
            if free_g[c] == 0:
                continue
            tot = d_x[a] + dist[a, c] + d_g[c]
            if tot < best:
                best = tot
                first = a
                last = c
    return first, last, best


@njit(cache=True, error_model="numpy")
def detour(
    xy: Array,
    goal: Array,
    origin: Array,
    index: Index,
    tiles: Array,
    nodes: Array,
    dist: Array,
    clearance: float,
    cell: float,
    tol: float,
    capture: float,
) -> tuple[Array, Array, Bool]:
    """Where each robot heads and how far it has to go (the detour rule).

    xy, goal (N, 2) robot centres and their slots, m; the roadmap as in the module
    docstring. A robot whose straight line to its goal is not free (clearance
    min(clearance, c(x), c(goal)); the lines sampled as :func:`segment_free` samples a
    batch) takes the node pair (a, b) with
    the smallest |x - a| + dist(a, b) + |b - goal| (first minimum in row-major order)
    over the free segments x -> a and b -> goal, and heads for a. Only the segments of
    the pairs that could still be the shortest are checked (:func:`best_path`). Returns
    aim (N, 2) (the goal, or node a), length (N,) m (|goal - x|, or that path's length)
    and blocked (N,) bool; a robot with no free path keeps its straight line; no node:
    nobody is blocked. A robot within ``capture`` m of node a heads instead for the next
    node of its path (:func:`next_node`), or for its goal when a is the path's last node.
    """
    n = xy.shape[0]
    v = nodes.shape[0]
    aim = goal.copy()
    length = np.empty(n)
    for r in range(n):
        dx = goal[r, 0] - xy[r, 0]
        dy = goal[r, 1] - xy[r, 1]
        length[r] = math.sqrt(dx * dx + dy * dy)
    blocked = np.zeros(n, dtype=np.bool_)
    if v == 0 or n == 0:
        return aim, length, blocked
    # every segment of a batch is sampled at the count its longest needs (the numpy
    # reference samples the batch at once): the lines to the goals, then the lines of
    # the blocked robots to and from every node
    c_x = lookup(xy, origin, index, tiles, cell)
    c_g = lookup(goal, origin, index, tiles, cell)
    steps = sample_count(np.max(length), cell)
    idx = np.empty(n, dtype=np.intp)
    nb = 0
    for r in range(n):
        need = line_need(clearance, c_x[r], c_g[r])
        if not segment_clear(xy[r, 0], xy[r, 1], goal[r, 0], goal[r, 1], steps, need - tol,
                             origin, index, tiles, cell):  # fmt: skip
            idx[nb] = r
            nb += 1
    if nb == 0:
        return aim, length, blocked
    far_x = 0.0
    far_g = 0.0
    for b in range(nb):
        r = idx[b]
        for a in range(v):
            far_x = max(
                far_x, math.sqrt((nodes[a, 0] - xy[r, 0]) ** 2 + (nodes[a, 1] - xy[r, 1]) ** 2)
            )
            far_g = max(
                far_g, math.sqrt((goal[r, 0] - nodes[a, 0]) ** 2 + (goal[r, 1] - nodes[a, 1]) ** 2)
            )
    steps_x = sample_count(far_x, cell)
    steps_g = sample_count(far_g, cell)
    d_x = np.empty(v)
    d_g = np.empty(v)
    free_x = np.empty(v, np.int8)
    free_g = np.empty(v, np.int8)
    for b in range(nb):
        r = idx[b]
        xr, yr, gxr, gyr = xy[r, 0], xy[r, 1], goal[r, 0], goal[r, 1]
        need_x = min(clearance, c_x[r]) - tol
        need_g = min(clearance, c_g[r]) - tol
        for a in range(v):
            d_x[a] = math.sqrt((nodes[a, 0] - xr) ** 2 + (nodes[a, 1] - yr) ** 2)
            d_g[a] = math.sqrt((gxr - nodes[a, 0]) ** 2 + (gyr - nodes[a, 1]) ** 2)
        free_x[:] = -1
        free_g[:] = -1
        while True:
            first, last, best = best_path(d_x, d_g, dist, free_x, free_g)
            if not np.isfinite(best):
                break
            if free_x[first] < 0:
                ok = segment_clear(xr, yr, nodes[first, 0], nodes[first, 1], steps_x, need_x,
                                   origin, index, tiles, cell)  # fmt: skip
                free_x[first] = 1 if ok else 0
            if free_g[last] < 0:
                ok = segment_clear(nodes[last, 0], nodes[last, 1], gxr, gyr, steps_g, need_g,
                                   origin, index, tiles, cell)  # fmt: skip
                free_g[last] = 1 if ok else 0
            if free_x[first] == 1 and free_g[last] == 1:
                break
        if np.isfinite(best):
            aim[r, 0] = nodes[first, 0]
            aim[r, 1] = nodes[first, 1]
            if d_x[first] < capture:
                if first == last:
                    aim[r, 0] = gxr
                    aim[r, 1] = gyr
                else:
                    h = next_node(nodes, dist, first, last)
                    aim[r, 0] = nodes[h, 0]
                    aim[r, 1] = nodes[h, 1]
            length[r] = best
            blocked[r] = True
    return aim, length, blocked


@njit(cache=True, error_model="numpy")
def next_node(nodes: Array, dist: Array, a: int, c: int) -> int:
    """The detour's next node (node capture): of the shortest path a -> c between path
    nodes (V, 2) m with shortest distances dist (V, V) m, the farthest node h reached from
    a along a straight line: dist(a, h) = |a - h| and dist(a, h) + dist(h, c) =
    dist(a, c), both to 1e-9 relative. Returns h (c itself when the path is straight;
    a when no other node qualifies)."""
    best = a
    reach = -1.0
    total = dist[a, c]
    for h in range(nodes.shape[0]):
        if h == a:
            continue
        dx = nodes[h, 0] - nodes[a, 0]
        dy = nodes[h, 1] - nodes[a, 1]
        straight = math.sqrt(dx * dx + dy * dy)
        d_ah = dist[a, h]
        eps = 1e-9 * (1.0 + total)
        if abs(d_ah - straight) <= eps and abs(d_ah + dist[h, c] - total) <= eps:
            if d_ah > reach:
                reach = d_ah
                best = h
    return best


@njit(cache=True, error_model="numpy")
def detour_targets(
    xy: Array,
    slot_xy: Array,
    slot_vel: Array,
    slot_acc: Array,
    origin: Array,
    index: Index,
    tiles: Array,
    nodes: Array,
    dist: Array,
    clearance: float,
    cell: float,
    tol: float,
    capture: float,
    enabled: bool,
) -> tuple[Array, Array, Array]:
    """The slots of blocked robots replaced by their detour targets, as
    FleetController._detour: a blocked robot (:func:`detour`) aims at the point at its
    path's length along the way to the path's first node (the way: unit(aim - x), else
    unit(slot - x), else zero; laws.attraction.unit), with velocity and acceleration
    zero.

    xy (N, 2) robot centres; slot_xy, slot_vel, slot_acc (N, 2) the slots; the roadmap as
    in the module docstring; ``enabled``: navigate on and some obstacle. Returns new
    target xy, vel, acc (N, 2) (copies of the slots' where nothing is blocked).
    """
    target = slot_xy.copy()
    vel = slot_vel.copy()
    acc = slot_acc.copy()
    if not enabled:
        return target, vel, acc
    aim, length, blocked = detour(
        xy, slot_xy, origin, index, tiles, nodes, dist, clearance, cell, tol, capture
    )
    for r in range(xy.shape[0]):
        if not blocked[r]:
            continue
        gx, gy, _ = unit(slot_xy[r, 0] - xy[r, 0], slot_xy[r, 1] - xy[r, 1], 0.0, 0.0)
        wx, wy, _ = unit(aim[r, 0] - xy[r, 0], aim[r, 1] - xy[r, 1], gx, gy)
        target[r, 0] = xy[r, 0] + wx * length[r]
        target[r, 1] = xy[r, 1] + wy * length[r]
        vel[r, 0] = slot_vel[r, 0] * 0.0
        vel[r, 1] = slot_vel[r, 1] * 0.0
        acc[r, 0] = slot_acc[r, 0] * 0.0
        acc[r, 1] = slot_acc[r, 1] * 0.0
    return target, vel, acc
