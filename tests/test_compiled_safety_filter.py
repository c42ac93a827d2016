"""The compiled safety filter (rules.safety_filter, rules.safety_lp) against the numpy
``safety.filter_command`` where the soft rows can be met, and the exact least-violation
LP against hand values, an exact LP solver and a brute-force grid where they cannot."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.optimize import linprog

from formation_control.model import DEFAULT, RobotParams
from formation_control.rules import closest_feasible as safety_kernels
from formation_control.rules import row_sets, safety_lp
from formation_control.rules import safety_filter as sf
from numpy_ref import safety

PROP = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
RB = RobotParams()
HD = RB.half_diagonal
DT = 0.05
I0 = np.zeros(0, np.intp)
A0, B0 = np.zeros((0, 2)), np.zeros(0)
LIMITS = (DEFAULT.safety.max_rows, DEFAULT.reciprocal.max_rows, DEFAULT.reciprocal.turn_max)
"""(max_rows, max_soft, soft_turn_max) of the default preset: safety.max_rows,
reciprocal.max_rows, reciprocal.turn_max (32, 10, 1 rad/s)."""
KW = dict(zip(("max_rows", "max_soft", "soft_turn_max"), LIMITS, strict=True))
TURN_MAX = DEFAULT.reciprocal.turn_max


def diamond(n: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Wheel box from rest: room = accel dt = 2 * 0.05 = 0.1 m/s per wheel, wheel base 0.4
    (half 0.2): |v -+ 0.2 omega| <= 0.1, |v| <= 1. With half_diagonal 0.2, u1 = 0.2 omega
    and the box is the diamond |v| + |u1| <= 0.1 in u; the turning cap |u1| <= 0.2 is slack."""
    z = np.zeros(n)
    return safety.wheel_box(z, z, 1.0, 1.0, 2.0, 0.4, 0.05)


