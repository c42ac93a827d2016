"""Tests for the virtual leader (reference.PolylineLeader, slot_targets), the formation
shapes (formation) and the neighbour search (neighbours)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from formation_control import formation
from formation_control.formation.leader import PolylineLeader, slot_targets
from numpy_ref import neighbours

PROP = settings(max_examples=60, deadline=None)


def straight(**kw: object) -> PolylineLeader:
    return PolylineLeader([[0.0, 0.0], [10.0, 0.0]], speed=0.5, accel=0.1, **kw)  # type: ignore[arg-type]


# ============================================================ PolylineLeader: straight path
#
# 10 m along +x, cruise 0.5 m/s, ramps of 0.1 m/s^2: ramp time 0.5 / 0.1 = 5 s over
# 0.5 * 0.1 * 5^2 = 1.25 m; cruise (10 - 2 * 1.25) / 0.5 = 15 s; stop at t = 25 s.


@pytest.mark.parametrize(
    ("t", "s", "speed", "accel"),
    [
        (0.0, 0.0, 0.0, 0.0),  # at rest before it starts
        (2.0, 0.5 * 0.1 * 2.0**2, 0.2, 0.1),  # ramp: s = a t^2 / 2 = 0.2, v = a t
        (5.0, 1.25, 0.5, 0.0),  # end of the ramp
        (7.0, 1.25 + 0.5 * 2.0, 0.5, 0.0),  # cruise: 2.25 m
        (20.0, 1.25 + 7.5, 0.5, -0.1),  # start of the ramp down
        (22.0, 1.25 + 7.5 + 0.5 * 2 - 0.5 * 0.1 * 4, 0.3, -0.1),  # 9.55 m, 0.3 m/s
        (25.0, 10.0, 0.0, 0.0),  # stopped on the last waypoint
        (40.0, 10.0, 0.0, 0.0),
    ],
)
def test_straight_path_profile(t: float, s: float, speed: float, accel: float) -> None:
    sample = straight().sample(t)
    assert_allclose(sample.xy, [[s, 0.0]], atol=1e-12)
    assert_allclose(sample.speed, [speed], atol=1e-12)
    assert_allclose(sample.accel, [accel], atol=1e-12)
    assert_allclose(sample.heading, [0.0], atol=0)
    assert_allclose(sample.curvature, [0.0], atol=0)


def test_straight_path_duration_and_length() -> None:
    ld = straight()
    assert_allclose(ld.length, 10.0, atol=1e-12)
    assert_allclose(ld.duration, 25.0, atol=1e-12)
    # keep going (no stop at the end): 5 s ramp + (10 - 1.25) / 0.5 = 17.5 s cruise
    assert_allclose(straight(stop_at_end=False).duration, 22.5, atol=1e-12)


def test_start_time_waits_then_ramps_from_rest() -> None:
    ld = straight(start_time=3.0)
    for t in (0.0, 1.0, 2.999):
        sm = ld.sample(t)
        assert_allclose(sm.xy, [[0.0, 0.0]], atol=0)
        assert sm.speed[0] == 0.0 and sm.accel[0] == 0.0
    # 2 s after the start: s = 0.05 * 4 = 0.2 m, v = 0.2 m/s
    sm = ld.sample(5.0)
    assert_allclose(sm.xy, [[0.2, 0.0]], atol=1e-12)
    assert_allclose(sm.speed, [0.2], atol=1e-12)
    assert_allclose(ld.duration, 28.0, atol=1e-12)


def test_short_path_triangular_profile() -> None:
    # 0.9 m at accel 0.1: no room to reach 0.5 m/s; peak at sqrt(0.9 / 0.1) = 3 s, 0.3 m/s
    ld = PolylineLeader([[0, 0], [0, 0.9]], speed=0.5, accel=0.1)
    assert_allclose(ld.duration, 6.0, atol=1e-12)
    sm = ld.sample(3.0)
    assert_allclose(sm.speed, [0.3], atol=1e-9)
    assert_allclose(sm.xy, [[0.0, 0.45]], atol=1e-9)
    assert_allclose(sm.heading, [math.pi / 2], atol=1e-15)
    assert_allclose(ld.sample(6.5).xy, [[0.0, 0.9]], atol=1e-12)


def test_sample_vectorised_over_times() -> None:
    sm = straight().sample(np.array([2.0, 7.0, 30.0]))
    assert sm.xy.shape == (3, 2) and sm.speed.shape == (3,)
    assert_allclose(sm.xy[:, 0], [0.2, 2.25, 10.0], atol=1e-12)


# ========================================================== PolylineLeader: rounded corners


def corner() -> PolylineLeader:
    # a left turn of 90 degrees at (4, 0), rounded with r = 0.5: the arc runs from (3.5, 0)
    # to (4, 0.5) around the centre (3.5, 0.5); length 3.5 + pi/4 + 3.5
    return PolylineLeader([[0, 0], [4, 0], [4, 4]], speed=0.5, accel=0.1, turn_radius=0.5)


def test_corner_geometry() -> None:
    ld = corner()
    assert_allclose(ld.length, 7.0 + 0.5 * math.pi / 2, atol=1e-12)
    # middle of the arc: s = 3.5 + pi/8; cruising since s > 1.25 -> t = 5 + (s - 1.25) / 0.5
    s_mid = 3.5 + 0.5 * math.pi / 4
    sm = ld.sample(5.0 + (s_mid - 1.25) / 0.5)
    r = 0.5 / math.sqrt(2)
    assert_allclose(sm.xy, [[3.5 + r, 0.5 - r]], atol=1e-12)
    assert_allclose(sm.heading, [math.pi / 4], atol=1e-12)
    assert_allclose(sm.curvature, [2.0], atol=1e-12)  # 1 / r, positive: a left turn
    # on the second leg, straight up x = 4
    sm = ld.sample(ld.duration - 1.0)
    assert_allclose(sm.xy[0, 0], 4.0, atol=1e-12)
    assert_allclose(sm.heading, [math.pi / 2], atol=1e-12)


def heading_steps(ld: PolylineLeader, dt: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, ld.duration + 1.0, dt)
    sm = ld.sample(t)
    return np.abs(np.diff(np.unwrap(sm.heading))), np.linalg.norm(np.diff(sm.xy, axis=0), axis=1)


@pytest.mark.parametrize(
    "waypoints",
    [
        [[0, 0], [4, 0], [4, 4]],
        [[0, 0], [3, 0], [3, -3], [6, -3]],  # right then left
        [[0, 0], [1, 0], [1.2, 0.6], [0.4, 0.9], [2, 2]],  # short legs: radii shrink
        [[0, 0], [3, 0], [0, 0.5]],  # nearly a U-turn
    ],
)
def test_rounded_corners_keep_the_heading_continuous(waypoints: list[list[float]]) -> None:
    ld = PolylineLeader(waypoints, speed=0.5, accel=0.5, turn_radius=0.5)
    dt = 0.01
    dh, dxy = heading_steps(ld, dt)
    kmax = np.max(np.abs(ld.sample(np.arange(0, ld.duration, dt)).curvature))
    assert kmax > 0
    # |dpsi| <= kappa_max * v_max * dt in every step: no jump anywhere
    assert np.max(dh) <= kmax * 0.5 * dt + 1e-9
    assert np.max(dxy) <= 0.5 * dt + 1e-9  # and no jump of the position either


def test_sharp_corner_without_rounding_jumps() -> None:
    # turn_radius = 0: the heading jumps by the full 90 degrees (the check above would fail)
    ld = PolylineLeader([[0, 0], [4, 0], [4, 4]], speed=0.5, accel=0.1, turn_radius=0.0)
    dh, _ = heading_steps(ld, 0.01)
    assert_allclose(np.max(dh), math.pi / 2, atol=1e-9)


@pytest.mark.parametrize(
    ("waypoints", "match"),
    [
        ([[0, 0]], "at least two"),
        ([0, 1, 2], "at least two"),
        ([[0, 0, 0], [1, 1, 1]], "at least two"),
        ([[0, 0], [np.nan, 1]], "finite"),
        ([[0, 0], [np.inf, 1]], "finite"),
        ([[0, 0], [1, 1], [1, 1]], "points 1 and 2 coincide"),
        ([[0, 0], [0, 0]], "points 0 and 1 coincide"),
    ],
)
def test_invalid_waypoints_raise(waypoints: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        PolylineLeader(waypoints, speed=0.5)


@pytest.mark.parametrize(
    "kw",
    [
        {"speed": 0.0},
        {"speed": -1.0},
        {"speed": 0.5, "accel": 0.0},
        {"speed": 0.5, "turn_radius": -0.1},
    ],
)
def test_invalid_speed_accel_radius_raise(kw: dict[str, float]) -> None:
    with pytest.raises(ValueError, match="speed and accel must be > 0"):
        PolylineLeader([[0, 0], [1, 0]], **kw)


# ================================================================ slot_targets derivatives


def leaders() -> list[PolylineLeader]:
    return [
        PolylineLeader([[0, 0], [3, 0], [3, 3], [0, 4]], speed=0.4, accel=0.2, turn_radius=0.6),
        PolylineLeader([[5, 5], [2, 6]], speed=0.3, accel=0.1, start_time=1.0),
    ]


def smooth_times(lds, group, t, h):
    """Times where no leader's curvature or acceleration jumps within [t - h, t + h]."""
    keep = np.ones(len(t), dtype=bool)
    for ld in lds:
        a, b = ld.sample(t - h), ld.sample(t + h)
        keep &= (a.curvature == b.curvature) & (a.accel == b.accel)
    return t[keep]


