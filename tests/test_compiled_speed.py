"""Cases the speed work (cell sizes, selections, reused buffers) must not change: the
compiled functions against plain searches where their fast paths switch."""

from __future__ import annotations

import numpy as np

from formation_control.control.pairs import CELLS_PER_ROBOT, neighbour_pairs
from formation_control.neighbours import all_pairs


def test_pairs_in_a_sparse_field_use_larger_cells() -> None:
    # clusters 1e6 m apart: a grid of P/2 cells would hold 1e13 cells; it holds at most
    # CELLS_PER_ROBOT a robot, and the pairs are still every pair closer than 2.1 m
    rng = np.random.default_rng(5)
    centres = rng.uniform(0.0, 1e6, (6, 2))
    xy = np.concatenate([c + rng.uniform(0.0, 3.0, (20, 2)) for c in centres])
    assert CELLS_PER_ROBOT * len(xy) < 1e13
    a = neighbour_pairs(xy, 2.1)
    b = all_pairs(xy, 2.1)
    assert len(b[0]) > 100
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_pairs_of_a_dense_crowd_outgrow_the_first_buffer() -> None:
    # 400 robots in a 1 m square: every pair (79,800 > 16 n) is a neighbour pair
    xy = np.random.default_rng(6).uniform(0.0, 1.0, (400, 2))
    a = neighbour_pairs(xy, 2.1)
    assert len(a[0]) == 400 * 399 // 2
    b = all_pairs(xy, 2.1)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
