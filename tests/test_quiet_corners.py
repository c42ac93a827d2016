"""Corner contacts measured only where they can govern (rules.corner_contacts): the axle
reach, the quiet-pair bound by hand and against every corner row of random crowds, and
the masked pair list."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from formation_control.control.pairs import neighbour_pairs
from formation_control.model import DEFAULT, RobotParams
from formation_control.rules import contacts, safety_rows
from formation_control.rules import corner_contacts as cc
from formation_control.rules.contacts import BOUND_TOL
from formation_control.rules.row_sets import GOVERN_TOL, row_excess

RB = RobotParams()  # 0.30 x 0.30 m square, accel_max 1.5 m/s^2
LEVER = DEFAULT.dynamics.lever_arm  # 0.1 m
ACCEL = 0.5 * RB.accel_max  # what the step passes the safety rows: 0.75 m/s^2
MARGIN = DEFAULT.safety.robot_reserve  # 0.03 m
DT = DEFAULT.dt  # 0.05 s
FLOOR = DEFAULT.safety.separation_depth  # 0.02 m


def _pair(gap: float) -> tuple:
    """Two squares heading +x, centres 0.30 + gap apart on x: body clearance ``gap``."""
    xy = np.array([[0.0, 0.0], [0.3 + gap, 0.0]])
    heading = np.array([[1.0, 0.0], [1.0, 0.0]])
    body = contacts.rect_vertices(xy, np.zeros(2), RB.length, RB.width)
    bp = contacts.body_pairs(
        xy, body, np.array([0]), np.array([1]), 0.0, RB.half_diagonal, 0.5, True
    )
    return xy, heading, body, bp


def test_axle_reach_hand_value() -> None:
    # axle 0.1 m behind the centre: the front corners (0.15, +-0.15) lie (0.25, 0.15) from it
    xy, heading, body, _ = _pair(0.3)
    reach = cc.axle_reach(xy, heading, body, 0.0, LEVER)
    want = math.hypot(0.25, 0.15)
    assert reach[0] == pytest.approx(want + BOUND_TOL * (1.0 + 0.1), abs=1e-15)
    assert reach[1] == pytest.approx(want + BOUND_TOL * (1.0 + 0.5), abs=1e-15)
    assert cc.axle_reach(xy, heading, body, 0.02, LEVER) - reach == pytest.approx([0.02, 0.02])


@pytest.mark.parametrize(
    ("gap", "v", "omega", "other_speed", "quiet"),
    [
        # at rest, 0.3 m apart: every row's b >= sqrt(0.75 (0.3 - 0.03)) = 0.45 m/s
        (0.3, 0.44, 0.0, 0.0, True),
        (0.3, 0.46, 0.0, 0.0, False),
        # the other at 0.5 m/s: two ticks of closing, 0.05 m, off the room: b >= 0.4062
        (0.3, 0.40, 0.0, 0.5, True),
        (0.3, 0.41, 0.0, 0.5, False),
        # turning: demand = reach 0.2915 x |omega|: 1.5 rad/s -> 0.437, 1.6 -> 0.466
        (0.3, 0.0, 1.5, 0.0, True),
        (0.3, 0.0, -1.6, 0.0, False),
        # at rest but 0.01 m apart, inside the separation depth 0.02: corners may be too
        (0.01, 0.0, 0.0, 0.0, False),
    ],
)
def test_quiet_pairs_hand_values(
    gap: float, v: float, omega: float, other_speed: float, quiet: bool
) -> None:
    xy, heading, body, (bi, bj, bclear, *_) = _pair(gap)
    assert bclear[0] == pytest.approx(gap, abs=1e-12)
    vel = np.array([[0.0, 0.0], [-other_speed, 0.0]])
    reach = cc.axle_reach(xy, heading, body, 0.0, LEVER)
    got = cc.quiet_pairs(
        bi, bj, bclear, vel, np.zeros(2), np.array([v, 0.0]), np.array([omega, 0.0]), reach,
        ACCEL, MARGIN, DT, FLOOR,
    )  # fmt: skip
    assert got.tolist() == [quiet]


def _crowd(seed: int, n: int = 80) -> tuple:
    """A random crowd of squares with velocities, turn rates and commands."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, 3.0, (n, 2))
    theta = rng.uniform(-np.pi, np.pi, n)
    heading = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    body = contacts.rect_vertices(xy, theta, RB.length, RB.width)
    i, j = neighbour_pairs(xy, 2.1)
    bp = contacts.body_pairs(xy, body, i, j, 0.0, RB.half_diagonal, 0.5, True)
    vel = rng.normal(0.0, 0.1, (n, 2))
    omega_m = rng.normal(0.0, 0.3, n)
    v, omega = rng.normal(0.0, 0.15, n), rng.normal(0.0, 0.6, n)
    return xy, heading, body, bp, vel, omega_m, v, omega