def test_slot_targets_derivatives_match() -> None:
    lds = leaders()
    group = np.array([0, 0, 0, 1, 1], dtype=np.intp)
    offsets = np.vstack([formation.triangle(0.4), formation.line(2, 0.5)])
    h = 1e-5
    t_all = np.linspace(0.05, max(ld.duration for ld in lds) + 1.0, 700)
    times = smooth_times(lds, group, t_all, 2 * h)
    assert len(times) > 600  # only a few samples sit on a jump
    for t in times:
        lo, mid, hi = (slot_targets(lds, group, offsets, float(t + d)) for d in (-h, 0.0, h))
        assert_allclose((hi.xy - lo.xy) / (2 * h), mid.vel, atol=1e-7, err_msg=f"t={t}")
        assert_allclose((hi.vel - lo.vel) / (2 * h), mid.acc, atol=1e-5, err_msg=f"t={t}")
        assert_allclose(
            (np.unwrap(np.stack([lo.heading, hi.heading]), axis=0)[1] - lo.heading) / (2 * h),
            mid.rate,
            atol=1e-7,
        )


def test_slot_targets_rigid_formation() -> None:
    lds = leaders()
    group = np.zeros(3, dtype=np.intp)
    offsets = formation.triangle(0.4)
    for t in (0.0, 3.0, 9.0, 14.0, 30.0):
        sl = slot_targets(lds, group, offsets, t)
        ld = lds[0].sample(t)
        # the slots are the offsets rotated by the leader's heading around the leader
        c, s = math.cos(ld.heading[0]), math.sin(ld.heading[0])
        expected = ld.xy[0] + offsets @ np.array([[c, s], [-s, c]])
        assert_allclose(sl.xy, expected, atol=1e-12)
        assert_allclose(np.linalg.norm(sl.xy[0] - sl.xy[1]), 0.4, atol=1e-12)
        assert_allclose(sl.heading, ld.heading[0], atol=0)
        assert_allclose(sl.rate, ld.curvature[0] * ld.speed[0], atol=1e-15)


