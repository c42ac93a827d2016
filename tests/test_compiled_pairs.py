"""The compiled neighbour pairs (control.pairs): the paper's d_ij < P, each pair once,
in the lexicographic order of neighbours.neighbour_pairs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from formation_control.control.pairs import neighbour_pairs
from numpy_ref.neighbours import all_pairs, tree_pairs


def test_hand_example():
    # robots at x = 0, 1, 2.5, 2.6: with P = 2.1 the pairs closer than 2.1 m are
    # (0,1) 1.0, (1,2) 1.5, (1,3) 1.6, (2,3) 0.1; (0,2) 2.5 and (0,3) 2.6 are not
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [2.5, 0.0], [2.6, 0.0]])
    i, j = neighbour_pairs(xy, 2.1)
    assert list(zip(i.tolist(), j.tolist(), strict=True)) == [(0, 1), (1, 2), (1, 3), (2, 3)]


def test_strict_inequality_and_coincident_robots():
    # exactly P apart is not a neighbour (d_ij < P); coincident robots are
    xy = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 0.0]])
    i, j = neighbour_pairs(xy, 2.0)
    assert list(zip(i.tolist(), j.tolist(), strict=True)) == [(0, 2)]


@pytest.mark.parametrize("n", [0, 1])
def test_no_pairs_below_two_robots(n):
    i, j = neighbour_pairs(np.zeros((n, 2)), 2.1)
    assert i.shape == (0,) and j.shape == (0,)


def test_non_finite_positions_have_no_neighbours():
    xy = np.array([[0.0, 0.0], [np.nan, 0.0], [0.5, 0.0], [np.inf, 1.0]])
    i, j = neighbour_pairs(xy, 2.1)
    assert list(zip(i.tolist(), j.tolist(), strict=True)) == [(0, 2)]


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(2, 300),
    spread=st.floats(0.5, 60.0),
    radius=st.floats(0.05, 5.0),
    seed=st.integers(0, 2**31 - 1),
)
def test_same_pairs_and_order_as_the_numpy_search(n, spread, radius, seed):
    xy = np.random.default_rng(seed).uniform(0.0, spread, (n, 2))
    a = neighbour_pairs(xy, radius)
    b = all_pairs(xy, radius)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_large_fleet_matches_the_tree_search():
    xy = np.random.default_rng(3).uniform(0.0, 80.0, (4000, 2))
    a = neighbour_pairs(xy, 2.1)
    b = tree_pairs(xy, 2.1)
    assert len(a[0]) > 10_000
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_a_fleet_spread_wider_than_the_grid_cap():
    # 4096 cells a side at most: two clusters 1e5 m apart still find their pairs
    xy = np.array([[0.0, 0.0], [0.3, 0.0], [1e5, 0.0], [1e5, 0.4]])
    i, j = neighbour_pairs(xy, 2.1)
    assert list(zip(i.tolist(), j.tolist(), strict=True)) == [(0, 1), (2, 3)]
