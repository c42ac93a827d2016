"""Numpy reference of the detour rule (the compiled one is
formation_control.rules.detours): clearance lookups, free segments and the detour aim,
vectorised over robots, for the tests and the reference controller."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from formation_control.rules.roadmap import CELL, TOL, Roadmap

Array = NDArray[np.float64]


def lookup(rm: Roadmap, pts: Array) -> Array:
    """Clearance at points (..., 2), m: the nearest cell's value (+inf in a tile not
    stored). The tiles are found by a binary search over the table's stored keys (the
    compiled rule hashes them)."""
    t = rm.tiles.shape[1]
    with np.errstate(invalid="ignore"):
        ij = np.floor((pts - rm.origin) / CELL)
    finite = np.all(np.abs(ij) < 2.0**40, axis=-1)
    ij = np.where(finite[..., None], ij, 0).astype(np.int64)
    tile = ij // t
    stored = rm.index[rm.index[:, 2] > 0]
    span = np.int64(1) << 32
    keys = stored[:, 0] * span + stored[:, 1]
    order = np.argsort(keys)
    keys, numbers = keys[order], stored[order, 2]
    key = tile[..., 1] * span + tile[..., 0]
    at = np.clip(np.searchsorted(keys, key), 0, max(len(keys) - 1, 0))
    hit = (keys[at] == key) if len(keys) else np.zeros(key.shape, dtype=bool)
    number = np.where(hit & finite, numbers[at] if len(keys) else 0, 0)
    value = rm.tiles[number, ij[..., 1] - tile[..., 1] * t, ij[..., 0] - tile[..., 0] * t]
    return np.where(finite, value, np.inf)


def segment_free(rm: Roadmap, a: Array, b: Array, need: Array) -> NDArray[np.bool_]:
    """Whether segments a -> b ((..., 2) each) keep the clearance ``need`` (...) m."""
    length = np.linalg.norm(b - a, axis=-1)
    steps = max(2, int(np.ceil(np.max(length, initial=0.0) / (0.5 * CELL))) + 1)
    s = np.linspace(0.0, 1.0, steps)
    pts = a[..., None, :] + s[:, None] * (b - a)[..., None, :]
    return np.asarray(np.min(lookup(rm, pts), axis=-1) >= need - TOL)


def next_node(rm: Roadmap, a: int, c: int) -> int:
    """Of the shortest path a -> c, the farthest node reached from a on a straight line."""
    d, nodes = rm.dist, rm.nodes
    total = d[a, c]
    eps = 1e-9 * (1.0 + total)
    straight = np.linalg.norm(nodes - nodes[a], axis=1)
    ok = (np.abs(d[a] - straight) <= eps) & (np.abs(d[a] + d[:, c] - total) <= eps)
    ok[a] = False
    if not ok.any():
        return a
    reach = np.where(ok, d[a], -1.0)
    return int(np.argmax(reach))


def detour(
    rm: Roadmap, xy: Array, goal: Array, capture: float = 0.0
) -> tuple[Array, Array, NDArray[np.bool_]]:
    """Where each robot heads and how far it has to go.

    xy, goal : (N, 2) robot centres and their slots, m.
    Returns (aim (N, 2): the goal, or for a robot whose straight line is blocked the
    first node of its shortest free path (the next node, or the goal, once within
    ``capture`` m of it); length (N,) of the path, m; blocked (N,)).
    A robot with no free path keeps its straight line.
    """
    n = xy.shape[0]
    aim, length = goal.copy(), np.linalg.norm(goal - xy, axis=1)
    blocked = np.zeros(n, dtype=np.bool_)
    if len(rm.nodes) == 0 or n == 0:
        return aim, length, blocked
    c_x, c_g = lookup(rm, xy), lookup(rm, goal)
    need = np.minimum(rm.clearance, np.minimum(c_x, c_g))
    direct = segment_free(rm, xy, goal, need)
    idx = np.flatnonzero(~direct)
    if len(idx) == 0:
        return aim, length, blocked
    x, g = xy[idx], goal[idx]
    v = len(rm.nodes)
    nodes = np.broadcast_to(rm.nodes, (len(idx), v, 2))
    from_x = segment_free(
        rm,
        np.broadcast_to(x[:, None], nodes.shape),
        nodes,
        np.minimum(rm.clearance, c_x[idx])[:, None],
    )
    to_g = segment_free(
        rm,
        nodes,
        np.broadcast_to(g[:, None], nodes.shape),
        np.minimum(rm.clearance, c_g[idx])[:, None],
    )
    d_x = np.where(from_x, np.linalg.norm(nodes - x[:, None], axis=2), np.inf)  # (B, V)
    d_g = np.where(to_g, np.linalg.norm(nodes - g[:, None], axis=2), np.inf)
    total = d_x[:, :, None] + rm.dist[None] + d_g[:, None, :]  # (B, V, V)
    flat = np.argmin(total.reshape(len(idx), -1), axis=1)
    best = total.reshape(len(idx), -1)[np.arange(len(idx)), flat]
    found = np.isfinite(best)
    first, last = flat // v, flat % v
    for k in np.flatnonzero(found):
        r, a, c = idx[k], first[k], last[k]
        aim[r] = rm.nodes[a]
        if d_x[k, a] < capture:
            aim[r] = goal[r] if a == c else rm.nodes[next_node(rm, a, c)]
        length[r] = best[k]
        blocked[r] = True
    return aim, length, blocked
