"""The compiled distance kernel against the numpy reference, output by output.

``geometry.polygon_distance`` and ``geometry.clearance`` run the numba kernels of
``geometry.kernels``; ``geometry.polygon_distance_numpy`` is the vectorised reference.  Every
output (distance, both points, normal) must agree to 1e-12 m on every kind of input,
degenerate ones and ties included.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from formation_control import geometry as g
from formation_control.geometry import kernels as gk

TOL = 1e-12  # m (and unit-vector components)


# ------------------------------------------------------------------------------ helpers


def pad(polys: list[np.ndarray]) -> np.ndarray:
    """Stack (V_i, 2) vertex arrays into (K, max V_i, 2), repeating each last vertex."""
    v = max(p.shape[0] for p in polys)
    return np.stack([np.concatenate([p, np.repeat(p[-1:], v - p.shape[0], axis=0)]) for p in polys])


def assert_same(a: np.ndarray, b: np.ndarray) -> None:
    """polygon_distance == polygon_distance_numpy and clearance == its numpy formula."""
    got = g.polygon_distance(a, b)
    ref = g.polygon_distance_numpy(a, b)
    for name, x, y in zip(("dist", "pa", "pb", "normal"), got, ref, strict=True):
        assert x.shape == y.shape and x.dtype == y.dtype == np.float64, name
        assert_allclose(x, y, rtol=0, atol=TOL, err_msg=name)
    k = a.shape[0]
    ra = np.linspace(0.0, 0.3, k)
    rb = 0.05
    clear, normal, pa, pb = g.clearance(a, ra, b, rb)
    dist, ca, cb, n_ref = ref
    assert_allclose(clear, dist - ra - rb, rtol=0, atol=TOL)
    assert_allclose(normal, n_ref, rtol=0, atol=TOL)
    assert_allclose(pa, ca - ra[:, None] * n_ref, rtol=0, atol=TOL)
    assert_allclose(pb, cb + rb * n_ref, rtol=0, atol=TOL)


def all_pairs(polys: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(K*K, V, 2) batches a, b holding every ordered pair (i, j) of the polygons."""
    v = pad(polys)
    i, j = np.meshgrid(np.arange(len(polys)), np.arange(len(polys)), indexing="ij")
    return v[i.ravel()], v[j.ravel()]


def ngon(center: tuple[float, float], r: float, n: int, phase: float = 0.0) -> np.ndarray:
    t = phase + 2 * np.pi * np.arange(n) / n
    return np.asarray(center) + r * np.stack([np.cos(t), np.sin(t)], axis=1)


def rect(center: tuple[float, float], length: float, width: float, angle: float) -> np.ndarray:
    return g.rect_vertices(np.asarray([center]), np.array([angle]), length, width)[0]


# ------------------------------------------------------------------ hand-made inputs

UNIT = rect((0.0, 0.0), 1.0, 1.0, 0.0)
DEGENERATE = [
    UNIT,
    rect((0.3, -0.2), 1.0, 0.5, 0.3),
    rect((1.0, 0.0), 1.0, 1.0, 0.0),  # shares the face x = 0.5 with UNIT
    rect((0.5, 0.5), 1.0, 1.0, 0.0),  # corner on UNIT's centre
    rect((0.0, 0.0), 0.5, 0.5, np.pi / 4),  # inside UNIT
    rect((0.0, 0.0), 1.0, 1.0, np.pi / 2),  # UNIT again, vertices rotated
    rect((1.0, 1.0), 0.0, 0.0, 0.7),  # a point, 4 times
    rect((1.0, 1.0), 1.0, 0.0, 0.7),  # a segment, each end twice
    rect((1.0, 1.0), 0.0, 1.0, 0.7),
    np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]),
    np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]),  # collinear vertex
    np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [1.0, 1.0], [0.0, 1.0]]),  # repeats
    ngon((0.2, 0.1), 0.4, 16),  # a disc as a polygon
    ngon((0.5, 0.0), 0.5, 32, 0.1),
    np.array([[1.0, 1.0]]),
    np.array([[0.2, 0.1]]),  # a point inside UNIT
    np.array([[0.5, 0.0]]),  # a point on UNIT's face
    np.array([[0.5, 0.5]]),  # a point on UNIT's corner
    np.array([[0.0, 0.0], [1.0, 1.0]]),
    np.array([[-1.0, 0.0], [1.0, 0.0]]),  # through UNIT without a vertex inside
    np.array([[0.0, -0.25], [0.0, 1.0]]),  # crosses the previous one
    np.array([[2.0, 0.0], [3.0, 0.0]]),  # collinear with it, apart
    np.array([[0.5, 0.0], [3.0, 0.0]]),  # collinear, overlapping
    np.array([[0.5, -2.0], [0.5, 2.0]]),  # along UNIT's right face
    np.array([[2.0, 2.0], [2.0, 2.0]]),  # a segment of length 0
]


