"""Compiled contacts (rules.contacts): footprints, body clearances to obstacles and to
other bodies, corner contacts; hand values and agreement with the numpy controller."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal
from scipy.spatial import ConvexHull

from formation_control import geometry
from formation_control.model import DEFAULT, PAPER, ControllerParams, RobotParams
from formation_control.rules import contacts, corner_contacts
from formation_control.scenario import trap_families as traps
from numpy_ref import corners
from numpy_ref.neighbours import neighbour_pairs
from reference_controller import BodyPairs, ReferenceController, obstacle_clearance

ATOL = 1e-9
SQUARE = RobotParams()  # 0.30 x 0.30 m
SCENES = ["u_trap_3", "door_3", "clutter_5", "gnron_3"]


def random_obstacles(rng: np.random.Generator, k: int) -> geometry.Shapes:
    """k obstacles round the origin: discs, points, walls, bare segments, rectangles
    (also degenerate) and convex polygons, padded to a common vertex count."""
    parts = []
    for _ in range(k):
        c = rng.uniform(-1.5, 1.5, 2)
        kind = rng.integers(6)
        if kind == 0:
            parts.append(geometry.circle(c, rng.uniform(0.05, 0.4)))
        elif kind == 1:
            parts.append(geometry.circle(c, 0.0))
        elif kind == 2:
            parts.append(geometry.wall(c, c + rng.uniform(-1, 1, 2), rng.uniform(0.0, 0.1)))
        elif kind == 3:
            w = rng.choice([0.0, rng.uniform(0.05, 0.5)])
            parts.append(geometry.rectangle(c, rng.uniform(0.1, 1.0), w, rng.uniform(-3, 3)))
        else:
            pts = c + rng.uniform(-0.4, 0.4, (7, 2))
            parts.append(geometry.polygon(pts[ConvexHull(pts).vertices]))
    return geometry.concat(*parts)


def random_fleet(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """n robot poses in a 3 m square, with coincident, touching and overlapping robots."""
    xy = rng.uniform(-1.5, 1.5, (n, 2))
    theta = rng.uniform(-np.pi, np.pi, n)
    if n >= 4:
        xy[1], theta[1] = xy[0], theta[0]  # coincident
        xy[3] = xy[2] + [0.30, 0.0]  # touching, side by side
        theta[2] = theta[3] = 0.0
    if n >= 6:
        xy[5] = xy[4] + rng.uniform(-0.2, 0.2, 2)  # overlapping
    return xy, theta


def scene_obstacles(name: str) -> geometry.Shapes:
    setup, _ = traps.trial_setup(name, 0)
    return setup.obstacles


# ----------------------------------------------------------------------------- footprints


def test_rect_vertices_hand_value() -> None:
    # centre (1, 2), heading 0, 0.3 x 0.2: rear-right (1 - 0.15, 2 - 0.1) = (0.85, 1.9), ...
    out = contacts.rect_vertices(np.array([[1.0, 2.0]]), np.zeros(1), 0.3, 0.2)
    assert_allclose(out[0], [[0.85, 1.9], [1.15, 1.9], [1.15, 2.1], [0.85, 2.1]], atol=1e-15)
    # heading pi/2: rear-right = centre + R(pi/2) (-0.15, -0.1) = (1 + 0.1, 2 - 0.15)
    out = contacts.rect_vertices(np.array([[1.0, 2.0]]), np.full(1, np.pi / 2), 0.3, 0.2)
    assert_allclose(out[0, 0], [1.1, 1.85], atol=1e-15)


def test_rect_vertices_matches_numpy() -> None:
    rng = np.random.default_rng(1)
    xy, theta = random_fleet(rng, 50)
    for length, width in ((0.3, 0.3), (0.3, 0.2), (0.0, 0.0)):
        got = contacts.rect_vertices(xy, theta, length, width)
        assert_allclose(got, geometry.rect_vertices(xy, theta, length, width), rtol=0, atol=ATOL)
    assert contacts.rect_vertices(np.zeros((0, 2)), np.zeros(0), 0.3, 0.3).shape == (0, 4, 2)


# ------------------------------------------------------------------- obstacle clearance


def test_obstacle_clearance_hand_value() -> None:
    # square robot at the origin, disc of radius 0.2 at (1, 0): gap 1 - 0.15 - 0.2 = 0.65;
    # rounded by 0.05: 0.60, the nearest point on the robot (0.15 + 0.05, 0)
    body = contacts.rect_vertices(np.zeros((1, 2)), np.zeros(1), 0.3, 0.3)
    verts = np.array([[[1.0, 0.0]]])
    c, n, p = contacts.obstacle_clearance(body, verts, np.array([0.2]), 0.05)
    assert_allclose(c, [[0.60]], atol=1e-12)
    assert_allclose(n, [[[-1.0, 0.0]]], atol=1e-12)
    assert_allclose(p, [[[0.20, 0.0]]], atol=1e-12)


def _check_obstacle_clearance(body: np.ndarray, obs: geometry.Shapes, radius: float) -> None:
    want = obstacle_clearance(body, obs, radius)
    got = contacts.obstacle_clearance(body, obs.vertices, obs.radius, radius)
    for g, w in zip(got, want, strict=True):
        assert g.shape == w.shape
        assert_allclose(g, w, rtol=0, atol=ATOL)


@pytest.mark.parametrize("k", [0, 1, 7])
def test_obstacle_clearance_matches_numpy(k: int) -> None:
    rng = np.random.default_rng(k)
    xy, theta = random_fleet(rng, 30)
    obs = random_obstacles(rng, k) if k else geometry.empty_shapes()
    for rb in (SQUARE, RobotParams.circle(0.2)):
        body = geometry.rect_vertices(xy, theta, rb.length, rb.width)
        _check_obstacle_clearance(body, obs, rb.radius)


@pytest.mark.parametrize("name", SCENES)
def test_obstacle_clearance_matches_numpy_on_trap_scenes(name: str) -> None:
    obs = scene_obstacles(name)
    lo, hi = obs.bounds()[:, :2].min(axis=0), obs.bounds()[:, 2:].max(axis=0)
    rng = np.random.default_rng(3)
    xy = rng.uniform(lo - 0.3, hi + 0.3, (60, 2))
    body = geometry.rect_vertices(xy, rng.uniform(-np.pi, np.pi, 60), 0.3, 0.3)
    _check_obstacle_clearance(body, obs, 0.0)


# ------------------------------------------------------------------------ body pairs


def _controller(
    params: ControllerParams = DEFAULT, robot: RobotParams = SQUARE
) -> ReferenceController:
    return ReferenceController(params, robot, np.zeros((0, 2)))


def _compiled_pairs(
    ctrl: ReferenceController, xy: np.ndarray, body: np.ndarray, i: np.ndarray, j: np.ndarray
) -> tuple[np.ndarray, ...]:
    p, rb = ctrl.params, ctrl.robot
    enabled = p.contact.gain > 0 or p.safety.enabled
    reach = p.safety.body_reach
    return contacts.body_pairs(xy, body, i, j, rb.radius, rb.half_diagonal, reach, enabled)


def _assert_pairs(got: tuple[np.ndarray, ...], want: BodyPairs) -> None:
    fields = (want.i, want.j, want.clear, want.normal, want.point_i, want.point_j)
    for g, w in zip(got[:2], fields[:2], strict=True):
        assert g.dtype == np.intp
        assert_array_equal(g, w)
    for g, w in zip(got[2:], fields[2:], strict=True):
        assert g.shape == w.shape
        assert_allclose(g, w, rtol=0, atol=ATOL)


def test_body_pairs_hand_value() -> None:
    # squares at (0, 0), (0.4, 0), (2, 0): the first pair is 0.4 - 0.3 = 0.10 apart, the
    # normal from j towards i is (-1, 0); (0, 2) is beyond 2 * 0.212 + 0.5 = 0.92 m
    xy = np.array([[0.0, 0.0], [0.4, 0.0], [2.0, 0.0]])
    body = contacts.rect_vertices(xy, np.zeros(3), 0.3, 0.3)
    i, j = np.array([0, 0]), np.array([1, 2])
    ci, cj, c, n, pi, pj = contacts.body_pairs(xy, body, i, j, 0.0, SQUARE.half_diagonal, 0.5, True)
    assert_array_equal(ci, [0])
    assert_array_equal(cj, [1])
    assert_allclose(c, [0.10], atol=1e-12)
    assert_allclose(n, [[-1.0, 0.0]], atol=1e-12)
    assert abs(pi[0, 0] - 0.15) < 1e-12 and abs(pj[0, 0] - 0.25) < 1e-12
    off = contacts.body_pairs(xy, body, i, j, 0.0, SQUARE.half_diagonal, 0.5, False)
    assert [len(a) for a in off] == [0] * 6


@given(seed=st.integers(0, 2**32 - 1), n=st.integers(0, 40))
@settings(max_examples=40, deadline=None)
def test_body_pairs_match_numpy(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    xy, theta = random_fleet(rng, n)
    for params, rb in ((DEFAULT, SQUARE), (PAPER, SQUARE), (DEFAULT, RobotParams.circle(0.2))):
        ctrl = _controller(params, rb)
        body = geometry.rect_vertices(xy, theta, rb.length, rb.width)
        i, j = neighbour_pairs(xy, params.neighbours.P)
        _assert_pairs(_compiled_pairs(ctrl, xy, body, i, j), ctrl._body_pairs(xy, body, i, j))


# ---------------------------------------------------------------------- corner contacts


def test_point_polygon_matches_numpy_with_degenerate_cases() -> None:
    rng = np.random.default_rng(5)
    obs = random_obstacles(rng, 40)
    k = len(obs)
    pts = rng.uniform(-2.0, 2.0, (k, 6, 2))
    pts[:, 0] = obs.vertices[:, 0]  # on a vertex: the normal falls back to the edge's
    pts[:, 1] = 0.5 * (obs.vertices[:, 0] + obs.vertices[:, 1])  # on an edge
    pts[:, 2] = obs.centroid  # inside (or on a segment, or at a point)
    want = corners.point_polygon(pts, obs.vertices, obs.radius)
    got = contacts.point_polygon_rows(pts, obs.vertices, obs.radius)
    for g, w in zip(got, want, strict=True):
        assert_allclose(g, w, rtol=0, atol=ATOL)


def test_pair_corner_contacts_matches_numpy() -> None:
    rng = np.random.default_rng(6)
    xy, theta = random_fleet(rng, 2 * 25)
    body = geometry.rect_vertices(xy, theta, 0.3, 0.3)
    bi, bj = body[0::2], body[1::2]
    want = corners.pair_corner_contacts(bi, bj, 0.02)
    out = np.empty((8, 7))
    for r in range(len(bi)):
        contacts.pair_corner_contacts(bi[r], bj[r], 0.02, out)
        assert_allclose(out[:, 0], want[0][r], rtol=0, atol=ATOL)
        assert_allclose(out[:, 1:3], want[1][r], rtol=0, atol=ATOL)
        assert_allclose(out[:, 3:5], want[2][r], rtol=0, atol=ATOL)
        assert_allclose(out[:, 5:7], want[3][r], rtol=0, atol=ATOL)


def _compiled_corners(
    ctrl: ReferenceController,
    body: np.ndarray,
    bodies: BodyPairs,
    obs: geometry.Shapes,
    oc: np.ndarray,
) -> tuple[np.ndarray, ...]:
    b = bodies
    every = np.ones(len(b.i), np.bool_)
    reach, radius = ctrl.params.safety.corner_reach, ctrl.robot.radius
    pairs = corner_contacts.pair_corners(
        body, b.i, b.j, b.clear, b.normal, b.point_i, b.point_j, radius, reach, every, every
    )
    return pairs + corner_contacts.obstacle_corners(
        body, obs.vertices, obs.radius, oc, radius, reach
    )


def test_corner_contacts_hand_value() -> None:
    # squares at (0, 0) and (0.35, 0), 0.05 m apart: i's front corners (0.15, +-0.15) and
    # j's rear corners (0.20, +-0.15) are 0.05 m from the other body, the other four
    # corners 0.35 m > safety.corner_reach; a disc of radius 0.1 at (0, 0.5): i's top corners
    # (+-0.15, 0.15) are sqrt(0.15^2 + 0.35^2) - 0.1 = 0.2808 m from it, the bottom ones
    # sqrt(0.15^2 + 0.65^2) - 0.1 = 0.567 m
    ctrl = _controller()
    xy = np.array([[0.0, 0.0], [0.35, 0.0]])
    body = contacts.rect_vertices(xy, np.zeros(2), 0.3, 0.3)
    bodies = BodyPairs(*_compiled_pairs(ctrl, xy, body, np.array([0]), np.array([1])))
    obs = geometry.circle([0.0, 0.5], 0.1)
    oc = contacts.obstacle_clearance(body, obs.vertices, obs.radius, 0.0)[0]
    out = _compiled_corners(ctrl, body, bodies, obs, oc)
    assert_array_equal(out[0], [0, 0, 0, 0, 0])
    assert_allclose(out[2], [0.05] * 5, atol=1e-12)
    assert_allclose(out[3][1:], [[-1.0, 0.0]] * 4, atol=1e-12)  # from j towards i
    assert_allclose(out[4][1:3], [[0.15, -0.15], [0.15, 0.15]], atol=1e-12)  # i front-right, -left
    assert_array_equal(out[6], [0, 0])
    assert_allclose(out[7], [math.hypot(0.15, 0.35) - 0.1] * 2, atol=1e-12)
    assert_allclose(out[9], [[0.15, 0.15], [-0.15, 0.15]], atol=1e-12)


def _check_corners(
    ctrl: ReferenceController, xy: np.ndarray, theta: np.ndarray, obs: geometry.Shapes
) -> None:
    rb = ctrl.robot
    body = geometry.rect_vertices(xy, theta, rb.length, rb.width)
    i, j = neighbour_pairs(xy, ctrl.params.neighbours.P)
    bodies = ctrl._body_pairs(xy, body, i, j)
    oc = obstacle_clearance(body, obs, rb.radius)[0]
    near, (who, c, n, p) = ctrl._corner_contacts(body, bodies, obs, oc)
    got = _compiled_corners(ctrl, body, bodies, obs, oc)
    _assert_pairs(got[:6], near)
    assert got[6].dtype == np.intp
    assert_array_equal(got[6], who)
    for g, w in zip(got[7:], (c, n, p), strict=True):
        assert g.shape == w.shape
        assert_allclose(g, w, rtol=0, atol=ATOL)


@given(seed=st.integers(0, 2**32 - 1), n=st.integers(0, 30), k=st.integers(0, 6))
@settings(max_examples=40, deadline=None)
def test_corner_contacts_match_numpy(seed: int, n: int, k: int) -> None:
    rng = np.random.default_rng(seed)
    xy, theta = random_fleet(rng, n)
    obs = random_obstacles(rng, k) if k else geometry.empty_shapes()
    for rb in (SQUARE, RobotParams.circle(0.2)):
        _check_corners(_controller(DEFAULT, rb), xy, theta, obs)


@pytest.mark.parametrize("name", SCENES)
def test_corner_contacts_match_numpy_on_trap_scenes(name: str) -> None:
    obs = scene_obstacles(name)
    lo, hi = obs.bounds()[:, :2].min(axis=0), obs.bounds()[:, 2:].max(axis=0)
    rng = np.random.default_rng(4)
    xy = rng.uniform(lo - 0.3, hi + 0.3, (80, 2))
    _check_corners(_controller(), xy, rng.uniform(-np.pi, np.pi, 80), obs)