@pytest.mark.parametrize("seed", range(6))
def test_no_corner_row_of_a_quiet_pair_governs(seed: int) -> None:
    xy, heading, body, bp, vel, omega_m, v, omega = _crowd(seed)
    _quiet_rows_hold(xy, heading, body, bp, vel, omega_m, v, omega)


@pytest.mark.parametrize("seed", range(3))
def test_robots_moving_together_are_quiet_by_their_relative_speed(seed: int) -> None:
    # the crowd driving along +x at 0.4 m/s with 5 mm/s of scatter, commanded to keep
    # it: by their speeds (0.8 m/s closing) few close pairs are quiet, by their
    # relative speed most are; still no quiet pair's row governs
    xy, _, _, _, _, _, _, _ = _crowd(seed)
    n = len(xy)
    rng = np.random.default_rng(seed)
    theta = rng.normal(0.0, 0.02, n)
    heading = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    body = contacts.rect_vertices(xy, theta, RB.length, RB.width)
    i, j = neighbour_pairs(xy, 2.1)
    bp = contacts.body_pairs(xy, body, i, j, 0.0, RB.half_diagonal, 0.5, True)
    vel = heading * 0.4 + rng.normal(0.0, 0.005, (n, 2))
    omega_m, omega = rng.normal(0.0, 0.01, n), np.zeros(n)
    v = np.hypot(vel[:, 0], vel[:, 1])
    quiet = _quiet_rows_hold(xy, heading, body, bp, vel, omega_m, v, omega)
    # by the speeds alone (no relative bound: velocities whose difference is their sum)
    reach = cc.axle_reach(xy, heading, body, 0.0, LEVER)
    bi, bj, bclear = bp[0], bp[1], bp[2]
    speed = np.hypot(vel[:, 0], vel[:, 1])
    closing = speed[bi] + speed[bj] + np.abs(omega_m)[bj] * reach[bj]
    cap = np.sqrt(np.maximum(bclear - MARGIN - 2 * DT * closing, 0.0) * ACCEL)
    by_speeds = (bclear >= FLOOR) & (v[bi] <= cap)
    assert quiet.sum() > by_speeds.sum() + 30


def _quiet_rows_hold(xy, heading, body, bp, vel, omega_m, v, omega) -> np.ndarray:
    """quiet_pairs of the body pairs bp, after checking that every row of the quiet
    pairs holds at the command (v, omega)."""
    bi, bj, bclear, bnormal, bpi, bpj = bp
    reach = cc.axle_reach(xy, heading, body, 0.0, LEVER)
    quiet = cc.quiet_pairs(bi, bj, bclear, vel, omega_m, v, omega, reach, ACCEL, MARGIN, DT, FLOOR)
    assert 20 < quiet.sum() < len(quiet)
    # every row of the quiet pairs, their bodies' and all their corners', holds
    ci, cj, clear, normal, pi, pj = cc.pair_corners(
        body, bi, bj, bclear, bnormal, bpi, bpj, 0.0, DEFAULT.safety.corner_reach, quiet, quiet
    )
    assert len(ci) > quiet.sum() + 100  # corners came with them
    n = len(xy)
    none, none2 = np.zeros((n, 0)), np.zeros((n, 0, 2))  # no obstacles
    who, a, b = safety_rows.constraints(
        xy, heading, vel, omega_m, ci, cj, clear, normal, pi, pj, none, none2, none2,
        ACCEL, MARGIN, 0.06, DT, LEVER, 0.5, 0.5,
        np.zeros(0, np.intp), np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2)),
    )  # fmt: skip
    excess = np.array(
        [row_excess(a[k, 0], a[k, 1], b[k], v[w], omega[w]) for k, w in enumerate(who)]
    )
    assert len(who) == 2 * (clear < 0.5).sum() and excess.max() <= GOVERN_TOL
    assert clear.min() >= FLOOR
    assert excess.max() > -0.2  # some quiet row comes within 0.2 m/s of governing
    return quiet