def test_every_pair_of_degenerate_and_touching_shapes() -> None:
    a, b = all_pairs(DEGENERATE)
    assert_same(a, b)


def test_coincident_points_and_tiny_offsets() -> None:
    p = np.zeros((1, 1, 2))
    offsets = [0.0, 1e-300, 1e-170, 1e-160, 1e-12, 1.0]
    a = np.concatenate([p + [[[dx, dy]]] for dx in offsets for dy in offsets])
    assert_same(a, np.zeros((len(a), 3, 2)))
    assert_same(np.zeros((len(a), 3, 2)), a)


@pytest.mark.parametrize("eps", [0.0, 1e-15, -1e-15, 1e-12, -1e-12, 1e-9, -1e-9])
def test_touching_faces_corners_and_edges(eps: float) -> None:
    # faces, a corner on a face and corner to corner, from both sides of contact
    polys_a = [UNIT, UNIT, UNIT, UNIT, rect((0.0, 0.0), 1.0, 1.0, np.pi / 4)]
    polys_b = [
        rect((1.0 + eps, 0.0), 1.0, 1.0, 0.0),
        rect((1.0 + eps, 0.3), 1.0, 1.0, 0.0),
        rect((0.5 + np.sqrt(0.5) + eps, 0.0), 1.0, 1.0, np.pi / 4),
        rect((1.0 + eps, 1.0 + eps), 1.0, 1.0, 0.0),
        rect((np.sqrt(2.0) + eps, 0.0), 1.0, 1.0, np.pi / 4),
    ]
    a, b = pad(polys_a), pad(polys_b)
    assert_same(a, b)
    assert_same(b, a)


def test_random_batches_with_ties_near_contact_and_overlap() -> None:
    rng = np.random.default_rng(7)
    for _ in range(20):
        polys = [_random_poly(rng) for _ in range(2 * 200)]
        a, b = pad(polys[::2]), pad(polys[1::2])
        # move every third b to touch-ish distance of its a along a random direction
        shift = a.mean(axis=1) - b.mean(axis=1)
        near = np.arange(a.shape[0]) % 3 == 0
        b[near] += shift[near, None, :]
        assert_same(a, b)


def _random_poly(rng: np.random.Generator) -> np.ndarray:
    kind = int(rng.integers(0, 7))
    c = (float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)))
    if kind == 0:  # rotated rectangle, possibly flat
        return rect(c, rng.uniform(0, 1), rng.uniform(0, 1), rng.uniform(-np.pi, np.pi))
    if kind == 1:  # on a grid, axis-aligned or at 45 degrees: exact ties
        cg = (round(c[0] * 4) / 4, round(c[1] * 4) / 4)
        return rect(
            cg, rng.choice([0.0, 0.5, 1.0]), rng.choice([0.0, 0.5]), rng.choice([0, 0.25]) * np.pi
        )
    if kind == 2:  # disc as a polygon
        return ngon(c, rng.uniform(0.05, 0.6), int(rng.integers(6, 24)), rng.uniform(0, 1))
    if kind == 3:  # a point, repeated
        return np.repeat(np.asarray([c]), int(rng.integers(1, 5)), axis=0)
    if kind == 4:  # a segment, last end repeated
        e = np.asarray(c) + rng.uniform(-1, 1, 2)
        return np.stack([np.asarray(c), e] + [e] * int(rng.integers(0, 3)))
    if kind == 5:  # random convex polygon: sorted angles on an ellipse
        t = np.sort(rng.uniform(0, 2 * np.pi, int(rng.integers(3, 9))))
        v = np.asarray(c) + np.stack([0.6 * np.cos(t), 0.3 * np.sin(t)], axis=1)
        return v[::-1].copy() if rng.random() < 0.5 else v  # clockwise too
    v = ngon((round(c[0] * 4) / 4, round(c[1] * 4) / 4), 0.25, int(rng.integers(3, 9)))
    return np.concatenate([v, v[-1:], v[-1:]])  # grid-snapped n-gon, padded


# ------------------------------------------------------------------------ hypothesis

coord = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
grid = st.integers(-4, 4).map(lambda i: i / 4)  # exact coordinates: ties and exact contact
length = st.one_of(st.just(0.0), st.floats(0.0, 1.5), st.sampled_from([0.25, 0.5, 1.0]))
angle = st.one_of(st.floats(-np.pi, np.pi), st.sampled_from([0.0, np.pi / 4, np.pi / 2, np.pi]))