def test_slot_targets_on_an_arc_hand_values() -> None:
    # on the arc of `corner()` (kappa = 2, cruising at 0.5 m/s: psi_dot = 1 rad/s), a slot
    # 0.5 m to the leader's left sits on the arc's centre and does not move
    ld = corner()
    t = 5.0 + (3.5 + 0.5 * math.pi / 4 - 1.25) / 0.5
    sl = slot_targets([ld], np.zeros(1, dtype=np.intp), np.array([[0.0, 0.5]]), t)
    assert_allclose(sl.xy, [[3.5, 0.5]], atol=1e-12)
    assert_allclose(sl.vel, [[0.0, 0.0]], atol=1e-12)
    assert_allclose(sl.acc, [[0.0, 0.0]], atol=1e-12)
    assert_allclose(sl.rate, [1.0], atol=1e-12)
    # and one on the leader itself feels the centripetal s^2 kappa = 0.5 towards the centre
    sl = slot_targets([ld], np.zeros(1, dtype=np.intp), np.zeros((1, 2)), t)
    inward = np.array([3.5, 0.5]) - sl.xy[0]
    assert_allclose(sl.acc[0], 0.5 * inward / np.linalg.norm(inward), atol=1e-12)
    assert_allclose(np.linalg.norm(sl.vel), 0.5, atol=1e-12)


# ========================================================================= formation shapes


def pair_distances(pts: np.ndarray) -> np.ndarray:
    i, j = np.triu_indices(len(pts), 1)
    return np.linalg.norm(pts[i] - pts[j], axis=1)