def test_pair_corners_masks_keep_the_full_lists_order() -> None:
    xy, heading, body, bp, *_ = _crowd(9)
    bi = bp[0]
    reach = DEFAULT.safety.corner_reach
    every = np.ones(len(bi), np.bool_)
    full = cc.pair_corners(body, *bp, 0.0, reach, every, every)
    rng = np.random.default_rng(3)
    listed = rng.random(len(bi)) < 0.5
    cornered = listed & (rng.random(len(bi)) < 0.5)
    got = cc.pair_corners(body, *bp, 0.0, reach, listed, cornered)
    # the listed pairs, then the corners of the cornered ones, as in the full list (whose
    # corner rows come pair by pair, in pair order)
    m = len(bi)
    owner, c = [], m
    for r in range(m):
        while c < len(full[0]) and (full[0][c], full[1][c]) == (bi[r], bp[1][r]):
            owner.append(r)
            c += 1
    assert c == len(full[0]) and len(owner) > 10
    keep = np.concatenate([np.flatnonzero(listed), m + np.flatnonzero(cornered[owner])])
    for g, f in zip(got, full, strict=True):
        assert_array_equal(g, f[keep])


@pytest.mark.parametrize("seed", [0, 1])
def test_body_pairs_within_are_exact_near_and_a_lower_bound_beyond(seed: int) -> None:
    xy, heading, body, full, *_ = _crowd(seed)
    i, j = neighbour_pairs(xy, 2.1)
    n = len(xy)
    group = np.repeat(np.arange(n // 2), 2).astype(np.intp)  # formations of two
    value, other = 0.06, 0.15
    args = (xy, body, i, j, 0.0, RB.half_diagonal, 0.5, True, 0.3, group, value, other)
    got = contacts.body_pairs_within(*args)
    *lists, exact = got
    assert 0 < exact.sum() < len(exact)
    for g, f in zip(lists[:2], full[:2], strict=True):
        assert_array_equal(g, f)  # the same pairs
    for g, f in zip(lists[2:], full[2:], strict=True):
        assert_array_equal(g[exact], f[exact])  # measured where read, bit for bit
    clear = lists[2]
    # elsewhere a lower bound, at or beyond every reach a rule compares it with
    across = group[lists[0]] != group[lists[1]]
    assert (clear[~exact] <= full[2][~exact]).all() and (clear[~exact] >= value).all()
    assert (clear[~exact & across] >= other).all()
    # every clearance a rule reads is measured: below value, or below other across
    assert exact[full[2] < value].all() and exact[(full[2] < other) & across].all()
    # the projection bound spares pairs inside the corner reach: fewer measured than
    # the pairs whose discs come within it
    d = np.hypot(*(xy[lists[1]] - xy[lists[0]]).T)
    within = d < 2 * RB.half_diagonal + 0.3
    assert exact.sum() < within.sum() and exact[~within].sum() == 0
    # aligned squares side by side 0.1 m apart: the bound is the gap, no measuring
    two = np.array([[0.0, 0.0], [0.4, 0.0]])
    sq = contacts.rect_vertices(two, np.zeros(2), RB.length, RB.width)
    pair = np.array([0], np.intp), np.array([1], np.intp)
    one = contacts.body_pairs_within(
        two, sq, *pair, 0.0, RB.half_diagonal, 0.5, True, 0.3, np.zeros(2, np.intp), 0.06, 0.15
    )
    assert not one[6][0] and one[2][0] == pytest.approx(0.1, abs=1e-6) and one[2][0] < 0.1
    # ... unless the rules read 0.1 m: then measured
    one = contacts.body_pairs_within(
        two, sq, *pair, 0.0, RB.half_diagonal, 0.5, True, 0.3, np.zeros(2, np.intp), 0.11, 0.15
    )
    assert one[6][0] and one[2][0] == pytest.approx(0.1, abs=1e-15)
    # coincident centres (no direction) and a corner that is not finite: measured
    same = np.zeros((2, 2))
    sq0 = contacts.rect_vertices(same, np.zeros(2), RB.length, RB.width)
    for pts, cores in ((same, sq0), (two, np.where([[[True]], [[False]]], np.nan, sq))):
        got = contacts.body_pairs_within(
            pts, cores, *pair, 0.0, RB.half_diagonal, 0.5, True, 0.3, np.zeros(2, np.intp),
            0.06, 0.15,
        )  # fmt: skip
        want = contacts.body_pairs(pts, cores, *pair, 0.0, RB.half_diagonal, 0.5, True)
        assert got[6][0] and np.array_equal(got[2], want[2], equal_nan=True)
        assert pts is not same or got[2][0] == pytest.approx(-0.3)  # full overlap
    # measured on demand, in place: then the lists are body_pairs' own
    cl, nm, pa, pb = (x.copy() for x in lists[2:])
    contacts.refine_pairs(body, lists[0], lists[1], 0.0, ~exact, exact, cl, nm, pa, pb)
    assert exact.all()
    for g, f in zip((cl, nm, pa, pb), full[2:], strict=True):
        assert_array_equal(g, f)
