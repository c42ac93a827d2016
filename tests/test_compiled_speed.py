"""Cases the speed work (cell sizes, selections, reused buffers) must not change: the
compiled functions against plain searches where their fast paths switch."""

from __future__ import annotations

import numpy as np

from formation_control.control.pairs import CELLS_PER_ROBOT, neighbour_pairs
from numpy_ref.neighbours import all_pairs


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


def test_enclosing_disc_hand() -> None:
    from formation_control.rules.contacts import BOUND_TOL, enclosing_disc

    # square of side 2 centred at (1, 1): centre (1, 1), radius sqrt(2) + tol (1 + 2)
    sq = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    cx, cy, r = enclosing_disc(sq)
    assert (cx, cy) == (1.0, 1.0)
    assert abs(r - (np.sqrt(2.0) + 3.0 * BOUND_TOL)) < 1e-15


def test_pair_corners_are_the_close_ones_of_all_eight() -> None:
    from formation_control.rules.contacts import pair_corner_contacts
    from formation_control.rules.corner_contacts import pair_corners

    rng = np.random.default_rng(8)
    sq = np.array([[-0.15, -0.15], [0.15, -0.15], [0.15, 0.15], [-0.15, 0.15]])
    kept = 0
    one = np.array([0], np.intp), np.array([1], np.intp)
    yes = np.array([True])
    for _ in range(400):
        th_i, th_j = rng.uniform(-np.pi, np.pi, 2)
        rot = lambda t: np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])  # noqa: E731
        bi = sq @ rot(th_i).T
        bj = sq @ rot(th_j).T + rng.uniform(-0.7, 0.7, 2)
        radius, reach = float(rng.choice([0.0, 0.02])), 0.3
        all8 = np.empty((8, 7))
        pair_corner_contacts(bi, bj, radius, all8)
        want = all8[all8[:, 0] < reach]
        # the pair itself (its row as given), then its corners closer than the reach
        ci, cj, clear, normal, pa, pb = pair_corners(
            np.stack([bi, bj]), *one, np.array([-1.0]), np.array([[1.0, 0.0]]),
            np.zeros((1, 2)), np.zeros((1, 2)), radius, reach, yes, yes,
        )  # fmt: skip
        assert ci.tolist() == [0] * (1 + len(want)) and cj.tolist() == [1] * (1 + len(want))
        assert clear[0] == -1.0
        got = np.concatenate([clear[1:, None], normal[1:], pa[1:], pb[1:]], axis=1)
        assert np.array_equal(got, want)
        kept += len(want)
    assert 0 < kept < 8 * 400


def test_neighbour_forces_hand_value() -> None:
    # two robots 1 m apart on x, rest 0.4, I2 = 2, rho = 0: spring 2 (1 - 0.4) = 1.2 N
    # attracts (robot 0 pulled +x, robot 1 -x); its pushing part is zero
    from formation_control.laws.neighbours import neighbour_forces

    xy = np.array([[0.0, 0.0], [1.0, 0.0]])
    i, j = np.array([0], np.intp), np.array([1], np.intp)
    f, push = neighbour_forces(xy, np.zeros((2, 2)), i, j, np.array([0.4]), 2.0, 0.0)
    np.testing.assert_allclose(f, [[1.2, 0.0], [-1.2, 0.0]], rtol=0, atol=1e-15)
    assert not push.any()


def test_neighbour_forces_are_the_two_calls_to_the_last_bit() -> None:
    from formation_control.laws.neighbours import neighbour_force, neighbour_forces

    rng = np.random.default_rng(9)
    xy = rng.uniform(0.0, 4.0, (120, 2))
    xy[7] = xy[3]  # coincident robots: direction (1, 0)
    vel = rng.normal(size=(120, 2))
    i, j = neighbour_pairs(xy, 2.1)
    rest = rng.uniform(0.2, 0.6, len(i))
    rest[::5] = np.nan  # NaN magnitudes stay NaN in both parts
    for only in (False, True):
        f, push = neighbour_forces(xy, vel, i, j, rest, 2.0, 0.7, only)
        want_f = neighbour_force(xy, vel, i, j, rest, 2.0, 0.7, only, False)
        want_push = neighbour_force(xy, vel, i, j, rest, 2.0, 0.7, only, True)
        assert np.array_equal(f, want_f, equal_nan=True)
        assert np.array_equal(push, want_push, equal_nan=True)
    e = np.zeros(0, np.intp)
    f, push = neighbour_forces(xy, vel, e, e, np.zeros(0), 2.0, 0.7)
    assert not f.any() and not push.any()