def one(rows: list[tuple[float, float, float]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows (a0, a1, b) of robot 0 as (who, a, b)."""
    arr = np.array(rows, float).reshape(-1, 3)
    return np.zeros(len(arr), np.intp), arr[:, :2].copy(), arr[:, 2].copy()


def soft_worst(v: float, w: float, sa: np.ndarray, sb: np.ndarray, lever: float) -> float:
    """Worst soft violation (m/s along the unit row in u = (v, lever w)) of one command."""
    au = sa * [1.0, 1.0 / lever]
    return float(np.max((au @ [v, lever * w] - sb) / np.linalg.norm(au, axis=1)))


# ---------------------------------------------------------------- per-element and pads
def test_lp_tolerance_is_below_the_qp_s() -> None:
    assert safety_lp.LP_TOL < safety_kernels.TOL


def test_row_excess_hand() -> None:
    # 1 * 0.3 + 2 * 0.1 - 0.4 = 0.1
    assert row_sets.row_excess(1.0, 2.0, 0.4, 0.3, 0.1) == pytest.approx(0.1, abs=1e-15)


def test_unit_row_hand_and_zero_row() -> None:
    # (3, 4) . x <= 10 -> |a| = 5: (0.6, 0.8) . x <= 2
    assert_allclose(safety_lp.unit_row(3.0, 4.0, 10.0), (0.6, 0.8, 2.0), atol=1e-15)
    assert safety_lp.unit_row(0.0, 0.0, -1e-13) == (0.0, 0.0, -0.1)


def test_pad_rows_hand() -> None:
    # robot 1: b = 0.3, 0.1, 0.2 -> tightest two 0.1 (row 1), 0.2 (row 3); robot 0: row 2
    who = np.array([1, 1, 0, 1], np.intp)
    a = np.arange(8.0).reshape(4, 2)
    b = np.array([0.3, 0.1, 0.5, 0.2])
    aa, bb, valid = sf.pad_rows(who, a, b, 3, 2)
    assert_allclose(bb, [[0.5, 0.0], [0.1, 0.2], [0.0, 0.0]], atol=0)
    assert_allclose(aa[1], [[2.0, 3.0], [6.0, 7.0]], atol=0)
    assert valid.tolist() == [[True, False], [True, True], [False, False]]


@PROP
@given(seed=st.integers(0, 2**32 - 1), r=st.integers(0, 80), n=st.integers(1, 6))
def test_pad_rows_is_numpy_s(seed: int, r: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    who = rng.integers(0, n, r).astype(np.intp)
    a = rng.normal(size=(r, 2))
    b = rng.integers(0, 4, r).astype(np.float64) * 0.25  # many ties: input order must break them
    for keep in (1, 3, 32):
        ref = safety.pad_rows(who, a, b, n, keep)
        got = sf.pad_rows(who, a, b, n, keep)
        for x, y in zip(ref, got, strict=True):
            assert x.shape == y.shape
            assert np.array_equal(x, y)


# ---------------------------------------------------------------- the feasible case
def instance(
    rng: np.random.Generator,
    n: int,
    n_rows: int,
    n_soft: int,
    soft_ok: bool,
    tight: float = 0.2,
    room: float = 0.0,
) -> tuple[np.ndarray, ...]:
    """N robots with the default robot's wheel box around a previous command z0 that
    turns within the cap; safety rows met at z0 (a fraction ``tight`` of them just,
    the others with room, at least ``room``); soft rows met at z0 too when ``soft_ok``
    (so the QP is feasible and numpy's ladder unused), else random."""
    pl = rng.uniform(-0.4, 0.4, n)
    pr = np.clip(pl + rng.uniform(-0.2, 0.2, n), -0.6, 0.6)
    box_a, box_b = safety.wheel_box(
        pl, pr, RB.speed_max, RB.wheel_speed_max, RB.accel_max, RB.wheel_base, DT
    )
    v0, w0 = (pl + pr) / 2, (pr - pl) / RB.wheel_base
    who = rng.integers(0, n, n_rows).astype(np.intp)
    a = rng.normal(size=(n_rows, 2))
    slack = rng.uniform(room, 0.3, n_rows) * (rng.random(n_rows) >= tight)
    b = a[:, 0] * v0[who] + a[:, 1] * w0[who] + slack
    sw = rng.integers(0, n, n_soft).astype(np.intp)
    sa = rng.normal(size=(n_soft, 2))
    if soft_ok:
        slack = rng.uniform(0, 0.3, n_soft) * (rng.random(n_soft) < 0.8)
        sb = sa[:, 0] * v0[sw] + sa[:, 1] * w0[sw] + slack
    else:
        sb = rng.uniform(-0.5, 0.2, n_soft)
    v_req, w_req = rng.uniform(-1, 1, n), rng.uniform(-3, 3, n)
    v_lim = np.clip(v_req, v0 - 0.05, v0 + 0.05)
    w_lim = np.clip(w_req, w0 - 0.3, w0 + 0.3)
    return v_req, w_req, v_lim, w_lim, who, a, b, box_a, box_b, sw, sa, sb


def check_numpy(
    args: tuple[np.ndarray, ...], lever: float = HD, limits: tuple[int, int, float] = LIMITS
) -> np.ndarray:
    vr, wr, vl, wl, who, a, b, ba, bb, sw, sa, sb = args
    kw = dict(zip(("max_rows", "max_soft", "soft_turn_max"), limits, strict=True))
    ref = safety.filter_command(vr, wr, vl, wl, who, a, b, ba, bb, lever, soft=(sw, sa, sb), **kw)
    got = sf.filter_command(vr, wr, vl, wl, who, a, b, ba, bb, lever, sw, sa, sb, *limits)
    assert np.array_equal(got[2], ref[2])
    assert_allclose(got[0], ref[0], rtol=0, atol=1e-9)
    assert_allclose(got[1], ref[1], rtol=0, atol=1e-9)
    return got[2]


@PROP
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 10),
    n_rows=st.integers(0, 80),
    n_soft=st.integers(0, 40),
)
def test_filter_command_is_numpy_s_when_the_soft_rows_can_be_met(
    seed: int, n: int, n_rows: int, n_soft: int
) -> None:
    check_numpy(instance(np.random.default_rng(seed), n, n_rows, n_soft, soft_ok=True))


@PROP
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 4),
    max_rows=st.integers(1, 6),
    max_soft=st.integers(1, 4),
    turn_max=st.floats(0.8, 3.0),  # the previous command turns below 0.8 rad/s
)
def test_filter_command_takes_its_row_counts_and_turning_cap(
    seed: int, n: int, max_rows: int, max_soft: int, turn_max: float
) -> None:
    """Other limits than the default's (safety.max_rows, reciprocal.max_rows,
    reciprocal.turn_max), fewer than the robots' rows: numpy's filter with the same
    limits gives the same commands (the QP is feasible: the previous command meets every
    row)."""
    args = instance(np.random.default_rng(seed), n, 12 * n, 6 * n, soft_ok=True)
    check_numpy(args, limits=(max_rows, max_soft, turn_max))


