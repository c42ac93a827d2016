"""Tests for formation_control.geometry: hand-computed values and shapely cross-checks."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from shapely import affinity
from shapely.geometry import LineString, MultiPoint, Point
from shapely.geometry import Polygon as ShPolygon
from shapely.geometry.base import BaseGeometry

from formation_control import geometry as g

FAST = settings(max_examples=150, deadline=None)
EXACT = 1e-9  # tolerance against shapely for exact (unrounded) geometry


# ------------------------------------------------------------------------------ helpers


@dataclass(frozen=True)
class Case:
    """A single shape and its shapely twins (core and buffered)."""

    shape: g.Shapes
    core: BaseGeometry

    @property
    def r(self) -> float:
        return float(self.shape.radius[0])

    @property
    def rounded(self) -> BaseGeometry:
        return self.core.buffer(self.r, quad_segs=256) if self.r > 0 else self.core


def core_geom(verts: np.ndarray) -> BaseGeometry:
    """Shapely geometry of one (V, 2) padded vertex array (Point, LineString or Polygon)."""
    distinct = [verts[0]]
    for v in verts[1:]:
        if not np.array_equal(v, distinct[-1]):
            distinct.append(v)
    if len(distinct) > 1 and np.array_equal(distinct[-1], distinct[0]):
        distinct.pop()
    if len(distinct) == 1:
        return Point(distinct[0])
    if len(distinct) == 2:
        return LineString(distinct)
    return ShPolygon(distinct)


def dist1(a: g.Shapes, b: g.Shapes) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    d, pa, pb, n = g.polygon_distance(a.vertices, b.vertices)
    return float(d[0]), pa[0], pb[0], n[0]


def clear1(a: g.Shapes, b: g.Shapes) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    c, n, pa, pb = g.clearance(a.vertices, a.radius, b.vertices, b.radius)
    return float(c[0]), n[0], pa[0], pb[0]


def transformed(s: g.Shapes, angle: float, shift: np.ndarray) -> g.Shapes:
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    return g.Shapes(s.vertices @ rot.T + shift, s.radius, s.kind)


def translated(s: g.Shapes, shift: np.ndarray) -> g.Shapes:
    return g.Shapes(s.vertices + shift, s.radius, s.kind)


# ---------------------------------------------------------------------------- strategies

coord = st.floats(-2.0, 2.0, allow_nan=False, allow_infinity=False)
size = st.floats(0.05, 2.0, allow_nan=False, allow_infinity=False)
angle = st.floats(-np.pi, np.pi, allow_nan=False, allow_infinity=False)
radius = st.floats(0.01, 0.8, allow_nan=False, allow_infinity=False)


@st.composite
def rects(draw: st.DrawFn) -> Case:
    s = g.rectangle([draw(coord), draw(coord)], draw(size), draw(size), draw(angle))
    return Case(s, core_geom(s.vertices[0]))


@st.composite
def convex_polys(draw: st.DrawFn) -> Case:
    cx, cy = draw(coord), draw(coord)
    n = draw(st.integers(3, 9))
    pts = [(cx + draw(st.floats(-1, 1)), cy + draw(st.floats(-1, 1))) for _ in range(n)]
    hull = MultiPoint(pts).convex_hull
    assume(hull.geom_type == "Polygon" and hull.area > 0.02)
    verts = np.array(hull.exterior.coords)[:-1]
    assume(verts.shape[0] >= 3)
    if draw(st.booleans()):
        verts = verts[::-1]
    try:  # shapely's hull can keep near-collinear vertices that polygon() rightly rejects
        s = g.polygon(verts)
    except ValueError:
        assume(False)
        raise
    return Case(s, ShPolygon(s.vertices[0]))


@st.composite
def circles(draw: st.DrawFn) -> Case:
    s = g.circle([draw(coord), draw(coord)], draw(radius))
    return Case(s, Point(s.vertices[0, 0]))


@st.composite
def walls(draw: st.DrawFn) -> Case:
    a = np.array([draw(coord), draw(coord)])
    b = a + np.array([draw(st.floats(-2, 2)), draw(st.floats(-2, 2))])
    assume(np.hypot(*(b - a)) > 0.05)
    s = g.wall(a, b, 2 * draw(radius))
    return Case(s, LineString([a, b]))


@st.composite
def points(draw: st.DrawFn) -> Case:
    s = g.circle([draw(coord), draw(coord)], 0.0)
    return Case(s, Point(s.vertices[0, 0]))


@st.composite
def segments(draw: st.DrawFn) -> Case:
    a = np.array([draw(coord), draw(coord)])
    b = a + np.array([draw(st.floats(-2, 2)), draw(st.floats(-2, 2))])
    assume(np.hypot(*(b - a)) > 0.05)
    s = g.wall(a, b, 0.0)
    return Case(s, LineString([a, b]))


@st.composite
def close_pairs(draw: st.DrawFn, shapes: st.SearchStrategy[Case]) -> tuple[Case, Case]:
    """Two shapes; mostly moved so that their centroids are within 0.6 m (overlap likely)."""
    a, b = draw(shapes), draw(shapes)
    if draw(st.integers(0, 3)) > 0:
        offset = np.array([draw(st.floats(-0.6, 0.6)), draw(st.floats(-0.6, 0.6))])
        shift = b.shape.centroid[0] - a.shape.centroid[0] + offset
        a = Case(translated(a.shape, shift), affinity.translate(a.core, *shift))
    return a, b


polygonal = st.one_of(rects(), convex_polys())
cores = st.one_of(rects(), convex_polys(), points(), segments())
rounded_shapes = st.one_of(rects(), convex_polys(), circles(), walls())


# ----------------------------------------------------------------------- hand computed


def test_unit_squares_one_metre_apart() -> None:
    a = g.rectangle([0.0, 0.0], 1.0, 1.0)
    b = g.rectangle([2.0, 0.0], 1.0, 1.0)
    d, pa, pb, n = dist1(a, b)
    assert d == pytest.approx(1.0, abs=1e-15)
    assert_allclose(n, [-1.0, 0.0], atol=1e-15)
    assert pa[0] == pytest.approx(0.5) and -0.5 <= pa[1] <= 0.5
    assert pb[0] == pytest.approx(1.5) and pb[1] == pytest.approx(pa[1])
    # offset vertically so the closest points are unique corners
    d, pa, pb, n = dist1(a, translated(b, np.array([0.0, 2.0])))
    assert d == pytest.approx(np.sqrt(2.0))
    assert_allclose(pa, [0.5, 0.5], atol=1e-15)
    assert_allclose(pb, [1.5, 1.5], atol=1e-15)
    assert_allclose(n, [-np.sqrt(0.5), -np.sqrt(0.5)], atol=1e-15)


def test_rotated_square_corner_pointing_at_square() -> None:
    a = g.rectangle([0.0, 0.0], 1.0, 1.0)
    b = g.rectangle([2.0, 0.0], 1.0, 1.0, np.pi / 4)
    d, pa, pb, n = dist1(a, b)
    assert d == pytest.approx(1.5 - np.sqrt(0.5), abs=1e-14)
    assert_allclose(pa, [0.5, 0.0], atol=1e-14)
    assert_allclose(pb, [2.0 - np.sqrt(0.5), 0.0], atol=1e-14)
    assert_allclose(n, [-1.0, 0.0], atol=1e-14)


def test_rotated_square_penetrating() -> None:
    a = g.rectangle([0.0, 0.0], 1.0, 1.0)
    b = g.rectangle([0.5 + np.sqrt(0.5) - 0.1, 0.0], 1.0, 1.0, np.pi / 4)
    d, pa, pb, n = dist1(b, a)
    assert d == pytest.approx(-0.1, abs=1e-14)
    assert_allclose(n, [1.0, 0.0], atol=1e-14)
    assert_allclose(pa, [0.4, 0.0], atol=1e-14)  # deepest corner of b
    assert_allclose(pb, [0.5, 0.0], atol=1e-14)  # its projection on a's right face
    assert_allclose(pa - pb, d * n, atol=1e-14)


def test_point_inside_square_depth_is_distance_to_nearest_edge() -> None:
    sq = g.rectangle([0.0, 0.0], 1.0, 1.0)
    pt = g.circle([0.2, 0.1], 0.0)
    d, pa, pb, n = dist1(pt, sq)
    assert d == pytest.approx(-0.3, abs=1e-15)
    assert_allclose(n, [1.0, 0.0], atol=1e-15)
    assert_allclose(pa, [0.2, 0.1], atol=1e-15)
    assert_allclose(pb, [0.5, 0.1], atol=1e-15)
    d2, _, _, n2 = dist1(sq, pt)
    assert d2 == pytest.approx(-0.3, abs=1e-15)
    assert_allclose(n2, [-1.0, 0.0], atol=1e-15)


def test_circle_vs_rectangle() -> None:
    rect = g.rectangle([0.0, 0.0], 2.0, 1.0)
    c, n, pa, pb = clear1(g.circle([2.0, 0.2], 0.5), rect)
    assert c == pytest.approx(0.5)
    assert_allclose(n, [1.0, 0.0], atol=1e-15)
    assert_allclose(pa, [1.5, 0.2], atol=1e-15)
    assert_allclose(pb, [1.0, 0.2], atol=1e-15)
    # facing a corner: distance from (2, 2) to the corner (1, 0.5)
    c, n, pa, pb = clear1(g.circle([2.0, 2.0], 0.5), rect)
    assert c == pytest.approx(np.hypot(1.0, 1.5) - 0.5)
    assert_allclose(n, np.array([1.0, 1.5]) / np.hypot(1.0, 1.5))
    assert_allclose(pb, [1.0, 0.5], atol=1e-15)
    assert_allclose(np.hypot(*(pa - [2.0, 2.0])), 0.5)
    # rotated rectangle 90 degrees: now 1 m wide along x
    rot = g.rectangle([0.0, 0.0], 2.0, 1.0, np.pi / 2)
    c, *_ = clear1(g.circle([2.0, 0.2], 0.5), rot)
    assert c == pytest.approx(1.0)
    # overlapping: circle centre 0.2 m inside the right face
    c, n, pa, pb = clear1(g.circle([0.8, 0.0], 0.5), rect)
    assert c == pytest.approx(-0.7)
    assert_allclose(n, [1.0, 0.0], atol=1e-15)


def test_wall_capsule_vs_circle() -> None:
    w = g.wall([0.0, 0.0], [2.0, 0.0], 0.2)
    assert w.radius[0] == pytest.approx(0.1)
    c, n, pa, pb = clear1(g.circle([1.0, 1.0], 0.3), w)
    assert c == pytest.approx(0.6)
    assert_allclose(n, [0.0, 1.0], atol=1e-15)
    assert_allclose(pa, [1.0, 0.7], atol=1e-15)
    assert_allclose(pb, [1.0, 0.1], atol=1e-15)
    # beyond the end cap
    c, n, _, pb = clear1(g.circle([3.0, 0.0], 0.3), w)
    assert c == pytest.approx(0.6)
    assert_allclose(n, [1.0, 0.0], atol=1e-15)
    assert_allclose(pb, [2.1, 0.0], atol=1e-15)
    # circle centre on the wall axis: penetration = 0.3 + 0.1
    c, n, *_ = clear1(g.circle([1.0, 0.0], 0.3), w)
    assert c == pytest.approx(-0.4)
    assert np.isclose(np.hypot(*n), 1.0)


def test_two_overlapping_circles() -> None:
    c, n, pa, pb = clear1(g.circle([1.0, 0.0], 0.7), g.circle([0.0, 0.0], 0.7))
    assert c == pytest.approx(-0.4)
    assert_allclose(n, [1.0, 0.0])
    assert_allclose(pa, [0.3, 0.0])
    assert_allclose(pb, [0.7, 0.0])


def test_robot_footprints_side_by_side_and_in_echelon() -> None:
    side = np.sqrt(0.40**2 - 0.20**2)  # 0.3464...: equilateral triangle of side 0.40
    centers = np.array([[0.0, 0.0], [0.0, 0.40], [-side, 0.20], [-side, -0.20]])
    theta = np.zeros(4)
    v = g.rect_vertices(centers, theta, 0.30, 0.30)
    assert v.shape == (4, 4, 2)
    m = g.footprint_clearance_matrix(v, v, np.zeros(4), np.zeros(4))
    assert m[0, 1] == pytest.approx(0.10, abs=1e-12)
    assert m[0, 2] == pytest.approx(side - 0.30, abs=1e-12)
    assert m[0, 2] == pytest.approx(0.0464, abs=1e-4)
    assert m[2, 3] == pytest.approx(0.10, abs=1e-12)
    assert_allclose(m, m.T, atol=1e-15)
    assert_allclose(np.diag(m), -0.30, atol=1e-15)
    # the result does not depend on the common heading of the formation
    rot = np.pi / 3
    r = np.array([[np.cos(rot), -np.sin(rot)], [np.sin(rot), np.cos(rot)]])
    v2 = g.rect_vertices(centers @ r.T + [5.0, -1.0], theta + rot, 0.30, 0.30)
    assert_allclose(g.footprint_clearance_matrix(v2, v2), m, atol=1e-12)


def test_rect_vertices_ccw_and_heading() -> None:
    v = g.rect_vertices(np.array([[1.0, 2.0]]), np.array([np.pi / 2]), 0.4, 0.2)
    assert_allclose(v[0], [[1.1, 1.8], [1.1, 2.2], [0.9, 2.2], [0.9, 1.8]], atol=1e-15)
    assert ShPolygon(v[0]).exterior.is_ccw


# ---------------------------------------------------------------- shapely cross-checks


def test_points_closer_than_the_square_of_a_float_can_hold() -> None:
    # 1.69e-161 m squared is subnormal: sqrt of it is off by 0.2 %, and so was the normal
    a = np.zeros((1, 1, 2))
    b = np.array([[[1.68885073e-161, 0.0]]])
    for dist in (g.polygon_distance, g.polygon_distance_numpy):
        d, pa, pb, n = dist(a, b)
        assert d[0] == 1.68885073e-161
        assert_allclose(n[0], [-1.0, 0.0], rtol=0, atol=1e-15)
        assert_allclose(pa[0] - pb[0], d[0] * n[0], rtol=1e-15, atol=0)


@FAST
@given(close_pairs(cores))
def test_core_distance_matches_shapely(pair: tuple[Case, Case]) -> None:
    a, b = pair
    d, pa, pb, n = dist1(a.shape, b.shape)
    ref = a.core.distance(b.core)
    assert np.isfinite([d, *pa, *pb, *n]).all()
    assert np.hypot(*n) == pytest.approx(1.0)
    if ref > EXACT:
        assert d == pytest.approx(ref, abs=EXACT)
        assert np.hypot(*(pa - pb)) == pytest.approx(ref, abs=EXACT)
        assert_allclose(pa - pb, d * n, atol=EXACT)
        assert a.core.distance(Point(pa)) < EXACT
        assert b.core.distance(Point(pb)) < EXACT
    else:
        assert d <= EXACT
    if abs(d) > EXACT:
        assert (d < 0) == a.core.intersects(b.core)
    assert_allclose(pa - pb, d * n, atol=EXACT)


@FAST
@given(close_pairs(rounded_shapes))
def test_rounded_clearance_matches_shapely(pair: tuple[Case, Case]) -> None:
    a, b = pair
    c, n, pa, pb = clear1(a.shape, b.shape)
    core = a.core.distance(b.core)
    if core > EXACT:  # exact: the clearance of rounded shapes is core distance - radii
        assert c == pytest.approx(core - a.r - b.r, abs=EXACT)
    tol = 1e-4 * (a.r + b.r) + EXACT  # shapely approximates the arcs by chords
    ref = a.rounded.distance(b.rounded)
    if ref > tol:
        assert c == pytest.approx(ref, abs=tol)
        assert a.rounded.distance(Point(pa)) < tol
        assert b.rounded.distance(Point(pb)) < tol
    if abs(c) > tol:
        assert (c < 0) == a.rounded.intersects(b.rounded)
        assert bool(g.overlaps(np.array([c]))[0]) == a.rounded.intersects(b.rounded)
    assert_allclose(pa - pb, c * n, atol=EXACT)


@FAST
@given(polygonal)
def test_point_inside_polygon_depth(p: Case) -> None:
    inner = shapely.get_coordinates(p.core.representative_point())[0]
    centre = p.shape.centroid[0]
    for t in (0.0, 0.5, 0.9):
        q = centre + t * (inner - centre)
        d, pa, pb, n = dist1(g.circle(q, 0.0), p.shape)
        assert d == pytest.approx(-p.core.exterior.distance(Point(q)), abs=EXACT)
        assert_allclose(pa, q, atol=1e-15)
        assert p.core.exterior.distance(Point(pb)) < EXACT
        assert_allclose(pa - pb, d * n, atol=EXACT)


@FAST
@given(close_pairs(cores))
def test_penetration_normal_is_minimum_translation(pair: tuple[Case, Case]) -> None:
    a, b = pair
    d, pa, pb, n = dist1(a.shape, b.shape)
    assume(d < -EXACT)
    delta = 1e-3
    moved = translated(a.shape, (delta - d) * n)
    d2, *_ = dist1(moved, b.shape)
    assert d2 == pytest.approx(delta, abs=EXACT)
    # and a shorter push along any other direction cannot separate them (spot check)
    for phi in np.linspace(0.0, 2 * np.pi, 12, endpoint=False):
        other = np.array([np.cos(phi), np.sin(phi)])
        d3, *_ = dist1(translated(a.shape, -0.999 * d * other), b.shape)
        assert d3 <= EXACT


@FAST
@given(close_pairs(cores))
def test_symmetry(pair: tuple[Case, Case]) -> None:
    a, b = pair
    d_ab, pa_ab, pb_ab, n_ab = dist1(a.shape, b.shape)
    d_ba, pa_ba, pb_ba, n_ba = dist1(b.shape, a.shape)
    assert d_ab == pytest.approx(d_ba, abs=1e-12)
    if d_ab > EXACT:
        # a tie in the distance at rounding level (delta ~ 1e-15 m) lets the witness points
        # slide by sqrt(2 d delta) along a surface (a point 1 m off a segment 1e-9 m from
        # parallel to the axis: its foot or the segment's end, 2e-9 m apart)
        slide = np.sqrt(2.0 * d_ab * 1e-15)
        assert_allclose(pa_ab - pb_ab, pb_ba - pa_ba, atol=1e-9 + slide)
    if d_ab > 1e-6:  # the normal is (pa - pb) / d: rounding grows as 1e-16 / d below this
        assert_allclose(n_ab, -n_ba, atol=1e-9)


@FAST
@given(close_pairs(rounded_shapes), angle, coord, coord)
def test_rigid_motion_invariance(pair: tuple[Case, Case], phi: float, tx: float, ty: float) -> None:
    a, b = pair
    shift = np.array([tx, ty]) * 10.0
    rot = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    c1, n1, *_ = clear1(a.shape, b.shape)
    c2, n2, pa2, pb2 = clear1(transformed(a.shape, phi, shift), transformed(b.shape, phi, shift))
    assert c2 == pytest.approx(c1, abs=1e-9)
    d1 = c1 + a.r + b.r
    if d1 > 1e-6:  # the separating direction is unique: it must rotate with the shapes
        assert_allclose(n2, rot @ n1, atol=1e-6)


@settings(max_examples=60, deadline=None)
@given(st.lists(close_pairs(rounded_shapes), min_size=1, max_size=8))
def test_batched_rows_match_single_rows(pairs: list[tuple[Case, Case]]) -> None:
    a = g.concat(*(p[0].shape for p in pairs))
    b = g.concat(*(p[1].shape for p in pairs))
    c, n, pa, pb = g.clearance(a.vertices, a.radius, b.vertices, b.radius)
    for k, (ca, cb) in enumerate(pairs):
        c1, n1, pa1, pb1 = clear1(ca.shape, cb.shape)
        assert c[k] == pytest.approx(c1, abs=1e-12)
        assert_allclose(pa[k] - pb[k], c[k] * n[k], atol=EXACT)
    idx = np.arange(len(pairs))
    c2 = g.pairwise_clearance(a, b, idx[::-1], idx[::-1])[0]
    assert_allclose(c2, c[::-1], atol=1e-15)


# ------------------------------------------------------------------ degenerate inputs


def _all_finite(*arrays: np.ndarray) -> bool:
    return all(np.isfinite(x).all() for x in arrays)


def test_no_nan_for_identical_and_degenerate_shapes() -> None:
    shapes = g.concat(
        g.rectangle([0.3, -0.2], 1.0, 0.5, 0.3),
        g.polygon(np.array([[0, 0], [1, 0], [0.5, 1]])),
        g.circle([1.0, 1.0], 0.2),
        g.circle([1.0, 1.0], 0.0),
        g.wall([0, 0], [1, 1], 0.1),
        g.wall([0, 0], [1, 1], 0.0),
        g.wall([2, 2], [2, 2], 0.0),
        g.rectangle([1.0, 1.0], 0.0, 0.0, 0.7),  # a point
        g.rectangle([1.0, 1.0], 1.0, 0.0, 0.7),  # a segment
        g.rectangle([1.0, 1.0], 0.0, 1.0, 0.7),  # a segment
    )
    k = len(shapes)
    ii, jj = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    i, j = ii.ravel(), jj.ravel()
    d, pa, pb, n = g.polygon_distance(shapes.vertices[i], shapes.vertices[j])
    assert _all_finite(d, pa, pb, n)
    assert_allclose(np.hypot(n[:, 0], n[:, 1]), 1.0)
    assert_allclose(pa - pb, d[:, None] * n, atol=1e-12)
    # identical shapes overlap by their minimum width (0 for points and segments)
    same = i == j
    assert np.all(d[same] <= 0)
    assert d[same][0] == pytest.approx(-0.5)
    assert_allclose(d[same][3:], 0.0, atol=1e-15)
    # coincident points: the fallback normal is (1, 0)
    d, pa, pb, n = g.polygon_distance(np.zeros((1, 1, 2)), np.zeros((1, 3, 2)))
    assert d[0] == 0.0
    assert_allclose(n[0], [1.0, 0.0])
    # clearance with radii stays finite too
    c, n, pa, pb = g.clearance(shapes.vertices[i], shapes.radius[i], shapes.vertices[j], 0.1)
    assert _all_finite(c, n, pa, pb)


def test_touching_is_zero_from_both_sides() -> None:
    a = g.rectangle([0.0, 0.0], 1.0, 1.0)
    for eps, sign in ((0.0, 0), (1e-12, 1), (-1e-12, -1)):
        b = g.rectangle([1.0 + eps, 0.3], 1.0, 1.0)
        d, *_ = dist1(a, b)
        assert abs(d) <= 1.1e-12
        assert np.sign(round(d / 1e-12)) == sign
    seg = g.wall([0.5, -2.0], [0.5, 2.0], 0.0)  # along the right face
    d, *_ = dist1(a, seg)
    assert d == 0.0


def test_crossing_and_collinear_segments() -> None:
    s1 = g.wall([-1.0, 0.0], [1.0, 0.0], 0.0)
    cross = g.wall([0.0, -0.25], [0.0, 1.0], 0.0)
    d, pa, pb, n = dist1(s1, cross)
    assert d == pytest.approx(-0.25)
    assert_allclose(n, [0.0, -1.0], atol=1e-15)  # s1 escapes below the lower end of cross
    collinear_apart = g.wall([2.0, 0.0], [3.0, 0.0], 0.0)
    d, pa, pb, n = dist1(s1, collinear_apart)
    assert d == pytest.approx(1.0)
    assert_allclose(n, [-1.0, 0.0], atol=1e-15)
    collinear_overlap = g.wall([0.5, 0.0], [3.0, 0.0], 0.0)
    d, *_ = dist1(s1, collinear_overlap)
    assert d == 0.0
    point_on_line_beyond = g.circle([1.5, 0.0], 0.0)
    d, *_ = dist1(point_on_line_beyond, s1)
    assert d == pytest.approx(0.5)
    # segment through a square without any vertex inside
    sq = g.rectangle([0.0, 0.0], 1.0, 1.0)
    d, *_ = dist1(g.wall([-2.0, 0.1], [2.0, 0.1], 0.0), sq)
    assert d == pytest.approx(-0.4)


def test_empty_inputs() -> None:
    d, pa, pb, n = g.polygon_distance(np.zeros((0, 4, 2)), np.zeros((0, 1, 2)))
    assert d.shape == (0,) and pa.shape == pb.shape == n.shape == (0, 2)
    m = g.footprint_clearance_matrix(np.zeros((0, 4, 2)), np.zeros((3, 4, 2)))
    assert m.shape == (0, 3)
    with pytest.raises(ValueError, match="same K"):
        g.polygon_distance(np.zeros((2, 4, 2)), np.zeros((3, 4, 2)))


# ---------------------------------------------------------------- constructors & Shapes


def test_polygon_validation() -> None:
    with pytest.raises(ValueError, match="not convex at vertex 2"):
        g.polygon(np.array([[0, 0], [2, 0], [1, 0.5], [2, 2], [0, 2]]))
    with pytest.raises(ValueError, match="at least 3 vertices"):
        g.polygon([[0, 0], [1, 0]])
    with pytest.raises(ValueError, match="finite"):
        g.polygon(np.array([[0, 0], [1, np.nan], [0, 1]]))
    with pytest.raises(ValueError, match="finite"):
        g.polygon(np.array([[0, 0], [1, np.inf], [0, 1]]))
    with pytest.raises(ValueError, match="zero area"):
        g.polygon([[0, 0], [1, 1], [2, 2]])
    with pytest.raises(ValueError, match="repeated vertex"):
        g.polygon([[0, 0], [1, 0], [1, 0], [0, 1]])
    with pytest.raises(ValueError, match="shape"):
        g.polygon([0, 1, 2])
    star = [[np.cos(t), np.sin(t)] for t in np.arange(5) * 4 * np.pi / 5]
    with pytest.raises(ValueError, match="not simple"):
        g.polygon(star)


def test_polygon_cw_is_reordered_ccw() -> None:
    cw = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]])
    p = g.polygon(cw)
    assert ShPolygon(p.vertices[0]).exterior.is_ccw
    assert_allclose(p.vertices[0], cw[::-1])
    ccw = cw[::-1].copy()
    assert_allclose(g.polygon(ccw).vertices[0], ccw)
    assert p.kind == ("polygon",)
    # collinear extra vertex on an edge is accepted
    g.polygon(np.array([[0, 0], [0.5, 0], [1, 0], [1, 1], [0, 1]]))


def test_constructor_validation() -> None:
    with pytest.raises(ValueError, match="radius"):
        g.circle([0, 0], -1.0)
    with pytest.raises(ValueError, match="2-vector"):
        g.circle([0, 0, 0], 1.0)
    with pytest.raises(ValueError, match="width"):
        g.rectangle([0, 0], 1.0, -0.1)
    with pytest.raises(ValueError, match="thickness"):
        g.wall([0, 0], [1, 0], np.nan)
    with pytest.raises(ValueError, match="unknown shape kind"):
        g.Shapes(np.zeros((1, 1, 2)), np.zeros(1), ("blob",))
    with pytest.raises(ValueError, match="radius must have shape"):
        g.Shapes(np.zeros((2, 1, 2)), np.zeros(1), ("circle", "circle"))


def test_shapes_concat_padding_centroid_bounds() -> None:
    s = g.concat(
        g.circle([1.0, 2.0], 0.5),
        g.rectangle([0.0, 0.0], 2.0, 1.0, np.pi / 2),
        g.wall([0.0, 0.0], [4.0, 0.0], 0.2),
        g.polygon([[0, 0], [3, 0], [0, 3]]),
    )
    assert len(s) == 4
    assert s.vertices.shape == (4, 4, 2)
    assert s.kind == ("circle", "rectangle", "wall", "polygon")
    assert_allclose(s.vertices[0], np.tile([1.0, 2.0], (4, 1)))
    assert_allclose(s.vertices[2], [[0, 0], [4, 0], [4, 0], [4, 0]])
    assert_allclose(s.centroid, [[1, 2], [0, 0], [2, 0], [1, 1]], atol=1e-15)
    assert_allclose(
        s.bounds(),
        np.array([[0.5, 1.5, 1.5, 2.5], [-0.5, -1, 0.5, 1], [-0.1, -0.1, 4.1, 0.1], [0, 0, 3, 3]]),
        atol=1e-15,
    )
    assert s.radius.tolist() == [0.5, 0.0, 0.1, 0.0]
    sub = s[[2, 0]]
    assert sub.kind == ("wall", "circle") and sub.vertices.shape == (2, 4, 2)
    assert s[1].kind == ("rectangle",)
    with pytest.raises(ValueError):
        s.vertices[0, 0, 0] = 1.0  # read-only
    e = g.concat()
    assert len(e) == 0 and e.vertices.shape == (0, 1, 2) and e.kind == ()
    assert g.empty_shapes().bounds().shape == (0, 4)
    assert len(g.concat(e, g.circle([0, 0], 1))) == 1
    # padding never changes a distance
    c, *_ = g.clearance(s.vertices, s.radius, s.vertices[::-1], s.radius[::-1])
    for k in range(4):
        c1, *_ = clear1(s[k], s[3 - k])
        assert c[k] == pytest.approx(c1, abs=1e-15)


def test_pairwise_clearance_and_overlaps() -> None:
    robots = g.rect_vertices(np.array([[0.0, 0.0], [1.0, 0.0]]), np.zeros(2), 0.3, 0.3)
    obstacles = g.concat(g.circle([0.0, 0.5], 0.1), g.wall([1.0, -1.0], [1.0, 1.0], 0.1))
    c, n, pa, pb = g.pairwise_clearance((robots, 0.0), obstacles, [0, 1, 0], [0, 1, 1])
    assert_allclose(c, [0.5 - 0.15 - 0.1, -0.15 - 0.05, 1.0 - 0.15 - 0.05], atol=1e-15)
    assert g.overlaps(c).tolist() == [False, True, False]
    assert g.overlaps(np.array([0.0, 1e-3]), tol=1e-2).tolist() == [True, True]
    m = g.footprint_clearance_matrix(robots, obstacles.vertices, 0.0, obstacles.radius)
    assert m.shape == (2, 2)
    assert_allclose(m[[0, 1, 0], [0, 1, 1]], c, atol=1e-15)
