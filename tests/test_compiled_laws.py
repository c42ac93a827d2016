"""The compiled laws (formation_control.laws, eqs. 1-10) against hand values and against
their numpy counterparts in forces / dynamics / conflict / ReferenceController, at 1e-9."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from formation_control.laws import attraction as A
from formation_control.laws import conflict as C
from formation_control.laws import dynamics as D
from formation_control.laws import neighbours as NB
from formation_control.laws import obstacles as O
from formation_control.laws import resultant as R
from formation_control.model import RobotParams
from numpy_ref import conflict, dynamics, forces
from reference_controller import ReferenceController

PROP = settings(max_examples=40, deadline=None)
SEEDS = st.integers(0, 2**32 - 1)
EXACT = {"rtol": 0, "atol": 1e-9}


def arr(*rows: object) -> np.ndarray:
    return np.array(rows, dtype=float)


def idx(*values: int) -> np.ndarray:
    return np.array(values, dtype=np.intp)


def _robots(rs: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    """Positions, velocities, slots (some robots exactly on theirs) and slot motion."""
    xy = rs.uniform(-2.0, 2.0, (n, 2))
    vel = rs.normal(0.0, 0.5, (n, 2))
    slot_xy = xy + rs.normal(0.0, 0.8, (n, 2))
    if n > 2:
        slot_xy[::3] = xy[::3]  # on the slot: no direction
    return xy, vel, slot_xy, rs.normal(0.0, 0.5, (n, 2)), rs.normal(0.0, 2.0, (n, 2))


def _pairs(rs: np.random.Generator, n: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """k random pairs i != j (repeats allowed, either order)."""
    i = rs.integers(0, n, k).astype(np.intp)
    j = (i + rs.integers(1, n, k)) % n
    return i, j.astype(np.intp)


# ==================================================================== eq. 1 attraction


def test_eq1_attraction_paper_hand_value() -> None:
    # robot at the origin moving (1, 0), slot at (3, 4) at rest, I1 = 2, mu = 0.5:
    # d = 5, u = (0.6, 0.8), v_r = 0, v_ir = 0.6, |F| = 2 * 5 + 0.5 * (0 - 0.6) = 9.7
    # F = 9.7 u = (5.82, 7.76); the second robot sits on its slot: zero, not NaN
    got = A.attraction_paper(
        arr([0, 0], [1, 1]), arr([1, 0], [1, 0]), arr([3, 4], [1, 1]), arr([0, 0], [0, 0]), 2.0, 0.5
    )
    assert_allclose(got, arr([5.82, 7.76], [0, 0]), **EXACT)


def test_eq1_attraction_pd_hand_value() -> None:
    # d = (3, 4), I1 = 2: spring (6, 8), |spring| = 10 saturated to limit 5 -> (3, 4);
    # mu (v* - v) = 0.5 * ((0, 0) - (1, 0)) = (-0.5, 0); M a* = 0.1 * (1, 2) = (0.1, 0.2)
    # F = (3 - 0.5 + 0.1, 4 + 0 + 0.2) = (2.6, 4.2); without the limit (6 - 0.4, 8.2)
    args = (arr([0, 0]), arr([1, 0]), arr([3, 4]), arr([0, 0]), arr([1, 2]), 2.0, 0.5, 0.1)
    assert_allclose(A.attraction_pd(*args, 5.0), arr([2.6, 4.2]), **EXACT)
    assert_allclose(A.attraction_pd(*args, 0.0), arr([5.6, 8.2]), **EXACT)


def test_unit_falls_back_like_numpy() -> None:
    assert A.unit(3.0, 4.0, 0.0, 0.0) == (0.6, 0.8, 5.0)
    assert A.unit(0.0, 1e-13, 1.0, 0.0) == (1.0, 0.0, 1e-13)
    assert A.unit(math.nan, 0.0, 0.0, 0.0)[:2] == (0.0, 0.0)


@given(seed=SEEDS, n=st.integers(0, 30), limit=st.sampled_from([0.0, 0.05, 3.0]))
@PROP
def test_eq1_matches_numpy(seed: int, n: int, limit: float) -> None:
    xy, vel, sxy, svel, sacc = _robots(np.random.default_rng(seed), n)
    assert_allclose(
        A.attraction_paper(xy, vel, sxy, svel, 0.15, 0.05),
        forces.attraction_paper(xy, vel, sxy, svel, 0.15, 0.05),
        **EXACT,
    )
    assert_allclose(
        A.attraction_pd(xy, vel, sxy, svel, sacc, 6.0, 0.4, 0.025, limit),
        forces.attraction_pd(xy, vel, sxy, svel, sacc, 6.0, 0.4, 0.025, limit),
        **EXACT,
    )


# ==================================================================== eq. 4 resultant


def test_eq4_resultant_hand_value_and_guard() -> None:
    # (1, 2) + (0.5, -1) + (-0.25, 0) = (1.25, 1); robot 2: NaN and +inf components -> 0
    parts = np.array([[[1, 2], [np.nan, 1]], [[0.5, -1], [0, np.inf]], [[-0.25, 0], [2, 0]]])
    assert_array_equal(R.resultant(parts), arr([1.25, 1.0], [0.0, 0.0]))
    assert R.finite_or_zero(-np.inf) == 0.0 and R.finite_or_zero(-3.0) == -3.0


@given(seed=SEEDS, n=st.integers(0, 20), p=st.integers(1, 6))
@PROP
def test_eq4_matches_numpy(seed: int, n: int, p: int) -> None:
    rs = np.random.default_rng(seed)
    parts = rs.normal(0.0, 1.0, (p, n, 2))
    parts[rs.random((p, n, 2)) < 0.05] = np.nan
    parts[rs.random((p, n, 2)) < 0.05] = -np.inf
    assert_allclose(R.resultant(parts), forces.resultant(*parts), **EXACT)


# ==================================================================== eq. 2 neighbours


def test_eq2_hand_values() -> None:
    # robots at (0, 0) and (1, 0), rest 0.4, I2 = 2, rho = 0.5, robot 0 moving (1, 0):
    # u = (1, 0), closing = 1, spring = 2 * 0.6 = 1.2, damper = -0.5, |F| = 0.7 (attracts)
    xy, vel, i, j, rest = arr([0, 0], [1, 0]), arr([1, 0], [0, 0]), idx(0), idx(1), arr(0.4)
    assert_allclose(
        NB.neighbour_force(xy, vel, i, j, rest, 2.0, 0.5), arr([0.7, 0], [-0.7, 0]), **EXACT
    )
    # the pushing part of an attracting pair is zero; repulsive-only: spring min(1.2, 0) =
    # 0, so the damper is off too
    assert_array_equal(NB.neighbour_force(xy, vel, i, j, rest, 2.0, 0.5, False, True), 0.0)
    assert_array_equal(NB.neighbour_force(xy, vel, i, j, rest, 2.0, 0.5, True, False), 0.0)
    # coincident robots at rest: d = 0, u falls back to (1, 0), spring = 2 (0 - 0.4) = -0.8
    # so robot 0 is pushed along -x and robot 1 along +x; no NaN
    got = NB.neighbour_force(arr([0, 0], [0, 0]), np.zeros((2, 2)), i, j, rest, 2.0, 0.5)
    assert_array_equal(got, arr([-0.8, 0], [0.8, 0]))


def test_eq2_empty_pairs_and_no_robots() -> None:
    none = np.zeros(0, np.intp)
    got = NB.neighbour_force(np.ones((3, 2)), np.ones((3, 2)), none, none, np.zeros(0), 1, 1)
    assert_array_equal(got, np.zeros((3, 2)))
    assert NB.neighbour_force(
        np.zeros((0, 2)), np.zeros((0, 2)), none, none, np.zeros(0), 1.0, 1.0
    ).shape == (0, 2)


@given(
    seed=SEEDS,
    n=st.integers(2, 25),
    k=st.integers(0, 60),
    repulsive_only=st.booleans(),
    part=st.sampled_from(["all", "repulsive"]),
)
@PROP
def test_eq2_matches_numpy(seed: int, n: int, k: int, repulsive_only: bool, part: str) -> None:
    rs = np.random.default_rng(seed)
    xy, vel = rs.uniform(-1.0, 1.0, (n, 2)), rs.normal(0.0, 0.5, (n, 2))
    xy[1] = xy[0]  # coincident robots
    i, j = _pairs(rs, n, k)
    if k:
        i[0], j[0] = 0, 1
    rest = rs.uniform(0.2, 0.6, k)
    want = forces.neighbour_force(xy, vel, i, j, rest, 0.15, 0.05, repulsive_only, part)
    got = NB.neighbour_force(xy, vel, i, j, rest, 0.15, 0.05, repulsive_only, part == "repulsive")
    assert_allclose(got, want, **EXACT)
    assert np.isfinite(got).all()


@given(seed=SEEDS, n=st.integers(2, 25), k=st.integers(1, 60), repulsive_only=st.booleans())
@PROP
def test_eq2_newtons_third_law(seed: int, n: int, k: int, repulsive_only: bool) -> None:
    rs = np.random.default_rng(seed)
    xy, vel = rs.uniform(-1.0, 1.0, (n, 2)), rs.normal(0.0, 0.5, (n, 2))
    xy[rs.integers(0, n)] = xy[0]
    i, j = _pairs(rs, n, k)
    rest = rs.uniform(0.2, 0.6, k)
    for part in (False, True):
        f = NB.neighbour_force(xy, vel, i, j, rest, 0.15, 0.05, repulsive_only, part)
        assert_allclose(f.sum(axis=0), 0.0, rtol=0, atol=1e-12)
        # one pair at a time: exactly equal and opposite
        one = NB.neighbour_force(xy, vel, i[:1], j[:1], rest[:1], 0.15, 0.05, repulsive_only, part)
        assert_array_equal(one[i[0]], -one[j[0]])


def _numpy_rest(i, j, group, offsets, assign, slot_xy, L, by_slot):
    """ReferenceController._rest_lengths on a stand-in with just the attributes it reads."""
    ctrl = SimpleNamespace(
        params=SimpleNamespace(neighbours=SimpleNamespace(L=L, rest_lengths=by_slot)),
        group=group,
        offsets=offsets,
    )
    return ReferenceController._rest_lengths(ctrl, i, j, slot_xy, assign)  # type: ignore[arg-type]


def test_rest_lengths_hand_values() -> None:
    # robots 0, 1 in formation 0 with offsets (0, 0), (0.3, 0.4) (shape distance 0.5) and
    # slots 0.45 apart now (squeezed): min(0.5, 0.45) = 0.45; robot 2 is in formation 1: L
    group, off = idx(0, 0, 1), arr([0, 0], [0.3, 0.4], [0, 0])
    slot = arr([0, 0], [0.45, 0], [5, 5])
    i, j = idx(0, 0), idx(1, 2)
    assert_allclose(NB.rest_lengths(i, j, group, off, slot, 0.4, True), [0.45, 0.4], **EXACT)
    assert_array_equal(NB.rest_lengths(i, j, group, off, slot, 0.4, False), [0.4, 0.4])


@given(seed=SEEDS, n=st.integers(2, 25), k=st.integers(0, 40), grouped=st.booleans())
@PROP
def test_rest_lengths_match_fleet_controller(seed: int, n: int, k: int, grouped: bool) -> None:
    rs = np.random.default_rng(seed)
    offsets = rs.uniform(-1.0, 1.0, (n, 2))
    group = rs.integers(0, 3, n).astype(np.intp) if grouped else np.zeros(0, np.intp)
    assign = rs.permutation(n).astype(np.intp)
    slot_xy = rs.uniform(-2.0, 2.0, (n, 2))
    i, j = _pairs(rs, n, k)
    g = group if grouped else np.zeros(n, np.intp)  # numpy's stand-in for no groups
    for by_slot in (False, True):
        want = _numpy_rest(i, j, group, offsets, assign, slot_xy, 0.4, by_slot)
        got = NB.rest_lengths(i, j, g, offsets[assign], slot_xy, 0.4, by_slot)
        assert_allclose(got, want, **EXACT)


# ==================================================================== eq. 3 obstacles


def test_eq3_hand_values() -> None:
    # robot 0: clearance 0.1 inside d0 = 0.3, normal (0, 1), moving (0, -0.5) so v_ik = 0.5;
    # |F| = 2 (0.3 - 0.1) + 0.4 * 0.5 = 0.6 along (0, 1). Robot 1: at 0.3 = d0, outside: 0.
    # Robot 2: clearance 0.25, moving away fast (v_ik = -1): 2 * 0.05 - 0.4 = -0.3 -> 0.
    clear = arr([0.1], [0.3], [0.25])
    normal = np.array([[[0, 1]], [[1, 0]], [[1, 0]]], dtype=float)
    vel = arr([0, -0.5], [-1, 0], [1, 0])
    got = O.obstacle_force(clear, normal, vel, 2.0, 0.4, 0.3)
    assert_allclose(got, arr([0, 0.6], [0, 0], [0, 0]), **EXACT)


def test_barrier_hand_values() -> None:
    # clearance 0.0005 floored to 1 mm: 1e-4 (1 / 0.001 - 1 / 0.05) = 1e-4 * 980 = 0.098
    # along the normal (0.6, 0.8); clearance 0.02: 1e-4 (50 - 20) = 0.003; 0.05: outside
    clear = arr([0.0005, 0.02, 0.05])
    normal = np.array([[[0.6, 0.8], [1, 0], [0, 1]]])
    got = O.obstacle_barrier(clear, normal, 1e-4, 0.05)
    assert_allclose(got, arr([0.098 * 0.6 + 0.003, 0.098 * 0.8]), **EXACT)
    assert_array_equal(O.obstacle_barrier(clear, normal, 0.0, 0.05), np.zeros((1, 2)))


@given(seed=SEEDS, n=st.integers(0, 20), k=st.integers(0, 5))
@PROP
def test_eq3_and_barrier_match_numpy(seed: int, n: int, k: int) -> None:
    rs = np.random.default_rng(seed)
    clear = rs.uniform(-0.05, 0.6, (n, k))
    ang = rs.uniform(0.0, 2.0 * np.pi, (n, k))
    normal = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    vel = rs.normal(0.0, 0.5, (n, 2))
    assert_allclose(
        O.obstacle_force(clear, normal, vel, 0.15, 0.05, 0.3),
        forces.obstacle_force(clear, normal, vel, 0.15, 0.05, 0.3),
        **EXACT,
    )
    for gain in (0.0, 1e-4):
        assert_allclose(
            O.obstacle_barrier(clear, normal, gain, 0.05),
            forces.obstacle_barrier(clear, normal, gain, 0.05),
            **EXACT,
        )


# ==================================================================== eqs. 5-8 dynamics

ROBOT = RobotParams()


def test_eq5_6_hand_values_and_the_sin_correction() -> None:
    # theta = 0, F = (2, 1), v = 0.1, omega = 0.2, M = 0.5, I = 0.01, l = 0.05, dt = 0.1:
    # F_long = 2, F_lat = 1, v' = 2 / 0.5 = 4, omega' = 1 * 0.05 / 0.01 = 5
    # v = 0.1 + 0.4 = 0.5, omega = 0.2 + 0.5 = 0.7
    v, w = D.force_to_velocity(arr([2, 1]), arr(0), arr(0.1), arr(0.2), 0.5, 0.01, 0.05, 0.1)
    assert_allclose((v, w), ([0.5], [0.7]), **EXACT)
    # heading +y, force +x: all lateral, to the right (sin(0 - pi/2) = -1): the robot turns
    # clockwise, omega' = -1 * 0.05 / 0.01 = -5; printed eq. 6 (cos) would give no torque
    v, w = D.force_to_velocity(arr([1, 0]), arr(np.pi / 2), arr(0), arr(0), 0.5, 0.01, 0.05, 1)
    assert_allclose((v, w), ([0.0], [-5.0]), **EXACT)


def test_eq7_8_and_limits_hand_values() -> None:
    # v = 1, omega = 2, D = 0.2: omega D / 2 = 0.2, wheels (0.8, 1.2) and back
    left, right = D.wheel_speeds(arr(1), arr(2), 0.2)
    assert_allclose((left, right), ([0.8], [1.2]), **EXACT)
    assert_allclose(D.body_velocity(left, right, 0.2), ([1.0], [2.0]), **EXACT)
    # request (2, 2) from rest: |v| clipped to 1, wheels 1 <= 1.5, then the change is
    # capped at accel dt = 0.1: (0.1, 0.1). A NaN request holds the previous (0.3, -0.2).
    got = D.limit_wheels(arr(2, np.nan), arr(2, 0), arr(0, 0.3), arr(0, -0.2), 1, 1.5, 1, 0.2, 0.1)
    assert_allclose(got, ([0.1, 0.3], [0.1, -0.2]), **EXACT)
    # wheel_command: fields in WheelCommand's order (left, right, v, omega)
    got = D.wheel_command(arr(2), arr(0), arr(0), arr(0), 1.0, 1.5, 1.0, 0.2, 0.1)
    assert_allclose(got, ([0.1], [0.1], [0.1], [0.0]), **EXACT)


@given(seed=SEEDS, n=st.integers(0, 25), exact=st.booleans(), damping=st.sampled_from([0, 0.3]))
@PROP
def test_eq5_6_match_numpy(seed: int, n: int, exact: bool, damping: float) -> None:
    rs = np.random.default_rng(seed)
    force, theta = rs.normal(0.0, 1.0, (n, 2)), rs.uniform(-7.0, 7.0, n)
    v, w = rs.normal(0.0, 0.3, n), rs.normal(0.0, 1.0, n)
    args = (0.025, 0.025 * 0.05**2, 0.05, 0.05, exact, damping)
    assert_allclose(
        D.force_to_velocity(force, theta, v, w, *args),
        dynamics.force_to_velocity(force, theta, v, w, *args),
        **EXACT,
    )


@given(seed=SEEDS, n=st.integers(0, 25))
@PROP
def test_eq7_8_and_limits_match_numpy(seed: int, n: int) -> None:
    rs = np.random.default_rng(seed)
    v, w = rs.normal(0.0, 1.0, n), rs.normal(0.0, 8.0, n)
    pl, pr = rs.uniform(-0.6, 0.6, n), rs.uniform(-0.6, 0.6, n)
    if n > 3:
        v[0], w[1], v[2], w[2] = np.nan, np.inf, 1e300, -1e300  # held / clipped, not NaN
    b = ROBOT.wheel_base
    left, right = dynamics.wheel_speeds(v, w, b)
    assert_allclose(D.wheel_speeds(v, w, b), (left, right), **EXACT)
    assert_allclose(D.body_velocity(pl, pr, b), dynamics.body_velocity(pl, pr, b), **EXACT)
    lim = (ROBOT.speed_max, ROBOT.wheel_speed_max, ROBOT.accel_max, b, 0.05)
    assert_allclose(
        D.limit_wheels(left, right, pl, pr, *lim),
        dynamics.limit_wheels(left, right, pl, pr, *lim),
        **EXACT,
    )
    want = dynamics.wheel_command(v, w, pl, pr, ROBOT, 0.05)
    got = D.wheel_command(v, w, pl, pr, *lim)
    assert_allclose(got, (want.left, want.right, want.v, want.omega), **EXACT)
    assert all(np.isfinite(g).all() for g in got)


# ==================================================================== eqs. 9-10 conflict


def test_eq9_detection_hand_values() -> None:
    # away 0.1 m, force_eps 0.01 N, progress_eps 0.02 m:
    # robot 0: far (0.5), tiny force -> stuck; robot 1: far, force 1 N, progress 0.01 < 0.02
    # -> stuck only once the window is full; robot 2: at its slot (0.05 < 0.1) -> never
    norm, err, prog = arr(0.001, 1.0, 0.0), arr(0.5, 0.5, 0.05), arr(1.0, 0.01, 0.0)
    assert_array_equal(C.deadlock_mask(norm, err, prog, False, 0.1, 0.01, 0.02), [1, 0, 0])
    assert_array_equal(C.deadlock_mask(norm, err, prog, True, 0.1, 0.01, 0.02), [1, 1, 0])


def test_eq10_hand_values() -> None:
    # robot 0: |F^ip| grows from 1 to 2 along x: kp (2 - 1) = 0.5 * 1 -> (0.5, 0), active;
    # robot 1: shrinks -> 0; robot 2: the same magnitude, turned -> inactive (round-off rule)
    now, prev = arr([2, 0], [0.5, 0], [0, 1]), arr([1, 0], [1, 0], [1, 0])
    term, active = C.repulsion_feedback(now, prev, 0.5)
    assert_allclose(term, arr([0.5, 0], [0, 0], [0, 0]), **EXACT)
    assert_array_equal(active, [True, False, False])
    assert not C.repulsion_feedback(now, prev, 0.0)[1].any()


@given(seed=SEEDS, n=st.integers(0, 30), window_full=st.booleans(), kp=st.sampled_from([0, 0.3]))
@PROP
def test_eq9_10_match_numpy(seed: int, n: int, window_full: bool, kp: float) -> None:
    rs = np.random.default_rng(seed)
    norm, err, prog = rs.uniform(0, 0.1, n), rs.uniform(0, 0.3, n), rs.uniform(0, 0.1, n)
    got = C.deadlock_mask(norm, err, prog, window_full, 0.1, 0.05, 0.05)
    want = conflict.deadlock_mask(norm, err, prog, window_full, 0.1, 0.05, 0.05)
    assert got.dtype == want.dtype and np.array_equal(got, want)
    now, prev = rs.normal(0.0, 1.0, (n, 2)), rs.normal(0.0, 1.0, (n, 2))
    if n > 1:
        prev[0] = now[0]  # no growth
        prev[1] = now[1][::-1]  # same magnitude, turned
    term, active = C.repulsion_feedback(now, prev, kp)
    want_term, want_active = conflict.repulsion_feedback(now, prev, kp)
    assert_allclose(term, want_term, **EXACT)
    assert_array_equal(active, want_active)
