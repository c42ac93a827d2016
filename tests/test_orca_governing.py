"""ORCA rows only where the safety filter reads them (rules.orca_governing): the bound
behind the quiet pairs, the per-pair ranking, and the rows and governed robots against
all of ``orca.reciprocal``'s rows and the filter's decision."""

from __future__ import annotations

import math

import numpy as np
import pytest

from formation_control.control.pairs import neighbour_pairs
from formation_control.model import DEFAULT, RobotParams
from formation_control.rules import orca, row_sets
from formation_control.rules import orca_governing as og
from formation_control.rules import safety_filter as sf
from formation_control.rules.safety_qp import by_robot
from numpy_ref import safety

RB = RobotParams()
HD = RB.half_diagonal
DT = 0.05
LIMITS = (DEFAULT.safety.max_rows, DEFAULT.reciprocal.max_rows, DEFAULT.reciprocal.turn_max)
RADIUS = 2.0 * (HD + DEFAULT.reciprocal.margin)
HORIZON = DEFAULT.reciprocal.horizon


def test_orca_quiet_and_drift_hand_values() -> None:
    # 1.464 m apart, R 0.464, horizon 2: closing 1 m in 2 s needs 0.5 m/s; at 0.1 + 0.1
    # m/s the relative velocity lies >= 0.3 outside: a drift below 0.15 keeps the row
    assert og.orca_quiet(1.464, 0.464, 2.0, 0.2, 0.1499)
    assert not og.orca_quiet(1.464, 0.464, 2.0, 0.2, 0.1501)
    # 0.5 m apart: 0.018 m/s closes the gap, so at rest a drift below 0.009 keeps it
    assert og.orca_quiet(0.5, 0.464, 2.0, 0.0, 0.0089)
    assert not og.orca_quiet(0.5, 0.464, 2.0, 0.0, 0.0091)
    assert not og.orca_quiet(0.4, 0.464, 2.0, 0.0, 0.0)  # discs overlap: never quiet
    # ... and so do two robots driving side by side at any speed (relative speed 0)
    assert og.orca_quiet(0.5, 0.464, 2.0, 0.0, 0.0089)
    # heading +y, v 0.2, omega 1, lever 0.1: V = (-0.1, 0.2); from vel (0, 0.2): 0.1
    drift = og.command_drift(
        np.array([[0.0, 1.0]]), np.array([[0.0, 0.2]]), np.array([0.2]), np.array([1.0]), 0.1
    )
    assert drift[0] == pytest.approx(0.1, abs=1e-15)
    assert og.run_starts(np.array([0, 0, 2, 2, 2], np.intp), 4).tolist() == [0, 2, 2, 5, 5]


def test_orca_line_lies_half_the_gap_beyond_a_velocity_outside_the_obstacle() -> None:
    # the lemma behind orca_quiet: for a relative velocity rv with g = (|p| - R) / tau -
    # |rv| > 0, ORCA's half change h and normal n have n . h <= -g / 2, so a command
    # moving v_i by less than g / 2 keeps to the line; checked on 200,000 random pairs,
    # with relative velocities reaching up to the bound
    rng = np.random.default_rng(0)
    worst, count = np.inf, 0
    for _ in range(200_000):
        d = rng.uniform(RADIUS * 1.001, 3.0)
        a = rng.uniform(-np.pi, np.pi)
        px, py = d * math.cos(a), d * math.sin(a)
        top = (d - RADIUS) / HORIZON
        s = top * rng.uniform(0.0, 1.0) ** 0.3
        b = rng.uniform(-np.pi, np.pi)
        rvx, rvy = s * math.cos(b), s * math.sin(b)
        hx, hy, nx, ny = orca.orca_half_change(px, py, rvx, rvy, RADIUS, HORIZON)
        g = top - s
        worst = min(worst, -(nx * hx + ny * hy) - 0.5 * g)
        count += 1
    assert count == 200_000 and worst >= -1e-12


