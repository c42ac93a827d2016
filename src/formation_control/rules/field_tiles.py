"""The detour field's tiles, compiled: the table that finds a stored tile, point lookups,
and the test that a segment meets no stored tile.

The clearance field of the detour roadmap (:mod:`formation_control.rules.roadmap`) is kept
in square tiles of T x T cells of ``cell`` m near the obstacles only: cell (r, c) lies in
tile (r // T, c // T), whose number :func:`tile_number` finds in an open-addressing table
(S, 3) int64 (:func:`tile_table`), 0 for a tile not stored (tile 0 of the tiles array is
all +inf). Lengths in m.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]
Index = NDArray[np.int64]

FAR_CELLS = 2.0**40
"""A point more cells than this from the grid's origin (or not finite) is off the grid."""

__all__ = [
    "FAR_CELLS",
    "lookup",
    "lookup_point",
    "no_stored_tile",
    "tile_number",
    "tile_numbers",
    "tile_table",
]


@njit(cache=True, inline="always")
def _home(tr: int, tc: int, mask: int) -> int:
    """The first slot (0..mask) a tile (tr, tc) is looked for in a table of mask + 1
    slots (a multiplicative hash; int64 products wrap)."""
    return (tr * 0x9E3779B1 + tc * 0x85EBCA77) & mask


@njit(cache=True)
def tile_table(rows: NDArray[np.int64], cols: NDArray[np.int64]) -> Index:
    """The stored tiles' table: an open-addressing hash table (S, 3) int64 of rows
    (tile row, tile column, tile number; number -1: an empty slot), where the tile
    (rows[k], cols[k]) (K distinct pairs, any sign) has number k + 1. S is the least
    power of two above 2 K, so at least half the slots stay empty and a search ends."""
    k_all = rows.shape[0]
    size = 1
    while size <= 2 * k_all:
        size *= 2
    table = np.full((size, 3), -1, dtype=np.int64)
    mask = size - 1
    for k in range(k_all):
        at = _home(rows[k], cols[k], mask)
        while table[at, 2] >= 0:
            at = (at + 1) & mask
        table[at, 0] = rows[k]
        table[at, 1] = cols[k]
        table[at, 2] = k + 1
    return table


@njit(cache=True, inline="always")
def tile_number(table: Index, tr: int, tc: int) -> int:
    """The number of tile (tr, tc) in ``table`` (:func:`tile_table`), 0 when it is not
    stored (tile 0 of the tiles is all +inf)."""
    mask = table.shape[0] - 1
    at = _home(tr, tc, mask)
    while table[at, 2] >= 0:
        if table[at, 0] == tr and table[at, 1] == tc:
            return table[at, 2]
        at = (at + 1) & mask
    return 0


@njit(cache=True)
def tile_numbers(table: Index, rows: NDArray[np.int64], cols: NDArray[np.int64]) -> Index:
    """:func:`tile_number` of the tiles (rows[k], cols[k]): (K,) int64."""
    out = np.empty(rows.shape[0], dtype=np.int64)
    for k in range(rows.shape[0]):
        out[k] = tile_number(table, rows[k], cols[k])
    return out


@njit(cache=True, error_model="numpy", inline="always")
def lookup_point(
    x: float, y: float, origin: Array, index: Index, tiles: Array, cell: float
) -> float:
    """Clearance (m) at (x, y): the value of the field's cell (side ``cell`` m, grid from
    ``origin`` (2,), tiles (K, T, T) m by the tile table ``index`` (S, 3)) that holds the
    point, +inf in a tile not stored (Roadmap.lookup)."""
    t = tiles.shape[1]
    fc = math.floor((x - origin[0]) / cell)
    fr = math.floor((y - origin[1]) / cell)
    if not (abs(fc) < FAR_CELLS and abs(fr) < FAR_CELLS):
        return np.inf
    c = int(fc)
    r = int(fr)
    tr = r // t
    tc = c // t
    return tiles[tile_number(index, tr, tc), r - tr * t, c - tc * t]


@njit(cache=True, error_model="numpy")
def lookup(pts: Array, origin: Array, index: Index, tiles: Array, cell: float) -> Array:
    """Roadmap.lookup over points (M, 2): clearances (M,) m (+inf in a tile not stored)."""
    m = pts.shape[0]
    out = np.empty(m)
    for r in range(m):
        out[r] = lookup_point(pts[r, 0], pts[r, 1], origin, index, tiles, cell)
    return out


@njit(cache=True, error_model="numpy", inline="always")
def no_stored_tile(
    ax: float,
    ay: float,
    bx: float,
    by: float,
    most: int,
    origin: Array,
    index: Index,
    t: int,
    cell: float,
) -> bool:
    """True when no stored tile (side ``t`` cells of ``cell`` m, table ``index``) meets
    the box round the segment (ax, ay) -> (bx, by) (m) grown by a cell, so every point of
    the segment reads +inf; False when one does, when the box spans more than ``most``
    tiles or when an end is not finite (the caller then samples)."""
    lo_c = math.floor((min(ax, bx) - origin[0]) / cell) - 1.0
    hi_c = math.floor((max(ax, bx) - origin[0]) / cell) + 1.0
    lo_r = math.floor((min(ay, by) - origin[1]) / cell) - 1.0
    hi_r = math.floor((max(ay, by) - origin[1]) / cell) + 1.0
    if not (abs(lo_c) < FAR_CELLS and abs(hi_c) < FAR_CELLS):
        return False
    if not (abs(lo_r) < FAR_CELLS and abs(hi_r) < FAR_CELLS):
        return False
    c0, c1, r0, r1 = int(lo_c) // t, int(hi_c) // t, int(lo_r) // t, int(hi_r) // t
    if (c1 - c0 + 1) * (r1 - r0 + 1) > most:
        return False
    for tr in range(r0, r1 + 1):
        for tc in range(c0, c1 + 1):
            if tile_number(index, tr, tc) != 0:
                return False
    return True