def test_triangle_side_040() -> None:
    tri = formation.triangle(0.40)
    assert tri.shape == (3, 2)
    assert_allclose(pair_distances(tri), [0.40, 0.40, 0.40], atol=1e-15)
    # robots 1 and 2 in front at lateral +-0.20, robot 3 behind on the axis
    assert_allclose(tri[0, 1], 0.20, atol=1e-15)
    assert_allclose(tri[1, 1], -0.20, atol=1e-15)
    assert tri[2, 1] == 0.0
    assert tri[0, 0] == tri[1, 0] > 0 > tri[2, 0]
    # centroid at the leader: x = h/3 and -2h/3 with h = 0.4 sqrt(3)/2 = 0.34641
    assert_allclose(tri.mean(axis=0), [0.0, 0.0], atol=1e-15)
    assert_allclose(tri[2, 0], -2 / 3 * 0.4 * math.sqrt(3) / 2, atol=1e-15)
    i, j = np.triu_indices(3, 1)
    assert_allclose(formation.pair_rest_lengths(tri, i, j), 0.40, atol=1e-15)


def test_quadrilateral() -> None:
    q = formation.quadrilateral(0.80)
    assert q.shape == (5, 2)
    assert_allclose(np.abs(q[:4]), 0.40, atol=0)  # corners at (+-0.4, +-0.4)
    assert_allclose(q[4], [0.0, 0.0], atol=0)  # and one at the centre
    assert len({tuple(p) for p in q[:4]}) == 4
    sides = np.linalg.norm(q[:4] - np.roll(q[:4], -1, axis=0), axis=1)
    assert_allclose(sides, 0.80, atol=1e-15)
    assert_allclose(np.linalg.norm(q[:4], axis=1), 0.4 * math.sqrt(2), atol=1e-15)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 7])
def test_line_and_column(n: int) -> None:
    ln = formation.line(n, 0.40)
    assert ln.shape == (n, 2)
    assert np.all(ln[:, 0] == 0.0)  # abreast: across the heading
    assert_allclose(ln.mean(axis=0), [0.0, 0.0], atol=1e-15)  # centred on the leader
    assert_allclose(np.abs(np.diff(ln[:, 1])), 0.40, atol=1e-15)
    col = formation.column(n, 0.40)
    assert col.shape == (n, 2)
    assert np.all(col[:, 1] == 0.0)
    assert_allclose(col[:, 0], -0.40 * np.arange(n), atol=1e-15)  # the first at the leader


def test_line_values() -> None:
    # four abreast at 0.4 m: y = 0.6, 0.2, -0.2, -0.6 (robot 0 on the left)
    assert_allclose(formation.line(4, 0.4)[:, 1], [0.6, 0.2, -0.2, -0.6], atol=1e-15)


@pytest.mark.parametrize("n", [1, 2, 5, 6])
def test_wedge(n: int) -> None:
    w = formation.wedge(n, 0.40, 45.0)
    assert w.shape == (n, 2)
    assert_allclose(w[0], [0.0, 0.0], atol=0)  # the tip
    k = (np.arange(n) + 1) // 2
    # robot m sits k(m) * spacing from the tip, 45 degrees off the backward axis
    assert_allclose(np.linalg.norm(w, axis=1), 0.40 * k, atol=1e-15)
    assert np.all(w[:, 0] <= 0.0)  # opening backwards
    assert np.all(w[1::2, 1] > 0) and np.all(w[2::2, 1] < 0)  # alternating left/right
    assert_allclose(np.abs(w[1:, 1]), np.abs(w[1:, 0]), atol=1e-15)  # 45 degrees


@pytest.mark.parametrize("n", [3, 4, 6, 9])
def test_circle(n: int) -> None:
    c = formation.circle(n, 0.60)
    assert c.shape == (n, 2)
    assert_allclose(np.linalg.norm(c, axis=1), 0.60, atol=1e-15)
    gaps = np.linalg.norm(c - np.roll(c, -1, axis=0), axis=1)
    assert_allclose(gaps, 2 * 0.60 * math.sin(math.pi / n), atol=1e-15)
    assert_allclose(c.mean(axis=0), [0.0, 0.0], atol=1e-15)


def test_shapes_registry() -> None:
    assert set(formation.SHAPES) >= {
        "triangle",
        "quadrilateral",
        "line",
        "column",
        "wedge",
        "circle",
    }
    assert formation.SHAPES["line"](3).shape == (3, 2)


def test_custom_validation() -> None:
    ok = formation.custom([[0, 0], [1, 2.5]])
    assert ok.dtype == np.float64 and ok.shape == (2, 2)
    assert_allclose(ok, [[0, 0], [1, 2.5]])
    for bad in ([], [1, 2], [[1, 2, 3]], [[[1, 2]]]):
        with pytest.raises(ValueError, match=r"expected a list of \[x, y\] pairs"):
            formation.custom(bad)
    for bad in ([[0, np.nan]], [[np.inf, 0]]):
        with pytest.raises(ValueError, match="finite"):
            formation.custom(bad)