@PROP
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 10), n_rows=st.integers(0, 80))
def test_filter_command_is_numpy_s_without_soft_rows(seed: int, n: int, n_rows: int) -> None:
    rng = np.random.default_rng(seed)
    args = list(instance(rng, n, n_rows, 0, soft_ok=True))
    if n_rows and seed % 2:  # random bounds: some robots' rows conflict (least violation)
        args[6] = rng.uniform(-0.5, 0.3, n_rows)
    check_numpy(tuple(args))


@PROP
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 8), n_soft=st.integers(1, 30))
def test_filter_command_is_numpy_s_when_the_hard_rows_conflict(
    seed: int, n: int, n_soft: int
) -> None:
    """Hard rows v <= v0 - 0.1 and v >= v0 + 0.1 leave nothing: soft rows and the turning
    cap go, the least safety violation within the box remains (numpy's last resort)."""
    rng = np.random.default_rng(seed)
    vr, wr, vl, wl, who, a, b, ba, bb, sw, sa, sb = instance(rng, n, 10, n_soft, soft_ok=False)
    v0 = vl  # any v: the two rows conflict by 0.2 m/s
    who = np.concatenate([who, np.arange(n), np.arange(n)]).astype(np.intp)
    a = np.concatenate([a, np.tile([1.0, 0.0], (n, 1)), np.tile([-1.0, 0.0], (n, 1))])
    b = np.concatenate([b, v0 - 0.1, -(v0 + 0.1)])
    governed = check_numpy((vr, wr, vl, wl, who, a, b, ba, bb, sw, sa, sb))
    assert governed.all()


def test_a_governed_spin_is_held_not_dropped_when_the_box_turns_beyond_the_cap() -> None:
    """A previous command turning at 2 rad/s: the box reaches omega in [1.4, 2.6] this
    tick (each wheel within 1.5 m/s^2 x 0.05 s = 0.075 m/s of +-0.25 m/s, over the
    0.25 m wheel base), not |omega| <= 1. The cap is held at the last 2 rad/s, so the
    hard rows stay feasible; the two soft rows v <= -0.3 and v >= 0.3 cannot both be
    met, t* = 0.3 m/s at v = 0."""
    pl, pr = np.array([-0.25]), np.array([0.25])  # omega = 0.5 / 0.25 = 2 rad/s
    ba, bb = safety.wheel_box(pl, pr, RB.speed_max, RB.wheel_speed_max, RB.accel_max, 0.25, DT)
    assert sf.held_turn_cap(ba[0], bb[0], 1.0) == pytest.approx(2.0 + sf.CAP_ROOM, abs=1e-12)
    assert sf.held_turn_cap(ba[0], bb[0], 3.0) == 3.0
    sw, sa, sb = one([(1.0, 0.0, -0.3), (-1.0, 0.0, -0.3)])
    assert sf.soft_slack(ba[0], bb[0], A0, B0, sa, sb, HD, *LIMITS) == pytest.approx(0.3)
    for w_req, w_out in ((0.0, 1.4), (3.0, 2.0)):
        # asked to stop turning: the slowest turn reachable; asked to spin up to 3 rad/s:
        # held at 2 (before, the cap went with the soft rows and the spin grew to 2.6)
        v, w, g = sf.filter_command(
            np.zeros(1), np.full(1, w_req), np.zeros(1), np.full(1, 2.0), I0, A0, B0, ba, bb,
            HD, sw, sa, sb, *LIMITS,
        )  # fmt: skip
        assert g.tolist() == [True]
        assert_allclose(v, [0.0], atol=1e-6)
        assert_allclose(w, [w_out], atol=1e-6)