def _orca_crowd(seed: int, n: int = 60, side: float = 4.0) -> tuple:
    """A random crowd of 20 formations of 3 in a ``side`` m square and its ORCA arguments
    (as the step passes them), with wheel-limited commands and a fifth of the robots
    pre-governed."""
    from formation_control.control.pairs import neighbour_pairs

    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, side, (n, 2))
    vel = rng.uniform(-0.3, 0.3, (n, 2))
    th = rng.uniform(-np.pi, np.pi, n)
    heading = np.stack([np.cos(th), np.sin(th)], axis=1)
    i, j = neighbour_pairs(xy, 2.1)
    group = np.repeat(np.arange(n // 3), 3).astype(np.intp)
    rp = DEFAULT.reciprocal
    args = (xy, vel, heading, i, j, xy + rng.normal(0.0, 0.05, (n, 2)), group)
    args += (rp.horizon, DEFAULT.dynamics.lever_arm, HD, rp.astray, rp.neighbours, rp.margin)
    v, w = rng.uniform(-0.2, 0.2, n), rng.uniform(-1.0, 1.0, n)
    return args, v, w, rng.random(n) < 0.2


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_reciprocal_governing_gives_the_filter_the_same_decision(seed: int) -> None:
    # 60 robots in 4 x 4 m with random commands are a crowd: every row is made at once
    # (the lazy rows: test_reciprocal_governing_in_a_calm_crowd)
    args, v, w, hard = _orca_crowd(seed)
    full = orca.reciprocal(*args)
    want = hard.copy()
    row_sets.mark_governed(*full, v, w, want)
    gov = hard.copy()
    got = og.reciprocal_governing(*args, v, w, gov)
    assert all((g == f).all() for g, f in zip(got, full, strict=True))
    # the robots governed: those already marked and those an ORCA row governs
    assert (gov == want).all() and hard.sum() < want.sum() < len(want)
    # every governed robot's rows, bit for bit and in order; no row of a pair without one
    for r in np.flatnonzero(want):
        assert (got[1][got[0] == r] == full[1][full[0] == r]).all()
        assert (got[2][got[0] == r] == full[2][full[0] == r]).all()
    assert want[got[0]].sum() == want[full[0]].sum() < len(full[0])
    # and the filter's command (with the pre-governed robots' rows as safety rows)
    n = len(v)
    hw = np.flatnonzero(hard).astype(np.intp)
    ha, hb = np.tile([[1.0, 0.0]], (len(hw), 1)), v[hw] - 0.05  # v <= v - 0.05: broken
    ba, bb = safety.wheel_box(v, w, 0.5, 0.5, 2.0, RB.wheel_base, DT)
    req = (v, w, v, w, hw, ha, hb, ba, bb, HD)
    one_ = sf.filter_command(*req, *full, *LIMITS)
    two = sf.filter_command(*req, *got, *LIMITS)
    for x, y in zip(one_, two, strict=True):
        assert (x == y).all()
    assert one_[2].sum() == want.sum() and n == len(one_[0])


def test_reciprocal_governing_writes_no_row_when_nobody_is_governed() -> None:
    # robots at rest, apart, commanded to stay at rest: standing still is outside every
    # velocity obstacle, so no ORCA row is broken and none is written
    args, _, _, _ = _orca_crowd(5, side=9.0)  # sparse: no crowd, the rows made lazily
    n = args[0].shape[0]
    args = (args[0], np.zeros((n, 2)), *args[2:])
    full = orca.reciprocal(*args)
    z = np.zeros(n)
    gov = np.zeros(n, np.bool_)
    got = og.reciprocal_governing(*args, z, z, gov)
    assert full[0].shape[0] > 100 and got[0].shape[0] == 0 and not gov.any()
    # one robot governed by its safety rows: the rows of its pairs, its own as they were
    r = int(full[0][0])
    gov[r] = True
    got = og.reciprocal_governing(*args, z, z, gov)
    assert gov.sum() == 1 and 0 < got[0].shape[0] < full[0].shape[0]
    assert (got[1][got[0] == r] == full[1][full[0] == r]).all()
    assert (got[2][got[0] == r] == full[2][full[0] == r]).all()
    assert (got[0] == r).sum() * 2 == got[0].shape[0]


def _ranked_field(seed: int, nearest: int) -> tuple:
    """70 robots in 3 x 3 m at 1 cm (so distances tie), formations of two, slots a few
    cm off, their neighbour pairs and reciprocal_pairs' (mi, mj, keep)."""
    rng = np.random.default_rng(seed)
    n = 70
    xy = np.round(rng.uniform(0.0, 3.0, (n, 2)), 2)
    i, j = neighbour_pairs(xy, 2.1)
    group = np.repeat(np.arange(n // 2 + 1), 2)[:n].astype(np.intp)
    slot = xy + rng.normal(0.0, 0.05, (n, 2))
    return xy, i, j, group, slot, orca.reciprocal_pairs(xy, i, j, slot, group, 0.1, nearest)


@pytest.mark.parametrize(("seed", "nearest"), [(0, 10), (1, 3), (2, 2), (3, 5)])
def test_kept_is_reciprocal_pairs_keep(seed: int, nearest: int) -> None:
    # per pair, from its ends' groups, the ranking numpy does (np.lexsort) over all pairs;
    # distances rounded to 1 cm make ties, which go by pair order
    xy, i, j, group, slot, (mi, mj, keep) = _ranked_field(seed, nearest)
    n = len(xy)
    _, _, d = orca.met_pairs(xy, i, j, slot, group, 0.1)
    assert len(np.unique(d)) < len(d)  # ties
    start_i = og.run_starts(mi, n)
    start_j, order_j = by_robot(mj, n)
    ranks = (start_i, start_j, order_j, nearest)
    got = np.array([og.kept(k, mi, mj, d, *ranks) for k in range(len(mi))])
    assert (got == keep).all() and 0 < keep.sum() < len(keep)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_reciprocal_governing_in_a_calm_crowd(seed: int) -> None:
    # robots in 9 x 9 m driving straight at their own speed, commanded to keep it: most pairs are
    # quiet and never looked at; the governed robots and their rows are still exactly
    # those of all of reciprocal's rows
    args, _, _, hard = _orca_crowd(seed, side=9.0)
    xy, vel, heading = args[:3]
    n = len(xy)
    speed = np.random.default_rng(seed).uniform(0.0, 0.1, n)
    vel = heading * speed[:, None]
    args = (xy, vel, *args[2:])
    v, w = speed.copy(), np.zeros(n)
    v[:3] += 0.3  # three robots speed up hard
    mi, mj, d = orca.met_pairs(xy, args[3], args[4], args[5], args[6], args[10])
    drift = og.command_drift(heading, vel, v, w, args[8])
    sp = np.hypot(vel[:, 0], vel[:, 1])
    quiet = [
        og.orca_quiet(d[k], RADIUS, HORIZON, sp[a] + sp[b], drift[a])
        and og.orca_quiet(d[k], RADIUS, HORIZON, sp[b] + sp[a], drift[b])
        for k, (a, b) in enumerate(zip(mi, mj, strict=True))
    ]
    assert 0.3 * len(quiet) < sum(quiet) < len(quiet)
    got, full = _governs_as_reciprocal(args, v, w, hard)
    assert 0 < got[0].shape[0] < full[0].shape[0]  # only the governed robots' pairs' rows


def _governs_as_reciprocal(args: tuple, v: np.ndarray, w: np.ndarray, hard: np.ndarray):
    """reciprocal_governing's rows and all of reciprocal's, after checking that it marks
    the robots those rows govern (beyond the pre-governed ``hard``, at least one more)
    and gives each of them its rows, bit for bit and in order."""
    full = orca.reciprocal(*args)
    want = hard.copy()
    row_sets.mark_governed(*full, v, w, want)
    gov = hard.copy()
    got = og.reciprocal_governing(*args, v, w, gov)
    assert (gov == want).all() and want.sum() > hard.sum()
    for r in np.flatnonzero(want):
        assert (got[1][got[0] == r] == full[1][full[0] == r]).all()
        assert (got[2][got[0] == r] == full[2][full[0] == r]).all()
    return got, full


def test_surely_quiet_implies_orca_quiet_up_to_its_threshold() -> None:
    # random pairs, half of them within 1e-6 m of the bound: whenever the division-free
    # test passes, orca_quiet passes; just beyond the bound both pass, well inside neither
    rng = np.random.default_rng(4)
    k = 100_000
    speed = rng.uniform(0.0, 0.5, (k, 2))
    drift = rng.uniform(0.0, 0.3, (k, 2))
    reach = np.stack([og.quiet_reach(HORIZON, speed[:, c], drift[:, c]) for c in (0, 1)], 1)
    bound = RADIUS + reach[:, 0] + reach[:, 1]
    d = np.where(rng.random(k) < 0.5, bound + rng.uniform(-1e-6, 1e-6, k), rng.uniform(0, 4, k))
    sure = [og.surely_quiet(x * x, RADIUS, ra, rb) for x, (ra, rb) in zip(d, reach, strict=True)]
    quiet = [
        og.orca_quiet(x, RADIUS, HORIZON, sa + sb, max(wa, wb))
        for x, (sa, sb), (wa, wb) in zip(d, speed, drift, strict=True)
    ]
    sure, quiet = np.array(sure), np.array(quiet)
    assert (quiet[sure]).all() and 0.2 * k < sure.sum() < 0.8 * k
    # hand value: at rest with no drift the bound is R + 4 horizon QUIET_TOL (+ the pad)
    z = np.zeros(1)
    (r0,) = og.quiet_reach(2.0, z, z)
    assert r0 == pytest.approx(4e-9, rel=1e-12)
    assert og.surely_quiet((RADIUS + 1e-6) ** 2, RADIUS, r0, r0)
    assert not og.surely_quiet((RADIUS + 1e-9) ** 2, RADIUS, r0, r0)
    assert not og.surely_quiet(np.nan, RADIUS, r0, r0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_loud_pairs_are_the_met_pairs_orca_quiet_leaves(seed: int) -> None:
    # one pass over the neighbour pairs finds exactly the met pairs (orca.met_pairs) that
    # orca_quiet does not settle, in pair order, and their j ends
    args, v, w, _ = _orca_crowd(seed, side=9.0)
    xy, vel, heading, i, j, slot, group = args[:7]
    n = len(xy)
    mi, mj, d = orca.met_pairs(xy, i, j, slot, group, args[10])
    sp = np.hypot(vel[:, 0], vel[:, 1])
    rel = np.hypot(*(vel[mi] - vel[mj]).T)
    drift = og.command_drift(heading, vel, v, w, args[8])
    quiet = np.array([
        og.orca_quiet(d[k], RADIUS, HORIZON, rel[k], max(drift[a], drift[b]))
        for k, (a, b) in enumerate(zip(mi, mj, strict=True))
    ])  # fmt: skip
    away = orca.astray_robots(xy, slot, args[10])
    ends = np.zeros(n, np.bool_)
    loud, m = og.loud_pairs(xy, vel, i, j, group, away, RADIUS, HORIZON, sp, drift, ends)
    assert m == len(mi) and 0 < len(loud) < m
    assert (i[loud] == mi[~quiet]).all() and (j[loud] == mj[~quiet]).all()
    want = np.zeros(n, np.bool_)
    want[mj[~quiet]] = True
    assert (ends == want).all()


@pytest.mark.parametrize(("seed", "nearest"), [(0, 10), (1, 3), (2, 2), (3, 5)])
def test_met_rank_below_ranks_as_kept(seed: int, nearest: int) -> None:
    # the ranking among the met pairs, read from the neighbour pairs (ties at 1 cm)
    xy, i, j, group, slot, (_, _, keep) = _ranked_field(seed, nearest)
    n = len(xy)
    away = orca.astray_robots(xy, slot, 0.1)
    met = np.array(
        [orca.meets(group[a], group[b], away[a], away[b]) for a, b in zip(i, j, strict=True)]
    )
    start_i = np.searchsorted(i, np.arange(n + 1))
    start_j, order_j = by_robot(j, n)
    got = [
        og.met_rank_below(k, start_i[i[k]], start_i[i[k] + 1], order_j, True, xy, i, j,
                          group, away, nearest)
        or og.met_rank_below(k, start_j[j[k]], start_j[j[k] + 1], order_j, False, xy, i, j,
                             group, away, nearest)
        for k in np.flatnonzero(met)
    ]  # fmt: skip
    assert (np.array(got) == keep).all() and 0 < keep.sum() < len(keep)


@pytest.mark.parametrize("seed", [0, 1])
def test_reciprocal_governing_in_a_crowd_moving_together(seed: int) -> None:
    # robots in 9 x 9 m all driving along +x at 0.3 m/s (a few mm/s of scatter), commanded
    # to keep it: their speeds would make most close pairs loud, their relative speeds
    # leave them quiet; a few robots brake hard and are governed, exactly as by all of
    # reciprocal's rows
    args, _, _, hard = _orca_crowd(seed, side=9.0)
    xy = args[0]
    n = len(xy)
    rng = np.random.default_rng(seed)
    heading = np.tile([[1.0, 0.0]], (n, 1))
    vel = heading * 0.3 + rng.normal(0.0, 0.003, (n, 2))
    args = (xy, vel, heading, *args[3:])
    v, w = np.hypot(vel[:, 0], vel[:, 1]), np.zeros(n)
    v[:4] = 0.0  # four robots stop dead
    i, j = args[3], args[4]
    mi, mj, d = orca.met_pairs(xy, i, j, args[5], args[6], args[10])
    drift = og.command_drift(heading, vel, v, w, args[8])
    sp = np.hypot(vel[:, 0], vel[:, 1])
    worst = np.maximum(drift[mi], drift[mj])
    by_speeds = [og.orca_quiet(x, RADIUS, HORIZON, sp[a] + sp[b], t)
                 for x, a, b, t in zip(d, mi, mj, worst, strict=True)]  # fmt: skip
    away = orca.astray_robots(xy, args[5], args[10])
    loud, m = og.loud_pairs(xy, vel, i, j, args[6], away, RADIUS, HORIZON, sp, drift,
                            np.zeros(n, np.bool_))  # fmt: skip
    assert m == len(mi) and 0 < len(loud) < 0.3 * (m - sum(by_speeds))
    _governs_as_reciprocal(args, v, w, hard)
