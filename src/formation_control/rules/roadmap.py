"""Detours round obstacles: where the straight line to a slot is blocked, go round.

A potential field pulls a robot straight at its slot; behind a wall or inside a U that
line is blocked and every local rule (repulsion, vortex, random force) ends in a minimum.
The default controller then aims each blocked robot along the shortest free path:

1. a clearance field: the distance from every cell centre of a grid (``CELL`` m) over the
   obstacles and a margin (:func:`grid_box`), to the nearest obstacle surface (exact, per
   cell), measured only near the obstacles and stored in tiles of ``TILE`` x ``TILE``
   cells found through a hash table (:func:`clearance_field`), so its memory follows the
   obstacles' surroundings and not the box that holds them all;
2. path nodes round every obstacle, ``node_clearance`` m out from its surface, at each
   corner along both edge normals and their bisector (8 round a disc), dropped where they
   fall inside another obstacle's reach; a straight segment is free where the field stays
   at or above the robot's ``clearance`` (or its end points' own, when they start closer);
3. the shortest paths between all nodes over the free segments (Dijkstra, scipy);
4. per tick (compiled, :func:`formation_control.rules.detours.detour`): a robot whose
   straight line to its slot is not free takes the free node pair (a, b) minimising
   |x - a| + path(a, b) + |b - slot| and heads for node a (for the next node of the path
   once within ``detours.capture`` of a); the distance to go is the whole path's length.

The grid, nodes and node paths are built once per obstacle set (rebuilt when the
obstacles object changes); in a tile not stored every point is free.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from formation_control import geometry
from formation_control.rules import contacts, detours, field_tiles

Array = NDArray[np.float64]

CELL = 0.04
"""Grid cell side of the clearance field, m."""

TILE = 16
"""Side of a tile of the clearance field, in cells: only tiles near an obstacle are
stored."""

MARGIN = 3.0
"""The grid reaches this far (m) beyond the robots, slots and obstacles."""

TOL = 0.02
"""A segment is free when its clearance is within this (m) of the required one (the
field is sampled at cell centres)."""


@dataclass(frozen=True)
class Roadmap:
    """A clearance field and the shortest paths between the path nodes."""

    origin: Array  # (2,) lower-left corner of the grid, m
    index: NDArray[np.int64]  # (S, 3) tile table (field_tiles.tile_table): tile row, column, number
    tiles: Array  # (K, TILE, TILE) clearance of each cell centre to the nearest obstacle, m
    nodes: Array  # (V, 2) path nodes, m
    dist: Array  # (V, V) shortest free path between nodes, m (inf: none)
    clearance: float  # required clearance of a robot's centre, m

    @classmethod
    def from_dense(
        cls, origin: Array, field: Array, nodes: Array, dist: Array, clearance: float
    ) -> Roadmap:
        """A roadmap from a dense (H, W) clearance field (m), cut into tiles."""
        index, tiles = tile_field(field)
        return cls(np.asarray(origin, dtype=np.float64), index, tiles, nodes, dist, clearance)

    def dense(self, shape: tuple[int, int] | None = None) -> Array:
        """The clearance field from the grid's origin over ``shape`` (Ht, Wt) tiles
        (:func:`tile_shape`; None: up to the last stored tile) as one (Ht * TILE,
        Wt * TILE) array, m (+inf unmeasured); for the tests."""
        stored = self.index[self.index[:, 2] > 0]
        if shape is None:
            shape = (int(stored[:, 0].max(initial=0)) + 1, int(stored[:, 1].max(initial=0)) + 1)
        ht, wt = shape
        stored = stored[(stored[:, 0] < ht) & (stored[:, 1] < wt)]
        t = self.tiles.shape[1]
        number = np.zeros((ht, wt), dtype=np.int64)
        number[stored[:, 0], stored[:, 1]] = stored[:, 2]
        return np.asarray(self.tiles[number].transpose(0, 2, 1, 3).reshape(ht * t, wt * t))


def grid_box(obstacles: geometry.Shapes) -> tuple[Array, Array]:
    """Lower-left and upper-right corners (2,) m of the roadmap's grid over the obstacles:
    their bounding box grown by :data:`MARGIN` (farther out every point is free)."""
    b = obstacles.bounds()
    return b[:, :2].min(axis=0) - MARGIN, b[:, 2:].max(axis=0) + MARGIN


def grid_shape(lo: Array, hi: Array) -> tuple[int, int]:
    """(H, W) cells of side :data:`CELL` covering [lo, hi] (m), at least one each way."""
    w = max(1, int(np.ceil((hi[0] - lo[0]) / CELL)))
    h = max(1, int(np.ceil((hi[1] - lo[1]) / CELL)))
    return h, w


def windows(obstacles: geometry.Shapes, lo: Array, hi: Array, reach: float) -> NDArray[np.intp]:
    """(K, 4) rows ``r0, r1, c0, c1``: the cells of the grid over [lo, hi] whose centres
    lie within ``reach`` m of obstacle k's bounding box (r0 = r1 or c0 = c1: none). A
    cell outside every window is farther than ``reach`` from every obstacle."""
    h, w = grid_shape(lo, hi)
    b = obstacles.bounds()
    with np.errstate(invalid="ignore", over="ignore"):
        c0 = np.ceil((b[:, 0] - reach - lo[0]) / CELL - 0.5)
        c1 = np.floor((b[:, 2] + reach - lo[0]) / CELL - 0.5) + 1
        r0 = np.ceil((b[:, 1] - reach - lo[1]) / CELL - 0.5)
        r1 = np.floor((b[:, 3] + reach - lo[1]) / CELL - 0.5) + 1
    out = np.stack([r0, r1, c0, c1], axis=1)
    out = np.nan_to_num(out, nan=0.0, posinf=float(max(h, w)), neginf=0.0)
    out[:, :2] = np.clip(out[:, :2], 0, h)
    out[:, 2:] = np.clip(out[:, 2:], 0, w)
    out[:, 1] = np.maximum(out[:, 1], out[:, 0])
    out[:, 3] = np.maximum(out[:, 3], out[:, 2])
    return out.astype(np.intp)


def tile_shape(lo: Array, hi: Array) -> tuple[int, int]:
    """(Ht, Wt) tiles of :data:`TILE` x :data:`TILE` cells covering the grid over [lo, hi]."""
    h, w = grid_shape(lo, hi)
    return -(-h // TILE), -(-w // TILE)


def tile_field(field: Array) -> tuple[NDArray[np.int64], Array]:
    """A dense (H, W) field (m) cut into tiles: the tile table (S, 3) of the blocks that
    hold a finite value, numbered in row-major order from 1 (a block not stored reads
    as the shared all-+inf tile 0), and the tiles (K, TILE, TILE), m, padded with +inf."""
    h, w = field.shape
    ht, wt = -(-h // TILE), -(-w // TILE)
    pad = np.full((ht * TILE, wt * TILE), np.inf)
    pad[:h, :w] = field
    blocks = pad.reshape(ht, TILE, wt, TILE).transpose(0, 2, 1, 3)  # (Ht, Wt, T, T)
    used = ~np.all(np.isinf(blocks) & (blocks > 0), axis=(2, 3))
    rows, cols = np.nonzero(used)
    table = field_tiles.tile_table(rows.astype(np.int64), cols.astype(np.int64))
    tiles = np.concatenate([np.full((1, TILE, TILE), np.inf), blocks[used]])
    return table, np.ascontiguousarray(tiles)


def window_tiles(boxes: NDArray[np.intp], width: int) -> tuple[NDArray[np.int64], ...]:
    """The tiles (rows (K,), columns (K,), in row-major order, each once) that the cell
    windows ``boxes`` (M, 4) (:func:`windows`; empty ones touch none) touch on a grid
    ``width`` cells wide."""
    wt = -(-width // TILE)
    keys = [np.zeros(0, dtype=np.int64)]
    for r0, r1, c0, c1 in boxes:  # a loop over obstacles, once per obstacle set
        if r1 > r0 and c1 > c0:
            tr = np.arange(r0 // TILE, (r1 - 1) // TILE + 1, dtype=np.int64)
            tc = np.arange(c0 // TILE, (c1 - 1) // TILE + 1, dtype=np.int64)
            keys.append((tr[:, None] * wt + tc[None, :]).ravel())
    key = np.unique(np.concatenate(keys))
    return key // wt, key % wt


def clearance_field(
    obstacles: geometry.Shapes, lo: Array, hi: Array, reach: float = np.inf
) -> tuple[Array, NDArray[np.int64], Array]:
    """Distance from the cell centres of the grid over [lo, hi] (m) to the nearest
    obstacle surface (negative inside), in tiles: the grid's origin (2,) m, the tile
    table (S, 3) and the tiles (K, TILE, TILE) m (:class:`Roadmap`).

    Each obstacle is measured over its :func:`windows` only: a cell farther than
    ``reach`` m from every obstacle holds +inf instead of its distance (> reach), so with
    ``reach`` at least the clearance a roadmap asks for, every comparison it makes comes
    out the same. Only tiles that some window touches are stored, numbered in row-major
    order (the rest read as tile 0, all +inf): memory is the measured cells' tiles and
    their table, however far apart the obstacles lie."""
    _, width = grid_shape(lo, hi)
    verts = np.ascontiguousarray(obstacles.vertices, dtype=np.float64)
    radius = np.ascontiguousarray(obstacles.radius, dtype=np.float64)
    boxes = windows(obstacles, lo, hi, reach)
    win = [(k, *box) for k, box in enumerate(boxes) if box[1] > box[0] and box[3] > box[2]]
    rows_t, cols_t = window_tiles(boxes, width)
    table = field_tiles.tile_table(rows_t, cols_t)
    tiles = np.full((len(rows_t) + 1, TILE, TILE), np.inf)
    for k, r0, r1, c0, c1 in win:
        rows, cols = np.arange(r0, r1), np.arange(c0, c1)
        xs = lo[0] + CELL * (cols + 0.5)
        ys = lo[1] + CELL * (rows + 0.5)
        gx, gy = np.meshgrid(xs, ys)
        pts = np.stack([gx.ravel(), gy.ravel()], axis=1)[None]
        d, _, _ = contacts.point_polygon_rows(pts, verts[k : k + 1], radius[k : k + 1])
        tr, tc = np.meshgrid(rows // TILE, cols // TILE, indexing="ij")
        number = field_tiles.tile_numbers(
            table, tr.ravel().astype(np.int64), tc.ravel().astype(np.int64)
        )
        at = (number.reshape(tr.shape), (rows % TILE)[:, None], (cols % TILE)[None, :])
        tiles[at] = np.minimum(tiles[at], d[0].reshape(len(rows), len(cols)))
    return lo.copy(), table, tiles


FIELD_REACH = 2 * CELL
"""The roadmap's field is measured up to the required clearance plus this (m) from each
obstacle (:func:`clearance_field`'s ``reach``); beyond, +inf (free, as it would be)."""


def path_nodes(obstacles: geometry.Shapes, offset: float) -> Array:
    """Candidate path nodes (M, 2) ``offset`` m outside every obstacle's surface."""
    out: list[Array] = []
    for k in range(len(obstacles)):
        v = obstacles.vertices[k]
        keep = np.ones(len(v), dtype=np.bool_)
        keep[1:] = np.any(np.abs(np.diff(v, axis=0)) > 1e-12, axis=1)
        v = v[keep]
        if len(v) > 1 and np.allclose(v[0], v[-1]):
            v = v[:-1]
        reach = offset + obstacles.radius[k]
        if len(v) < 3:  # a disc or a segment's ends: a ring round each point
            ang = np.linspace(0.0, 2 * np.pi, 8, endpoint=False)
            ring = np.stack([np.cos(ang), np.sin(ang)], axis=1) * reach
            out.extend(p + ring for p in v)
            continue
        e_in = v - np.roll(v, 1, axis=0)
        e_out = np.roll(v, -1, axis=0) - v
        n_in = np.stack([e_in[:, 1], -e_in[:, 0]], axis=1)
        n_out = np.stack([e_out[:, 1], -e_out[:, 0]], axis=1)
        n_in /= np.linalg.norm(n_in, axis=1, keepdims=True)
        n_out /= np.linalg.norm(n_out, axis=1, keepdims=True)
        mid = n_in + n_out
        mid /= np.maximum(np.linalg.norm(mid, axis=1, keepdims=True), 1e-12)
        out.extend([v + reach * n_in, v + reach * mid, v + reach * n_out])
    return np.concatenate(out) if out else np.zeros((0, 2))


def build_roadmap(obstacles: geometry.Shapes, clearance: float, node_clearance: float) -> Roadmap:
    """The roadmap over the obstacles for robots whose centres must keep ``clearance``
    (m) from every surface, with nodes ``node_clearance`` m out. The grid covers the
    obstacles plus :data:`MARGIN` (farther out every point is free), from the obstacles'
    lower-left corner: the field moves with the obstacles and does not depend on where
    the robots are."""
    lo, hi = grid_box(obstacles)
    origin, index, tiles = clearance_field(obstacles, lo, hi, clearance + FIELD_REACH)
    empty = Roadmap(origin, index, tiles, np.zeros((0, 2)), np.zeros((0, 0)), clearance)
    nodes = path_nodes(obstacles, node_clearance)
    nodes = nodes[field_tiles.lookup(nodes, origin, index, tiles, CELL) >= clearance]
    v = len(nodes)
    if v == 0:
        return empty
    i, j = np.triu_indices(v, 1)
    free = detours.segment_free(
        nodes[i], nodes[j], np.full(len(i), clearance), origin, index, tiles, CELL, TOL
    )
    length = np.linalg.norm(nodes[i] - nodes[j], axis=1)
    from scipy.sparse import csr_matrix  # scipy.sparse loads slowly: only to plan
    from scipy.sparse.csgraph import shortest_path

    graph = csr_matrix((length[free], (i[free], j[free])), shape=(v, v))
    dist = shortest_path(graph, method="D", directed=False)
    return Roadmap(origin, index, tiles, nodes, dist, clearance)