def test_filter_command_edge_cases() -> None:
    ba, bb = diamond(2)
    z = np.zeros(2)
    v, w, g = sf.filter_command(z, z, z + 0.05, z, I0, A0, B0, ba, bb, 0.2, I0, A0, B0, *LIMITS)
    assert not g.any()
    assert_allclose(v, 0.05, atol=0)
    empty = np.zeros(0)
    v, w, g = sf.filter_command(
        empty, empty, empty, empty, I0, A0, B0, ba[:0], bb[:0], 0.2, I0, A0, B0, *LIMITS
    )
    assert v.shape == w.shape == g.shape == (0,)


def test_filter_command_hand_one_safety_row() -> None:
    # robot 0 asks v = 0.08 within the diamond; safety row v <= 0.03 -> v = 0.03, omega 0;
    # robot 1 meets its row (v <= 0.1 at v = 0.05) and keeps its limited command
    ba, bb = diamond(2)
    who, a, b = np.array([0, 1], np.intp), np.array([[1.0, 0.0], [1.0, 0.0]]), np.array([0.03, 0.1])
    req = np.array([0.08, 0.05])
    v, w, g = sf.filter_command(
        req, np.zeros(2), req, np.zeros(2), who, a, b, ba, bb, 0.2, I0, A0, B0, *LIMITS
    )
    assert g.tolist() == [True, False]
    assert_allclose(v, [0.03, 0.05], atol=1e-12)
    assert_allclose(w, [0.0, 0.0], atol=1e-12)


# ---------------------------------------------------------------- the infeasible case
def test_slack_hand_one_row() -> None:
    # soft v <= -0.5 in the diamond |v| + |u1| <= 0.1: least violation at v = -0.1,
    # t* = -0.1 + 0.5 = 0.4; the command is that vertex (v = -0.1, omega = 0)
    ba, bb = diamond()
    sw, sa, sb = one([(1.0, 0.0, -0.5)])
    assert sf.soft_slack(ba[0], bb[0], A0, B0, sa, sb, 0.2, *LIMITS) == pytest.approx(
        0.4, abs=1e-12
    )
    v, w, g = sf.filter_command(
        np.full(1, 0.05),
        np.zeros(1),
        np.full(1, 0.05),
        np.zeros(1),
        I0,
        A0,
        B0,
        ba,
        bb,
        0.2,
        sw,
        sa,
        sb,
        *LIMITS,
    )
    assert g[0]
    assert_allclose([v[0], w[0]], [-0.1, 0.0], atol=1e-8)


def test_slack_hand_two_rows() -> None:
    # soft v <= -0.3 and omega <= -1.5 (u1 = 0.2 omega <= -0.3): max(v + 0.3, u1 + 0.3) is
    # least on the diamond's edge v + u1 = -0.1 at v = u1 = -0.05: t* = 0.25. The command
    # nearest the request (0, 0) then is (v, u1) = (-0.05, -0.05): omega = -0.25. numpy's
    # ladder: 0.02 ... 0.2 leave nothing, 0.4 leaves the whole diamond -> (0, 0), 0.3.
    ba, bb = diamond()
    sw, sa, sb = one([(1.0, 0.0, -0.3), (0.0, 1.0, -1.5)])
    assert sf.soft_slack(ba[0], bb[0], A0, B0, sa, sb, 0.2, *LIMITS) == pytest.approx(
        0.25, abs=1e-12
    )
    args = (np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1), I0, A0, B0, ba, bb, 0.2)
    v, w, _ = sf.filter_command(*args, sw, sa, sb, *LIMITS)
    assert_allclose([v[0], w[0]], [-0.05, -0.25], atol=1e-8)
    vn, wn, _ = safety.filter_command(*args, soft=(sw, sa, sb), **KW)
    assert soft_worst(vn[0], wn[0], sa, sb, 0.2) == pytest.approx(0.3, abs=1e-9)


