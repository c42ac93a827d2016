"""Compiled safety rows and ORCA rows (rules.safety_rows, rules.orca) against hand values
and against the numpy references in safety, reciprocal and ReferenceController."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from formation_control.model import RobotParams, preset
from formation_control.rules import orca, safety_rows
from numpy_ref import reciprocal, safety
from numpy_ref.neighbours import neighbour_pairs
from reference_controller import BodyPairs, ReferenceController

ATOL = 1e-9
PROP = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
E2 = np.zeros((0, 2))
EI = np.zeros(0, np.intp)


def _same_rows(got: tuple, want: tuple) -> None:
    assert_array_equal(got[0], want[0])
    assert got[0].dtype == np.intp
    assert got[1].shape == want[1].shape and got[2].shape == want[2].shape
    assert_allclose(got[1], want[1], rtol=0, atol=ATOL)
    assert_allclose(got[2], want[2], rtol=0, atol=ATOL)


def _units(rng: np.random.Generator, k: int) -> np.ndarray:
    ang = rng.uniform(-math.pi, math.pi, k)
    return np.stack([np.cos(ang), np.sin(ang)], axis=1)


def _random_pairs(rng: np.random.Generator, n: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    i, j = np.triu_indices(n, 1)
    pick = np.sort(rng.choice(len(i), size=min(k, len(i)), replace=False))
    return i[pick].astype(np.intp), j[pick].astype(np.intp)


# ------------------------------------------------------------------ approach cap
def test_approach_cap_hand_values() -> None:
    # room = 0.5 - 0.1 - 0.2 = 0.2 -> sqrt(2 * 1 * 0.2) = 0.63246; room < 0 -> 0
    got = safety_rows.approach_cap(np.array([0.5, 0.05]), 0.1, 1.0, np.array([0.2, 0.0]))
    assert_allclose(got, [math.sqrt(0.4), 0.0], rtol=0, atol=1e-12)


def test_approach_cap_matches_numpy() -> None:
    rng = np.random.default_rng(1)
    c, reach = rng.uniform(-0.2, 1.0, 200), rng.uniform(0, 0.3, 200)
    want = safety.approach_cap(c, 0.03, 0.75, reach)
    assert_allclose(safety_rows.approach_cap(c, 0.03, 0.75, reach), want, rtol=0, atol=ATOL)
    assert safety_rows.approach_cap(np.zeros(0), 0.0, 1.0, np.zeros(0)).shape == (0,)


# ------------------------------------------------------------------ constraints
def _hand_scene() -> dict:
    return dict(
        xy=np.array([[0.0, 0.0], [1.0, 0.0]]),
        heading=np.array([[1.0, 0.0], [-1.0, 0.0]]),
        vel=np.array([[0.2, 0.0], [0.0, 0.0]]),
        omega=np.zeros(2),
    )


def test_constraints_hand_values() -> None:
    s = _hand_scene()
    # pair (0, 1): clear 0.4, normal (-1, 0) from 1's body towards 0's, lever 0.1.
    # i = 0: r = (0.15 + 0.1, 0); 1 still, so closing = 0 - (0.2 * -1) = 0.2, reach
    #   2 * 0.05 * 0.2 = 0.02, cap = sqrt(2 * (0.5 * 2) * (0.4 - 0 - 0.02)) = sqrt(0.76);
    #   a = (-(h . n), -(r x n)) = (1, 0).
    # j = 1: n = (1, 0), other 0 approaches at 0.2: same cap; h = (-1, 0) -> a = (1, 0).
    # obstacle of robot 0: clear 0.3, normal (0, 1), point (0.15, -0.15): r = (0.25,
    #   -0.15), closing max(-(0.2 * 0), 0) = 0, cap = sqrt(2 * 2 * (0.3 - 0.06)) =
    #   sqrt(0.96), a = (0, -(0.25 * 1 - (-0.15) * 0)) = (0, -0.25); robot 1's at 0.9 is
    #   beyond reach. Extra contact of robot 1 at 0.1, normal (1, 0), point (0.85, 0):
    #   r = (-0.25, 0), closing 0, cap sqrt(4 * 0.04) = 0.4, a = (1, 0); one at 0.6: none.
    pair = (np.array([0]), np.array([1]), np.array([0.4]), np.array([[-1.0, 0.0]]))
    pts = (np.array([[0.15, 0.0]]), np.array([[0.85, 0.0]]))
    obs = (np.array([[0.3], [0.9]]), np.array([[[0.0, 1.0]], [[0.0, 1.0]]]))
    obs_pa = np.array([[[0.15, -0.15]], [[0.85, -0.15]]])
    extra = (
        np.array([1, 1]),
        np.array([0.1, 0.6]),
        np.array([[1.0, 0.0], [1.0, 0.0]]),
        np.array([[0.85, 0.0], [0.85, 0.0]]),
    )
    scalars = (2.0, 0.0, 0.06, 0.05, 0.1, 0.5, 0.5)
    who, a, b = safety_rows.constraints(*s.values(), *pair, *pts, *obs, obs_pa, *scalars, *extra)
    assert_array_equal(who, [0, 1, 0, 1])
    assert_allclose(a, [[1, 0], [1, 0], [0, -0.25], [1, 0]], rtol=0, atol=1e-12)
    assert_allclose(b, [math.sqrt(0.76)] * 2 + [math.sqrt(0.96), 0.4], rtol=0, atol=1e-12)


def _constraint_inputs(rng: np.random.Generator, n: int, k: int, m: int, e: int) -> tuple:
    xy = rng.uniform(-2, 2, (n, 2))
    heading = _units(rng, n)
    vel = rng.uniform(-0.5, 0.5, (n, 2))
    omega = rng.uniform(-3, 3, n)
    i, j = _random_pairs(rng, n, k)
    kk = len(i)
    pair = (
        i,
        j,
        rng.uniform(-0.05, 0.8, kk),
        _units(rng, kk),
        xy[i] + rng.uniform(-0.2, 0.2, (kk, 2)),
        xy[j] + rng.uniform(-0.2, 0.2, (kk, 2)),
    )
    obs = (
        rng.uniform(-0.05, 0.8, (n, m)),
        _units(rng, n * m).reshape(n, m, 2),
        xy[:, None, :] + rng.uniform(-0.2, 0.2, (n, m, 2)),
    )
    ew = rng.integers(0, n, e).astype(np.intp)
    extra = (
        ew,
        rng.uniform(-0.05, 0.8, e),
        _units(rng, e),
        xy[ew] + rng.uniform(-0.2, 0.2, (e, 2)),
    )
    return (xy, heading, vel, omega), pair, obs, extra


@pytest.mark.parametrize(
    ("n", "k", "m", "e"), [(6, 10, 3, 8), (6, 0, 0, 0), (5, 7, 0, 0), (4, 0, 2, 0), (9, 20, 0, 12)]
)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_constraints_match_numpy(n: int, k: int, m: int, e: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    st_, pair, obs, extra = _constraint_inputs(rng, n, k, m, e)
    scal = (1.5 * 0.5, 0.03, 0.06, 0.05)
    lever, r_rob, r_obs = 0.1, 0.5, 0.3
    want = safety.constraints(
        *st_, *pair, *obs, *scal, lever=lever, reach_robot=r_rob, reach_obstacle=r_obs,
        obs_extra=extra if e else None,
    )  # fmt: skip
    got = safety_rows.constraints(*st_, *pair, *obs, *scal, lever, r_rob, r_obs, *extra)
    _same_rows(got, want)


def test_constraints_coincident_and_equal_rows() -> None:
    # every contact at the same point with the same normal: equal rows, order decides
    n = 4
    xy = np.zeros((n, 2))
    heading = np.tile([[1.0, 0.0]], (n, 1))
    i, j = np.triu_indices(n, 1)
    k = len(i)
    nrm = np.tile([[0.0, 1.0]], (k, 1))
    pair = (
        i.astype(np.intp),
        j.astype(np.intp),
        np.zeros(k),
        nrm,
        np.zeros((k, 2)),
        np.zeros((k, 2)),
    )
    obs = (np.zeros((n, 2)), np.tile([0.0, 1.0], (n, 2, 1)), np.zeros((n, 2, 2)))
    extra = (
        np.arange(n, dtype=np.intp),
        np.zeros(n),
        np.tile([[0.0, 1.0]], (n, 1)),
        np.zeros((n, 2)),
    )
    st_ = (xy, heading, np.zeros((n, 2)), np.zeros(n))
    want = safety.constraints(*st_, *pair, *obs, 1.0, 0.01, 0.06, 0.05, obs_extra=extra)
    got = safety_rows.constraints(*st_, *pair, *obs, 1.0, 0.01, 0.06, 0.05, 0.0, 0.5, 0.5, *extra)
    _same_rows(got, want)


# ------------------------------------------------------------------ wheel box
def test_wheel_box_hand_values() -> None:
    # room = 1.5 * 0.05 = 0.075, D / 2 = 0.125. Left 0.5: v_L <= 0.575, -v_L <= -0.425;
    # right -0.2: v_R <= -0.125, -v_R <= 0.275; |v| <= 0.5. Left 0.58: v_L <= 0.6 (cap).
    a, b = safety_rows.wheel_box(
        np.array([0.5, 0.58]), np.array([-0.2, 0.0]), 0.5, 0.6, 1.5, 0.25, 0.05
    )
    assert_allclose(a[0], [[1, -0.125], [-1, 0.125], [1, 0.125], [-1, -0.125], [1, 0], [-1, 0]])
    assert_allclose(b[0], [0.575, -0.425, -0.125, 0.275, 0.5, 0.5], rtol=0, atol=1e-12)
    assert b[1, 0] == 0.6


def test_wheel_box_matches_numpy() -> None:
    rng = np.random.default_rng(3)
    for n in (0, 1, 17):
        left, right = rng.uniform(-0.7, 0.7, n), rng.uniform(-0.7, 0.7, n)
        want = safety.wheel_box(left, right, 0.5, 0.6, 1.5, 0.25, 0.05)
        got = safety_rows.wheel_box(left, right, 0.5, 0.6, 1.5, 0.25, 0.05)
        for g, w in zip(got, want, strict=True):
            assert g.shape == w.shape
            assert_allclose(g, w, rtol=0, atol=ATOL)


# ------------------------------------------------------------------ crowd rows
def _controller(n: int, group: np.ndarray | None) -> ReferenceController:
    grp = np.zeros(0, np.intp) if group is None else group
    return ReferenceController(preset("default"), RobotParams(), np.zeros((n, 2)), grp)


def _crowd(fc: ReferenceController, bp: BodyPairs, n: int, rows: tuple) -> tuple:
    group = fc.group if len(fc.group) else np.zeros(n, np.intp)
    crowd = fc.params.crowd
    return safety_rows.crowd_rows(
        bp.i, bp.j, bp.clear, group, n, *rows, crowd.reach, crowd.count,
        crowd.turn, crowd.speed, fc.robot.half_diagonal, fc.params.dynamics.lever_arm,
    )  # fmt: skip


def test_crowd_rows_hand_values() -> None:
    # groups 0, 1, 1, 2. Within 0.15 m and of other formations: (0, 1) and (0, 2); (1, 2)
    # share a formation, (2, 3) is 0.2 m apart. Counts 2, 1, 1, 0: robot 0 is in a crowd
    # (4 rows at crowd.speed 0.08), robots 1 and 2 get the turning cap (2 rows at 0.30),
    # r = 0.5 hypot(0.3, 0.3) + 0.1 = 0.31213 m; after the existing row of robot 3.
    n = 4
    fc = _controller(n, np.array([0, 1, 1, 2], np.intp))
    bp = BodyPairs(
        np.array([0, 0, 1, 2]), np.array([1, 2, 2, 3]), np.array([0.1, 0.05, 0.1, 0.2]), E2, E2, E2
    )
    who, a, b = _crowd(fc, bp, n, (np.array([3], np.intp), np.array([[1.0, 2.0]]), np.array([0.7])))
    r = 0.5 * math.hypot(0.3, 0.3) + 0.1
    assert_array_equal(who, [3, 1, 1, 2, 2, 0, 0, 0, 0])
    turn = [[0, r], [0, -r]]
    assert_allclose(a, [[1, 2], *turn, *turn, [1, 0], [-1, 0], *turn], rtol=0, atol=1e-12)
    assert_allclose(b, [0.7, 0.3, 0.3, 0.3, 0.3, 0.08, 0.08, 0.08, 0.08], rtol=0, atol=1e-12)


@pytest.mark.parametrize("groups", ["one", "empty", "many", "pairs"])
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_crowd_rows_match_numpy(groups: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 12
    group = {
        "one": np.zeros(n, np.intp),
        "empty": None,
        "many": np.arange(n, dtype=np.intp),
        "pairs": rng.integers(0, 3, n).astype(np.intp),
    }[groups]
    fc = _controller(n, group)
    k = 0 if seed == 3 else 30
    i, j = _random_pairs(rng, n, k)
    bp = BodyPairs(i, j, rng.uniform(0.0, 0.3, len(i)), E2, E2, E2)
    r0 = rng.integers(0, 3)
    rows = (rng.integers(0, n, r0).astype(np.intp), rng.normal(size=(r0, 2)), rng.uniform(0, 1, r0))
    want = fc._crowd_rows(bp, n, *rows)
    _same_rows(_crowd(fc, bp, n, rows), want)


# ------------------------------------------------------------------ ORCA half-planes
def test_orca_half_planes_hand_values() -> None:
    # head-on (test_reciprocal): p = (1, 0), v_rel = v_i = (0.2, 0), R = 0.5, tau = 2:
    #   cut-off circle, point (0.225, 0), normal (-1, 0).
    # leg: p = (1, 0), v_rel = v_i = (0, 1), R = 0.6, tau = 2: w = (-0.5, 1), w . p = -0.5
    #   but 0.25 < 0.36 * 1.25, so a leg; leg = sqrt(1 - 0.36) = 0.8, p x w = 1 > 0: left,
    #   direction (0.8, 0.6); u = 0.6 (0.8, 0.6) - (0, 1) = (0.48, -0.64); point = (0, 1)
    #   + u / 2 = (0.24, 0.68); normal (-0.6, 0.8).
    point, normal = orca.orca_half_planes(
        np.array([[1.0, 0.0], [1.0, 0.0]]),
        np.array([[0.2, 0.0], [0.0, 1.0]]),
        np.array([[0.2, 0.0], [0.0, 1.0]]),
        0.5,
        2.0,
    )
    assert_allclose(point[0], [0.225, 0.0], atol=1e-12)
    assert_allclose(normal[0], [-1.0, 0.0], atol=1e-12)
    point, normal = orca.orca_half_planes(
        np.array([[1.0, 0.0]]), np.array([[0.0, 1.0]]), np.array([[0.0, 1.0]]), 0.6, 2.0
    )
    assert_allclose(point[0], [0.24, 0.68], atol=1e-12)
    assert_allclose(normal[0], [-0.6, 0.8], atol=1e-12)


def test_velocity_rows_hand_values() -> None:
    # point (0.24, 0.68), normal (-0.6, 0.8), heading (1, 0), lever 0.1: a = (0.6,
    # -0.1 * 0.8) = (0.6, -0.08), b = -(-0.6 * 0.24 + 0.8 * 0.68) = -0.4
    a, b = orca.velocity_rows(
        np.array([[0.24, 0.68]]), np.array([[-0.6, 0.8]]), np.array([[1.0, 0.0]]), 0.1
    )
    assert_allclose(a, [[0.6, -0.08]], rtol=0, atol=1e-12)
    assert_allclose(b, [-0.4], rtol=0, atol=1e-12)


finite = st.floats(-3.0, 3.0, allow_nan=False)


@PROP
@given(
    st.lists(st.tuples(*[finite] * 6), min_size=0, max_size=8),
    st.floats(0.05, 1.0),
    st.floats(0.1, 5.0),
)
def test_orca_half_planes_match_numpy(rows: list, radius: float, horizon: float) -> None:
    arr = np.array(rows, dtype=float).reshape(-1, 6)
    args = (arr[:, 0:2].copy(), arr[:, 2:4].copy(), arr[:, 4:6].copy(), radius, horizon)
    for g, w in zip(orca.orca_half_planes(*args), reciprocal.orca_half_planes(*args), strict=True):
        assert_allclose(g, w, rtol=0, atol=ATOL)


def test_orca_and_rows_match_numpy_random() -> None:
    rng = np.random.default_rng(4)
    k = 300
    rel = rng.uniform(-2, 2, (k, 2))
    rel[:5] = 0.0  # vanishing relative position and velocity: floored, no NaN
    rv = rng.uniform(-1, 1, (k, 2))
    rv[:3] = 0.0
    v = rng.uniform(-0.5, 0.5, (k, 2))
    got = orca.orca_half_planes(rel, rv, v, 0.5, 2.0)
    want = reciprocal.orca_half_planes(rel, rv, v, 0.5, 2.0)
    for g, w in zip(got, want, strict=True):
        assert np.all(np.isfinite(g))
        assert_allclose(g, w, rtol=0, atol=ATOL)
    h = _units(rng, k)
    for g, w in zip(
        orca.velocity_rows(*got, h, 0.1), reciprocal.velocity_rows(*want, h, 0.1), strict=True
    ):
        assert_allclose(g, w, rtol=0, atol=ATOL)


def test_reciprocal_rows_hand_and_overlap() -> None:
    # robots 0 and 1 at 0.3 m overlap (R = 0.5): no rows; 0 and 2 at 1 m, still: rows
    # for 0 then 2, each the head-on cut-off: point = 0.5 (R / tau - |p| / tau) (-p / |p|)
    # = 0.5 * (0.25 - 0.5) (-1, 0) = (0.125, 0) for robot 0 with normal (-1, 0): heading
    # (1, 0) -> a = (1, 0), b = -(-0.125) = 0.125 (it may drive forward at 0.125 m/s).
    xy = np.array([[0.0, 0.0], [0.3, 0.0], [1.0, 0.0]])
    heading = np.array([[1.0, 0.0], [1.0, 0.0], [-1.0, 0.0]])
    who, a, b = orca.reciprocal_rows(
        xy, np.zeros((3, 2)), heading, np.array([0, 0]), np.array([1, 2]), 0.5, 2.0, 0.1
    )
    assert_array_equal(who, [0, 2])
    assert_allclose(a, [[1.0, 0.0], [1.0, 0.0]], rtol=0, atol=1e-12)
    assert_allclose(b, [0.125, 0.125], rtol=0, atol=1e-12)
    e = orca.reciprocal_rows(xy, np.zeros((3, 2)), heading, EI, EI, 0.5, 2.0, 0.1)
    assert e[0].shape == (0,) and e[1].shape == (0, 2) and e[2].shape == (0,)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_reciprocal_rows_match_numpy(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 30
    xy = rng.uniform(0, 3, (n, 2))
    xy[1] = xy[0]  # coincident: overlapping, no row
    vel, heading = rng.uniform(-0.5, 0.5, (n, 2)), _units(rng, n)
    i, j = neighbour_pairs(xy, 1.5)
    args = (xy, vel, heading, i, j, 0.47, 2.0, 0.1)
    _same_rows(orca.reciprocal_rows(*args), reciprocal.reciprocal_rows(*args))


@pytest.mark.parametrize("seed", [0, 1])
def test_reciprocal_rows_of_j_are_js_own_half_planes_to_the_last_bit(seed: int) -> None:
    # the rows compute one half-change per pair and give j its exact negation: j's rows
    # must equal, bit for bit, j's own ORCA half-plane (relative position x_i - x_j)
    rng = np.random.default_rng(seed)
    n = 40
    xy = rng.uniform(0, 3, (n, 2))
    vel, heading = rng.uniform(-0.5, 0.5, (n, 2)), _units(rng, n)
    i, j = neighbour_pairs(xy, 1.5)
    radius, horizon, lever = 0.47, 2.0, 0.1
    who, a, b = orca.reciprocal_rows(xy, vel, heading, i, j, radius, horizon, lever)
    apart = np.sum((xy[j] - xy[i]) ** 2, axis=1) > radius * radius
    half = int(apart.sum())
    assert half > 20 and who.shape == (2 * half,)
    for row, (me, other) in enumerate(zip(i[apart], j[apart], strict=True)):
        for at, (p, q) in ((row, (me, other)), (half + row, (other, me))):
            ptx, pty, nx, ny = orca.orca_half_plane(
                xy[q, 0] - xy[p, 0],
                xy[q, 1] - xy[p, 1],
                vel[p, 0] - vel[q, 0],
                vel[p, 1] - vel[q, 1],
                vel[p, 0],
                vel[p, 1],
                radius,
                horizon,
            )
            want = orca.velocity_row(ptx, pty, nx, ny, heading[p, 0], heading[p, 1], lever)
            assert who[at] == p
            assert (a[at, 0], a[at, 1], b[at]) == want


# ------------------------------------------------------------------ pair selection
def _select(
    fc: ReferenceController,
    xy: np.ndarray,
    vel: np.ndarray,
    heading: np.ndarray,
    slot_xy: np.ndarray,
) -> tuple:
    n = xy.shape[0]
    i, j = neighbour_pairs(xy, fc.params.neighbours.P)
    group = fc.group if len(fc.group) else np.zeros(n, np.intp)
    rp = fc.params.reciprocal
    got = orca.reciprocal(
        xy, vel, heading, i, j, slot_xy, group, rp.horizon,
        fc.params.dynamics.lever_arm, fc.robot.half_diagonal, rp.astray, rp.neighbours,
        rp.margin,
    )  # fmt: skip
    want = fc._reciprocal(xy, vel, heading, i, j, slot_xy)
    if want is None:
        want = (EI, E2, np.zeros(0))
    return got, want


def test_reciprocal_selection_hand_values() -> None:
    # robot 0 (formation 0) at the origin, robots 1-3 (formation 1) at 1.0, 0.8 and 1.2 m
    # along x, robot 4 (formation 0) 1.4 m along y. With 2 nearest: pairs (0, 1), (0, 2),
    # (0, 3) all have i = 0 and rank 1, 0, 2 there; (0, 3) is kept anyway, being the only
    # pair with j = 3 (numpy ranks the pairs sharing i and those sharing j separately).
    # Pairs (1, 4), (2, 4), (3, 4) cross formations: in the j = 4 ranking, with
    # distances sqrt(1 + 1.96), sqrt(0.64 + 1.96), sqrt(1.44 + 1.96), (3, 4) ranks 2 but
    # ranks 0 among i = 3. (0, 4) shares formation 0 and neither is astray: no pair.
    # Slots at the robots: nobody astray. Every kept pair is apart (R = 0.464 m).
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [0.8, 0.0], [1.2, 0.0], [0.0, 1.4]])
    n = len(xy)
    fc = ReferenceController(
        preset("default").replace(**{"neighbours.P": 1.9, "reciprocal.neighbours": 2}),
        RobotParams(),
        np.zeros((n, 2)),
        np.array([0, 1, 1, 1, 0], np.intp),
    )
    vel, heading = np.zeros((n, 2)), np.tile([[1.0, 0.0]], (n, 1))
    got, want = _select(fc, xy, vel, heading, xy.copy())
    _same_rows(got, want)
    i, j = neighbour_pairs(xy, 1.9)
    kept = [(0, 1), (0, 2), (0, 3), (1, 4), (2, 4), (3, 4)]
    ki = np.array([p[0] for p in kept])
    kj = np.array([p[1] for p in kept])
    assert set(zip(i.tolist(), j.tolist(), strict=True)) >= set(kept)
    radius = 2.0 * (fc.robot.half_diagonal + fc.params.reciprocal.margin)
    _same_rows(got, reciprocal.reciprocal_rows(xy, vel, heading, ki, kj, radius, 2.0, 0.1))
    # robot 4 astray: (0, 4) is met too
    slots = xy.copy()
    slots[4] += (0.3, 0.0)
    got, _ = _select(fc, xy, vel, heading, slots)
    assert 8 < len(got[0])


@pytest.mark.parametrize("layout", ["one", "empty", "many", "three", "grid"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_reciprocal_selection_matches_numpy(layout: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 40
    if layout == "grid":  # equal distances everywhere: ties resolved by pair order
        g = np.arange(7) * 0.5
        xy = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)[:n]
    else:
        xy = rng.uniform(0, 2.5, (n, 2))
        xy[3] = xy[2]  # coincident robots
    group = {
        "one": np.zeros(n, np.intp),
        "empty": None,
        "many": np.arange(n, dtype=np.intp),
        "three": rng.integers(0, 3, n).astype(np.intp),
        "grid": (np.arange(n) % 2).astype(np.intp),
    }[layout]
    fc = _controller(n, group)
    vel, heading = rng.uniform(-0.5, 0.5, (n, 2)), _units(rng, n)
    slot_xy = xy + rng.uniform(-0.3, 0.3, (n, 2)) * (rng.uniform(size=(n, 1)) < 0.3)
    got, want = _select(fc, xy, vel, heading, slot_xy)
    _same_rows(got, want)


def test_reciprocal_selection_off_and_empty() -> None:
    n = 6
    rng = np.random.default_rng(5)
    xy = rng.uniform(0, 1, (n, 2))
    vel, heading = np.zeros((n, 2)), _units(rng, n)
    # one formation, nobody astray: numpy returns None, compiled rows are empty
    got, want = _select(_controller(n, None), xy, vel, heading, xy.copy())
    assert len(want[0]) == 0
    _same_rows(got, want)
    # horizon 0 (off) and no pairs at all
    fc = ReferenceController(
        preset("default").replace(**{"reciprocal.horizon": 0.0}),
        RobotParams(),
        np.zeros((n, 2)),
        np.arange(n, dtype=np.intp),
    )
    assert fc._reciprocal(xy, vel, heading, *neighbour_pairs(xy, 2.1), xy) is None
    got, _ = _select(fc, xy, vel, heading, xy.copy())
    assert got[0].shape == (0,) and got[1].shape == (0, 2)
    far = np.arange(n)[:, None] * np.array([[10.0, 0.0]])
    got, want = _select(_controller(n, np.arange(n, dtype=np.intp)), far, vel, heading, far)
    _same_rows(got, want)
