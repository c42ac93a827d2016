"""Detours round obstacles (rules/roadmap.py): clearance field, nodes, shortest free paths."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from formation_control import geometry
from formation_control.rules import roadmap as navigate
from numpy_ref import detour as ref_detour


def _box(x0: float, y0: float, x1: float, y1: float) -> geometry.Shapes:
    v = np.array([[[x0, y0], [x1, y0], [x1, y1], [x0, y1]]])
    return geometry.Shapes(v, np.zeros(1), ("rectangle",))


def test_clearance_field_hand_values() -> None:
    origin, index, tiles = navigate.clearance_field(
        _box(0.0, 0.0, 1.0, 1.0), np.array([-1.0, -1.0]), np.array([2.0, 2.0])
    )
    rm = navigate.Roadmap(origin, index, tiles, np.zeros((0, 2)), np.zeros((0, 0)), 0.2)
    pts = np.array([[-0.5, 0.5], [0.5, 0.5], [1.5, 1.5], [5.0, 5.0]])  # cell centres
    assert_allclose(ref_detour.lookup(rm, pts)[:3], [0.5, -0.5, np.hypot(0.5, 0.5)], atol=1e-12)
    assert ref_detour.lookup(rm, pts)[3] == np.inf  # off the grid


def test_path_nodes_lie_at_the_offset() -> None:
    box = _box(0.0, 0.0, 1.0, 1.0)
    nodes = navigate.path_nodes(box, 0.3)
    assert nodes.shape == (12, 2)
    d = geometry.clearance(
        nodes[:, None, :], np.zeros(12), np.repeat(box.vertices, 12, 0), np.zeros(12)
    )[0]
    assert_allclose(d, 0.3, atol=1e-12)
    disc = geometry.Shapes(np.array([[[2.0, 0.0]]]), np.array([0.5]), ("circle",))
    assert_allclose(np.linalg.norm(navigate.path_nodes(disc, 0.3) - [2.0, 0.0], axis=1), 0.8)


def test_detour_round_a_wall_has_the_length_of_a_free_path() -> None:
    wall = _box(-0.05, -1.0, 0.05, 1.0)
    xy, goal = np.array([[-1.0, 0.0], [-1.0, 3.0]]), np.array([[1.0, 0.0], [1.0, 3.0]])
    rm = navigate.build_roadmap(wall, 0.24, 0.30)
    aim, length, blocked = ref_detour.detour(rm, xy, goal)
    assert blocked.tolist() == [True, False]
    assert_allclose(aim[1], goal[1])  # a free line: straight to the slot
    assert length[1] == pytest.approx(2.0)
    # any free path crosses x = 0 at |y| >= 1 + 0.24, so it is at least 3.12 m; through
    # the nodes 0.30 m out at the corners it is within 10 % of that
    low = 2 * np.hypot(0.95, 1.24)
    assert low - navigate.TOL <= length[0] <= 1.1 * low
    assert abs(aim[0, 1]) > 1.0  # heading for a node past one end of the wall


def test_detour_out_of_a_u() -> None:
    walls = [(5.0, -1.0, 5.1, 1.0), (3.5, 0.95, 5.1, 1.05), (3.5, -1.05, 5.1, -0.95)]
    shapes = geometry.Shapes(
        np.concatenate([_box(*w).vertices for w in walls]), np.zeros(3), ("rectangle",) * 3
    )
    xy, goal = np.array([[4.5, 0.0]]), np.array([[7.0, 0.0]])
    rm = navigate.build_roadmap(shapes, 0.24, 0.30)
    aim, length, blocked = ref_detour.detour(rm, xy, goal)
    assert blocked[0]
    # out through the open side (x < 3.5) and round: at least back to x = 3.5 and over
    assert aim[0, 0] < 4.5
    assert length[0] > 2 * (4.5 - 3.5) + 2.5


@pytest.mark.parametrize("phi", [0.3, 1.1, 2.5])
def test_detour_length_rotates_with_the_world_to_the_grid_resolution(phi: float) -> None:
    wall = _box(-0.05, -1.0, 0.05, 1.0)
    xy, goal = np.array([[-1.0, 0.2]]), np.array([[1.0, -0.1]])
    c, s = np.cos(phi), np.sin(phi)
    r = np.array([[c, -s], [s, c]])
    turned = geometry.Shapes(wall.vertices @ r.T, wall.radius, wall.kind)
    lengths = []
    for shapes, a, b in ((wall, xy, goal), (turned, xy @ r.T, goal @ r.T)):
        rm = navigate.build_roadmap(shapes, 0.24, 0.30)
        _, length, blocked = ref_detour.detour(rm, a, b)
        assert blocked[0]
        lengths.append(length[0])
    assert lengths[1] == pytest.approx(lengths[0], abs=2 * navigate.CELL)