def test_slack_ladder_answer_was_twice_the_optimum() -> None:
    # soft v <= -0.1005 and v >= 0.1005 in the diamond: t* = 0.1005 at v = 0. The ladder's
    # slack 0.1 leaves nothing, 0.2 leaves v in [-0.0995, 0.0995] and the request v = 0.5
    # takes v = 0.0995: the row v >= ... is met, v <= -0.1005 broken by 0.20 (2x t*).
    ba, bb = diamond()
    sw, sa, sb = one([(1.0, 0.0, -0.1005), (-1.0, 0.0, -0.1005)])
    assert sf.soft_slack(ba[0], bb[0], A0, B0, sa, sb, 0.2, *LIMITS) == pytest.approx(
        0.1005, abs=1e-12
    )
    args = (np.full(1, 0.5), np.zeros(1), np.full(1, 0.1), np.zeros(1), I0, A0, B0, ba, bb, 0.2)
    vn, wn, _ = safety.filter_command(*args, soft=(sw, sa, sb), **KW)
    assert soft_worst(vn[0], wn[0], sa, sb, 0.2) == pytest.approx(0.2, abs=1e-9)
    v, w, _ = sf.filter_command(*args, sw, sa, sb, *LIMITS)
    assert soft_worst(v[0], w[0], sa, sb, 0.2) <= 0.1005 + 3e-9
    assert_allclose([v[0], w[0]], [0.0, 0.0], atol=1e-8)


def test_slack_when_the_hard_rows_are_a_segment_or_empty() -> None:
    # hard v <= 0.05 and v >= 0.05: P is the segment v = 0.05, |u1| <= 0.05; soft v <= -1:
    # t* = 1.05 and the command is v = 0.05 with the requested omega 0.1 (u1 = 0.02)
    ba, bb = diamond()
    who, a, b = one([(1.0, 0.0, 0.05), (-1.0, 0.0, -0.05)])
    sw, sa, sb = one([(1.0, 0.0, -1.0)])
    assert sf.soft_slack(ba[0], bb[0], a, b, sa, sb, 0.2, *LIMITS) == pytest.approx(1.05, abs=1e-12)
    req = (np.zeros(1), np.full(1, 0.1), np.full(1, 0.05), np.full(1, 0.1))
    v, w, _ = sf.filter_command(*req, who, a, b, ba, bb, 0.2, sw, sa, sb, *LIMITS)
    assert_allclose([v[0], w[0]], [0.05, 0.1], atol=1e-8)
    # v >= 0.2 is beyond the diamond: no hard point, t* = inf
    who, a, b = one([(-1.0, 0.0, -0.2)])
    assert sf.soft_slack(ba[0], bb[0], a, b, sa, sb, 0.2, *LIMITS) == np.inf
    _, a, b = one([(1.0, 0.0, 0.0), (-1.0, 0.0, -0.1)])  # v <= 0 and v >= 0.1
    assert safety_lp.min_max_violation(a, b, A0, B0)[0] == np.inf
    assert safety_lp.min_max_violation(A0, B0, A0, B0)[0] == 0.0


def test_the_turning_cap_holds_in_the_infeasible_case() -> None:
    # previous command turning at 1 rad/s (the box reaches 0.4 ... 1.6 rad/s); soft rows
    # ask omega >= 1.5 and v <= -1: the cap keeps omega at 1
    pl, pr = np.array([-0.125]), np.array([0.125])  # omega = 0.25 / 0.25 = 1 rad/s
    ba, bb = safety.wheel_box(pl, pr, RB.speed_max, RB.wheel_speed_max, RB.accel_max, 0.25, DT)
    sw, sa, sb = one([(0.0, -1.0, -1.5), (1.0, 0.0, -1.0)])
    args = (np.zeros(1), np.full(1, 1.5), np.zeros(1), np.full(1, 1.5), I0, A0, B0, ba, bb, HD)
    v, w, _ = sf.filter_command(*args, sw, sa, sb, *LIMITS)
    assert w[0] <= TURN_MAX + 1e-9
    assert w[0] == pytest.approx(1.0, abs=1e-8)