# ========================================================================= neighbour search


def same_pairs(a, b) -> bool:
    return bool(np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]))


@PROP
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(0, 60), radius=st.floats(0.05, 3.0))
def test_all_pairs_and_tree_pairs_agree(seed: int, n: int, radius: float) -> None:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-4, 4, (n, 2))
    if n >= 4:
        xy[n // 2 :] = xy[: n - n // 2]  # some exactly coincident points
    a, t = neighbours.all_pairs(xy, radius), neighbours.tree_pairs(xy, radius)
    assert same_pairs(a, t)
    assert a[0].dtype == np.intp and t[0].dtype == np.intp
    # pairs i < j, lexicographic, each once, exactly those with d < radius
    assert np.all(a[0] < a[1])
    assert np.all(np.diff(a[0] * (n + 1) + a[1]) > 0)
    d = np.linalg.norm(xy[:, None] - xy[None], axis=2)
    want = {(i, j) for i in range(n) for j in range(i + 1, n) if d[i, j] < radius}
    assert set(zip(a[0].tolist(), a[1].tolist(), strict=True)) == want


@PROP
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 40))
def test_pairs_exactly_at_distance_P_are_excluded(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    # an integer lattice of spacing P = 0.5 (exact in binary): lattice neighbours are at
    # exactly d = P and must not count; diagonal ones at P sqrt(2) neither
    xy = rng.integers(-4, 5, (n, 2)) * 0.5
    xy = np.unique(xy, axis=0)
    a, t = neighbours.all_pairs(xy, 0.5), neighbours.tree_pairs(xy, 0.5)
    assert len(a[0]) == 0 and same_pairs(a, t)
    # just above P all lattice neighbours count, the same for both methods
    a, t = neighbours.all_pairs(xy, 0.5000001), neighbours.tree_pairs(xy, 0.5000001)
    assert same_pairs(a, t)
    d = np.linalg.norm(xy[a[0]] - xy[a[1]], axis=1)
    assert_allclose(d, 0.5, atol=0)
    # points scattered on circles of radius P = 2.1 around random centres (d = P up to an ulp)
    c = rng.uniform(-5, 5, (n, 2))
    ang = rng.uniform(0, 2 * np.pi, n)
    pts = np.vstack([c, c + 2.1 * np.stack([np.cos(ang), np.sin(ang)], axis=1)])
    assert same_pairs(neighbours.all_pairs(pts, 2.1), neighbours.tree_pairs(pts, 2.1))


def test_neighbour_pairs_hand_values() -> None:
    xy = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.1], [0.0, 2.1]])
    i, j = neighbours.neighbour_pairs(xy, 2.1)
    # 0-1 and 2-3 at 2.0 (in); 1-2 and 0-3 at exactly P = 2.1 (out: d < P is strict);
    # the diagonals at 2.9 (out)
    assert list(zip(i.tolist(), j.tolist(), strict=True)) == [(0, 1), (2, 3)]


def test_neighbour_pairs_switches_to_the_tree_above_all_pairs_max(monkeypatch) -> None:
    calls: list[tuple[str, int]] = []
    real_all, real_tree = neighbours.all_pairs, neighbours.tree_pairs

    def spy_all(xy, r):
        calls.append(("all", len(xy)))
        return real_all(xy, r)

    def spy_tree(xy, r):
        calls.append(("tree", len(xy)))
        return real_tree(xy, r)

    monkeypatch.setattr(neighbours, "all_pairs", spy_all)
    monkeypatch.setattr(neighbours, "tree_pairs", spy_tree)
    limit = neighbours.ALL_PAIRS_MAX
    rng = np.random.default_rng(0)
    results = {}
    for n in (limit, limit + 1):
        xy = rng.uniform(0, 30, (n, 2))
        results[n] = (xy, neighbours.neighbour_pairs(xy, 2.1))
    assert calls == [("all", limit), ("tree", limit + 1)]
    # whichever method ran, the answer is the same as the other one's
    for xy, got in results.values():
        assert same_pairs(got, real_all(xy, 2.1)) and same_pairs(got, real_tree(xy, 2.1))
        assert len(got[0]) > 0


def test_neighbour_pairs_empty_and_single() -> None:
    for n in (0, 1):
        i, j = neighbours.neighbour_pairs(np.zeros((n, 2)), 2.1)
        assert len(i) == len(j) == 0
        i, j = neighbours.tree_pairs(np.zeros((n, 2)), 2.1)
        assert len(i) == len(j) == 0