@st.composite
def polys(draw: st.DrawFn) -> np.ndarray:
    c = (draw(st.one_of(coord, grid)), draw(st.one_of(coord, grid)))
    kind = draw(st.sampled_from(["rect", "disc", "segment", "point", "convex"]))
    if kind == "rect":
        v = rect(c, draw(length), draw(length), draw(angle))
    elif kind == "disc":
        v = ngon(c, draw(st.floats(0.01, 1.0)), draw(st.integers(3, 24)), draw(angle))
    elif kind == "segment":
        end = (draw(st.one_of(coord, grid)), draw(st.one_of(coord, grid)))
        v = np.array([c, end])
    elif kind == "point":
        v = np.array([c])
    else:
        t = np.sort(np.array(draw(st.lists(angle, min_size=3, max_size=8, unique=True))))
        ax, ay = draw(st.floats(0.05, 1.0)), draw(st.floats(0.05, 1.0))
        v = np.asarray(c) + np.stack([ax * np.cos(t), ay * np.sin(t)], axis=1)
    if draw(st.booleans()):
        v = v[::-1]
    repeats = draw(st.integers(0, 2))
    if repeats:  # degenerate repeats: a vertex doubled in place (zero-length edges)
        at = draw(st.integers(0, v.shape[0] - 1))
        v = np.insert(v, at, np.repeat(v[at : at + 1], repeats, axis=0), axis=0)
    return np.ascontiguousarray(v, dtype=np.float64)


@st.composite
def row_pairs(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    """Two polygons, often moved so that they overlap, touch or nearly touch."""
    a, b = draw(polys()), draw(polys())
    move = draw(st.sampled_from(["none", "centre", "grid"]))
    if move == "centre":
        b = b + (a.mean(axis=0) - b.mean(axis=0)) + np.array([draw(coord), draw(coord)]) * 0.5
    elif move == "grid":
        b = b + np.array([draw(grid), draw(grid)])
    return a, b


@settings(max_examples=400, deadline=None)
@given(st.lists(row_pairs(), min_size=1, max_size=12))
def test_compiled_matches_numpy_hypothesis(pairs: list[tuple[np.ndarray, np.ndarray]]) -> None:
    a = pad([p[0] for p in pairs])
    b = pad([p[1] for p in pairs])
    assert_same(a, b)
    assert_same(b, a)


# ---------------------------------------------------------------------- the wrapper


def test_read_only_strided_and_integer_inputs_share_one_specialisation() -> None:
    shapes = g.concat(g.rectangle([0.0, 0.0], 1.0, 0.5, 0.2), g.circle([0.4, 0.1], 0.3))
    assert not shapes.vertices.flags.writeable
    a, b = shapes.vertices, shapes.vertices[::-1]
    assert_same(a, b)
    fortran = np.asfortranarray(a)
    strided = np.repeat(a, 2, axis=1)[:, ::2]
    for x in (fortran, strided, a.copy()):
        for got, ref in zip(g.polygon_distance(x, b), g.polygon_distance_numpy(a, b), strict=True):
            assert_allclose(got, ref, rtol=0, atol=TOL)
    ints = np.array([[[0, 0], [2, 0], [2, 2], [0, 2]]])
    assert_same(ints.astype(np.float64), np.array([[[3.0, 1.0]]]))
    assert g.polygon_distance(ints, [[[3, 1]]])[0][0] == 1.0
    c = g.clearance(a, shapes.radius, b, 0.0)[0]
    assert_allclose(c, g.polygon_distance_numpy(a, b)[0] - shapes.radius, rtol=0, atol=TOL)
    assert len(gk.polygon_distance_rows.signatures) == 1
    assert len(gk.clearance_rows.signatures) == 1


def test_numpy_reference_validates_like_the_compiled_path() -> None:
    for fn in (g.polygon_distance, g.polygon_distance_numpy):
        with pytest.raises(ValueError, match="same K"):
            fn(np.zeros((2, 4, 2)), np.zeros((3, 4, 2)))
        with pytest.raises(ValueError, match=r"a must have shape \(K, V>=1, 2\)"):
            fn(np.zeros((2, 4)), np.zeros((2, 4, 2)))
        with pytest.raises(ValueError, match=r"b must have shape \(K, V>=1, 2\)"):
            fn(np.zeros((2, 4, 2)), np.zeros((2, 0, 2)))
        d, pa, pb, n = fn(np.zeros((0, 4, 2)), np.zeros((0, 1, 2)))
        assert d.shape == (0,) and pa.shape == pb.shape == n.shape == (0, 2)
    c, n, pa, pb = g.clearance(np.zeros((0, 4, 2)), 0.1, np.zeros((0, 1, 2)), np.zeros(0))
    assert c.shape == (0,) and pa.shape == pb.shape == n.shape == (0, 2)
    with pytest.raises(ValueError, match="broadcast"):
        g.clearance(np.zeros((2, 4, 2)), np.zeros(3), np.zeros((2, 4, 2)), 0.0)