def lp_reference(ha: np.ndarray, hb: np.ndarray, sa: np.ndarray, sb: np.ndarray) -> float:
    """t* by an exact LP solver (HiGHS dual simplex) in (x, y, t)."""
    hn, sn = np.linalg.norm(ha, axis=1), np.linalg.norm(sa, axis=1)
    a_ub = np.vstack(
        [
            np.c_[ha / hn[:, None], np.zeros(len(hb))],
            np.c_[sa / sn[:, None], -np.ones(len(sb))],
            [[0.0, 0.0, -1.0]],
        ]
    )
    b_ub = np.r_[hb / hn, sb / sn, 0.0]
    tol = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}
    res = linprog([0, 0, 1], a_ub, b_ub, bounds=[(None, None)] * 3, method="highs-ds", options=tol)
    assert res.status == 0
    return float(res.fun)


@PROP
@given(seed=st.integers(0, 2**32 - 1), n_rows=st.integers(0, 12), n_soft=st.integers(0, 8))
def test_slack_is_the_least_worst_violation(seed: int, n_rows: int, n_soft: int) -> None:
    """Random infeasible robots (two opposite soft rows that cannot both hold, and more):
    t* equals an exact LP's; no feasible point of a fine grid does better, and the grid's
    best is within its distance to the LP's point (which attains t*) of t*; the command
    meets the hard rows and the soft rows loosened by t* + tolerances, and is the closest
    to the request that does."""
    rng = np.random.default_rng(seed)
    vr, wr, vl, wl, _, a, b, ba, bb, _, sa, sb = instance(
        rng, 1, n_rows, n_soft, soft_ok=False, tight=0.0, room=0.02
    )
    a0 = rng.normal(size=2)
    k = rng.uniform(0.5, 2.0)  # a0 . x <= b1 and -k a0 . x <= b2 need b1 + b2 / k >= 0
    b1 = rng.uniform(-0.3, 0.3)
    sa = np.vstack([[a0, -k * a0], sa])
    sb = np.r_[b1, k * (-b1 - rng.uniform(0.01, 0.3)), sb]
    rows = sf.row_blocks(np.zeros(1, np.intp), np.zeros(n_rows, np.intp), a, b,
                         np.zeros(len(sb), np.intp), sa, sb, ba, bb, HD, *LIMITS)  # fmt: skip
    t, px, py = sf.block_slack(rows[0][0], rows[1][0], rows[2][0], rows[3])
    assert t == sf.soft_slack(ba[0], bb[0], a, b, sa, sb, HD, *LIMITS)
    # the hard rows in u: box, turning cap, safety rows
    scale = np.array([1.0, 1.0 / HD])
    ha = np.vstack([ba[0], [[0.0, 1.0], [0.0, -1.0]], a]) * scale
    hb = np.r_[bb[0], TURN_MAX, TURN_MAX, b]
    au = sa * scale
    hn, sn = np.linalg.norm(ha, axis=1), np.linalg.norm(au, axis=1)
    assert 0.0 < t < np.inf
    assert t == pytest.approx(lp_reference(ha, hb, au, sb), abs=1e-9)
    assert np.all((ha @ [px, py] - hb) / hn <= 1e-10)
    assert np.max((au @ [px, py] - sb) / sn) == pytest.approx(t, abs=1e-12)
    # grid over a rectangle about the LP's point holding the box (0.15 x 0.26 m/s in u)
    h = 1e-3
    gv, gu = np.meshgrid(np.arange(-0.16, 0.16, h) + px, np.arange(-0.27, 0.27, h) + py)
    pts = np.stack([gv.ravel(), gu.ravel()], 1)
    inside = np.all((pts @ ha.T - hb) / hn <= 0.0, axis=1)
    pts = pts[inside]
    worst = np.maximum(np.max((pts @ au.T - sb) / sn, axis=1), 0.0)
    best = worst.min()
    assert t <= best + 1e-12  # no grid point beats the LP
    near = np.min(np.hypot(pts[:, 0] - px, pts[:, 1] - py))  # unit rows: 1-Lipschitz
    assert best <= t + near + 1e-12
    # the command
    v, w, g = sf.filter_command(vr, wr, vl, wl, np.zeros(n_rows, np.intp), a, b, ba, bb, HD,
                                np.zeros(len(sb), np.intp), sa, sb, *LIMITS)  # fmt: skip
    x = np.array([v[0], HD * w[0]])
    assert g[0]
    assert np.all((ha @ x - hb) / hn <= safety_kernels.TOL + 1e-12)
    assert np.max((au @ x - sb) / sn) <= t + sf.SOFT_TOL + safety_kernels.TOL + 1e-12
    # ... and is the closest to the request among those (numpy's QP on the loosened rows)
    loose = np.r_[hb, sb + (t + sf.SOFT_TOL) * sn]
    rows_a, hard = np.vstack([ha, au])[None], np.arange(len(loose)) < len(hb)
    u = np.array([[vr[0], HD * wr[0]]])
    x_ref, ok = safety.closest_feasible_numpy(
        u, rows_a, loose[None], np.ones((1, len(loose)), bool), hard
    )
    assert ok[0]
    assert_allclose(x, x_ref[0], rtol=0, atol=1e-9)


@PROP
@given(seed=st.integers(0, 2**32 - 1), n_soft=st.integers(1, 12))
def test_min_max_violation_matches_an_exact_lp(seed: int, n_soft: int) -> None:
    """Generic rows: a square and random hard rows (maybe empty), random soft rows."""
    rng = np.random.default_rng(seed)
    n_hard = int(rng.integers(0, 10))
    ha = np.vstack(
        [[[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]], rng.normal(size=(n_hard, 2))]
    )
    hb = np.r_[rng.uniform(0.1, 1, 4), rng.uniform(-0.3, 1, n_hard)]
    sa, sb = rng.normal(size=(n_soft, 2)), rng.uniform(-1, 0.5, n_soft)
    t, x, y = safety_lp.min_max_violation(ha, hb, sa, sb)
    if t == np.inf:  # then no point meets the hard rows
        res = linprog([0, 0], ha, hb, bounds=[(None, None)] * 2, method="highs")
        assert res.status == 2
        return
    assert t == pytest.approx(lp_reference(ha, hb, sa, sb), abs=1e-9)
    assert np.all(ha @ [x, y] - hb <= 1e-10 * np.linalg.norm(ha, axis=1))


# ------------------------------------------------------------------ row sets
def test_mark_governed_and_join_rows_hand_values() -> None:
    # rows of robots 0, 1, 0: v <= 0.1, omega <= 0.5, v + omega <= 0.2; commands (0.1, 0.2)
    # and (0, 0.6): row 0 met exactly (excess 0), row 1 broken by 0.1, row 2 by 0.1
    who = np.array([0, 1, 0], np.intp)
    a = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    b = np.array([0.1, 0.5, 0.2])
    gov = np.zeros(3, np.bool_)
    row_sets.mark_governed(who[:1], a[:1], b[:1], np.array([0.1, 0.0, 0.0]), np.zeros(3), gov)
    assert not gov.any()
    row_sets.mark_governed(who, a, b, np.array([0.1, 0.0, 0.0]), np.array([0.2, 0.6, 0.0]), gov)
    assert gov.tolist() == [True, True, False]
    w, aa, bb = row_sets.join_rows(who[:2], a[:2], b[:2], who[2:], a[2:], b[2:])
    assert w.tolist() == [0, 1, 0] and (aa == a).all() and (bb == b).all()
    assert row_sets.join_rows(who, a, b, I0, A0, B0)[0] is who
    # the rows of robot 0 only, in order
    w, aa, bb = row_sets.rows_of(who, a, b, np.array([True, False, False]))
    assert w.tolist() == [0, 0] and (aa == a[[0, 2]]).all() and (bb == b[[0, 2]]).all()
    assert row_sets.rows_of(who, a, b, np.zeros(3, np.bool_))[0].shape == (0,)
