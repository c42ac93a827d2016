"""Compiled default-controller force and memory rules (formation_control.rules: contact,
escape, passing, knot, exchange, estimator) against hand values and their numpy
counterparts (forces, conflict, assign, estimate and ReferenceController's compositions)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from formation_control.geometry import Shapes
from formation_control.model import DEFAULT, RobotParams, preset
from formation_control.model.state import FleetState, SlotTargets
from formation_control.rules import contact, escape, estimator, exchange, knot, passing
from numpy_ref import assign, conflict, estimate, forces
from reference_controller import BodyPairs, ReferenceController

SEEDS = range(8)


def close(a: np.ndarray, b: np.ndarray) -> None:
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)


def random_pairs(rng: np.random.Generator, n: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """K pairs of robot indices, repeats and (rarely) self pairs included."""
    return rng.integers(0, n, k).astype(np.intp), rng.integers(0, n, k).astype(np.intp)


def unit_rows(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    ang = rng.uniform(-np.pi, np.pi, shape)
    return np.stack([np.cos(ang), np.sin(ang)], axis=-1)


def controller(group: np.ndarray, **changes: float) -> ReferenceController:
    """The default preset with ``changes`` (dotted paths) for robots of formations ``group``."""
    n = group.shape[0]
    params = preset("default").replace(**changes)
    return ReferenceController(params, RobotParams(), np.zeros((n, 2)), group.astype(np.intp))


# --- contact ---------------------------------------------------------------------------
def test_contact_hand_values() -> None:
    # pair (0, 1): gain 2e-4 * (1/0.01 - 1/0.03) = 2e-4 * 66.667 = 0.013333 N along +x on 0;
    # pair (2, 1) at 0.5 mm is floored at 1 mm: 2e-4 * (1000 - 33.333) = 0.193333 N along +y
    # on 2; pair (0, 2) at 4 cm is beyond 3 cm: nothing.
    clear = np.array([0.01, 0.0005, 0.04])
    normal = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    i, j = np.array([0, 2, 0]), np.array([1, 1, 2])
    f = contact.contact_force(clear, normal, i, j, 2e-4, 0.03, 3)
    a, b = 2e-4 * (100.0 - 1 / 0.03), 2e-4 * (1000.0 - 1 / 0.03)
    close(f, [[a, 0.0], [-a, -b], [0.0, b]])
    assert abs(contact.barrier_magnitude(0.01, 2e-4, 0.03) - a) < 1e-15


@pytest.mark.parametrize("seed", SEEDS)
def test_contact_matches_numpy(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, k = 7, int(rng.integers(0, 20))
    i, j = random_pairs(rng, n, k)
    clear = rng.uniform(-0.01, 0.05, k)
    clear[: k // 4] = 0.03  # exactly at the distance: no force
    normal = unit_rows(rng, (k,))
    for gain in (2e-4, 0.0):
        ref = forces.contact_force(clear, normal, i, j, gain, 0.03, n)
        close(contact.contact_force(clear, normal, i, j, gain, 0.03, n), ref)


# --- escape ----------------------------------------------------------------------------
def test_escape_hand_values() -> None:
    # robot 0 at the origin heading +x, slot at (2, 0), obstacle 0 centred at (1, 0.1):
    # lateral = g x (p - c) = 1 * (-0.1) - 0 * (-1) = -0.1 (right of the line), normal
    # (-1, 0) so J n = (0, -1) and s J g = -(0, 1): the dot is +1, side +1, tangent (0, -1).
    # Attraction (1, 0): push = -1, w = 1 - 0.05 / 0.1 = 0.5, force 1.5 * 1 * 0.5 = 0.75
    # along (0, -1). Robot 1 is 0.5 m from everything: side 0, no force.
    xy = np.array([[0.0, 0.0], [5.0, 5.0]])
    heading = np.array([[1.0, 0.0], [1.0, 0.0]])
    slot = np.array([[2.0, 0.0], [6.0, 5.0]])
    centroid = np.array([[1.0, 0.1], [-3.0, 0.0]])
    oc = np.array([[0.05, 2.0], [0.5, 0.6]])
    on = np.array([[[-1.0, 0.0], [1.0, 0.0]], [[1.0, 0.0], [0.0, 1.0]]])
    f_att = np.array([[1.0, 0.0], [1.0, 0.0]])
    side = np.zeros(2, np.int8)
    f, s = escape.escape(xy, heading, slot, centroid, oc, on, f_att, side, 1.5, 0.1)
    close(f, [[0.0, -0.75], [0.0, 0.0]])
    assert s.dtype == np.int8 and s.tolist() == [1, 0]
    # a kept side wins: -1 turns the same force around
    f, s = escape.escape(xy, heading, slot, centroid, oc, on, f_att, np.int8([-1, 0]), 1.5, 0.1)
    close(f, [[0.0, 0.75], [0.0, 0.0]])
    assert s.tolist() == [-1, 0]
    # off, or without obstacles: zeros and the sides unchanged
    prev = np.int8([-1, 1])
    f, s = escape.escape(xy, heading, slot, centroid, oc, on, f_att, prev, 0.0, 0.1)
    assert not f.any() and s.tolist() == [-1, 1]
    f, s = escape.escape(
        xy, heading, slot, centroid[:0], oc[:, :0], on[:, :0], f_att, prev, 1.5, 0.1
    )
    assert not f.any() and s.tolist() == [-1, 1]


def test_side_fallbacks() -> None:
    # dead centre (|lateral| < 2 cm) takes +1; a normal perpendicular to the goal makes
    # the dot 0, which also takes +1; not near resets to 0
    assert escape.side_of(0.0, 0.01, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, True, 0, 0.02) == 1
    assert escape.side_of(0.0, -0.5, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0, True, 0, 0.02) == 1
    assert escape.side_of(0.0, -0.5, 1.0, 0.0, 0.0, 0.0, -1.0, 0.0, False, -1, 0.02) == 0


def _shapes(centroid: np.ndarray) -> Shapes:
    return Shapes(centroid[:, None, :], np.full(len(centroid), 0.1), ("circle",) * len(centroid))


@pytest.mark.parametrize("seed", SEEDS)
def test_escape_matches_numpy(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, k = 12, seed % 4  # seeds 0 and 4: no obstacles
    xy = rng.uniform(-1.0, 1.0, (n, 2))
    theta = rng.uniform(-np.pi, np.pi, n)
    slot = rng.uniform(-1.0, 1.0, (n, 2))
    slot[:2] = xy[:2]  # on the slot: the heading is the goal direction
    obstacles = _shapes(rng.uniform(-1.0, 1.0, (k, 2)))
    centroid = obstacles.centroid
    xy[2] = centroid[0] + 0.01 * rng.uniform(-1, 1, 2) if k else xy[2]  # dead centre
    oc = rng.uniform(-0.02, 0.2, (n, k))
    if k > 1:
        oc[3, 1] = oc[3, 0]  # a tie: the first obstacle
    on = unit_rows(rng, (n, k))
    f_att = rng.normal(size=(n, 2))
    prev = rng.integers(-1, 2, n).astype(np.int8)
    state = FleetState(xy, theta, np.zeros(n), np.zeros(n))
    slots = SlotTargets(slot, np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(n), np.zeros(n))
    for gain in (1.5, 0.0):
        ctrl = controller(np.zeros(n), **{"escape.gain": gain, "obstacles.influence": 0.1})
        ref_f, ref_s = ctrl._escape(state, slots, obstacles, oc, on, f_att, prev)
        f, s = escape.escape(xy, state.heading, slot, centroid, oc, on, f_att, prev, gain, 0.1)
        close(f, ref_f)
        assert s.dtype == np.int8
        np.testing.assert_array_equal(s, ref_s)
    # the two parts on their own
    goal = unit_rows(rng, (n,))
    normal = unit_rows(rng, (n,))
    c = rng.uniform(-1.0, 1.0, (n, 2))
    near = rng.uniform(size=n) < 0.7
    np.testing.assert_array_equal(
        escape.choose_side(xy, goal, c, normal, near, prev, 0.02),
        conflict.choose_side(xy, goal, c, normal, near, prev),
    )
    side_pm = rng.choice([-1.0, 1.0], n)
    close(
        escape.vortex_force(oc, on, f_att, side_pm, 1.5, 0.1),
        forces.vortex_force(oc, on, f_att, side_pm, 1.5, 0.1),
    )


# --- passing ---------------------------------------------------------------------------
def test_passing_hand_values() -> None:
    # robots 1 m apart head-on, attractions (2, 0) and (-2, 0): e = (1, 0), w = 1 - 1/2.5
    # = 0.6, right of e = (0, -1). Robot 0: 1 * 2 * 0.6 = 1.2 along (0, -1); robot 1:
    # -(1 * 2 * 0.6) * (0, -1) = (0, 1.2). Each steps to its own right.
    xy = np.array([[0.0, 0.0], [1.0, 0.0]])
    att = np.array([[2.0, 0.0], [-2.0, 0.0]])
    i, j = np.array([0]), np.array([1])
    none = np.zeros((0, 2))
    f = passing.passing(xy, att, i, j, np.array([0, 1]), 1.0, 2.5, none, 0.0)
    close(f, [[0.0, -1.2], [0.0, 1.2]])
    close(passing.passing_force(xy, att, i, j, 1.0, 2.5, none, 0.0), f)
    # one formation: nothing
    assert not passing.passing(xy, att, i, j, np.array([3, 3]), 1.0, 2.5, none, 0.0).any()
    # on the way (lane 0.464 m): targets 2 m ahead of each robot, the other on the line
    targets = np.array([[2.0, 0.0], [-1.0, 0.0]])
    on = passing.passing(xy, att, i, j, np.array([0, 1]), 1.0, 2.5, targets, 0.464)
    close(on, f)
    # robot 1 moved 0.5 m to the side: off robot 0's way (0.5 > 0.464), and robot 0 off
    # robot 1's way (the line from (1, 0.5) to (-1, 0.5) passes 0.5 m from robot 0)
    side = np.array([[0.0, 0.0], [1.0, 0.5]])
    t_side = np.array([[2.0, 0.0], [-1.0, 0.5]])
    assert not passing.passing(side, att, i, j, np.array([0, 1]), 1.0, 2.5, t_side, 0.464).any()
    # robot 0's target 0.5 m ahead: robot 1 at 1 m lies past it by more than the lane,
    # so only robot 1 (whose way to (-1, 0) passes through robot 0) keeps right
    short = np.array([[0.5, 0.0], [-1.0, 0.0]])
    f_short = passing.passing(xy, att, i, j, np.array([0, 1]), 1.0, 2.5, short, 0.464)
    close(f_short, [[0.0, 0.0], [0.0, 1.2]])


def test_in_way_hand_values() -> None:
    # from (0, 0) to (2, 0), lane 0.3: ahead on the line, beside, behind, past the target
    assert passing.in_way(0.0, 0.0, 2.0, 0.0, 1.0, 0.29, 0.3)
    assert not passing.in_way(0.0, 0.0, 2.0, 0.0, 1.0, 0.31, 0.3)
    assert not passing.in_way(0.0, 0.0, 2.0, 0.0, -0.1, 0.0, 0.3)
    assert passing.in_way(0.0, 0.0, 2.0, 0.0, 2.29, 0.0, 0.3)
    assert not passing.in_way(0.0, 0.0, 2.0, 0.0, 2.31, 0.0, 0.3)
    assert not passing.in_way(0.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.3)  # at the target: no way
    # rotated by 90 degrees: from (1, 1) to (1, 3), a centre at (1.2, 2) lies 0.2 off
    assert passing.in_way(1.0, 1.0, 1.0, 3.0, 1.2, 2.0, 0.3)


def test_way_direction_hand_values() -> None:
    # from (1, 1) to (4, 5): span 5 m along (0.6, 0.8); at the target: no way
    span, ux, uy = passing.way_direction(1.0, 1.0, 4.0, 5.0)
    assert (span, ux, uy) == pytest.approx((5.0, 0.6, 0.8), abs=1e-15)
    assert passing.way_direction(1.0, 1.0, 1.0, 1.0) == (0.0, 0.0, 0.0)
    # on that way: 2 m along and 0.2 m to its left (lane 0.3); 0.4 m off is beside it
    assert passing.on_way(1.0, 1.0, span, ux, uy, 1.0 + 1.2 - 0.16, 1.0 + 1.6 + 0.12, 0.3)
    assert not passing.on_way(1.0, 1.0, span, ux, uy, 1.0 + 1.2 - 0.32, 1.0 + 1.6 + 0.24, 0.3)
    assert not passing.on_way(1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.3)


def test_way_reach_bounds_every_robot_on_the_way() -> None:
    # span 2 m, lane 0.3: nothing on the way lies 2.6 m or more away; no way, no reach
    assert passing.way_reach(2.0, 0.3) == pytest.approx(2.6, rel=1e-8)
    assert passing.way_reach(2.0, 0.3) > 2.6
    assert passing.way_reach(0.0, 0.3) == -1.0 and passing.way_reach(np.nan, 0.3) == np.inf
    # random robots, targets and others, many near the way's far corners: on_way implies
    # closer than way_reach (the keep-right rule skips pairs beyond both ends' reach)
    rng = np.random.default_rng(7)
    lane = 0.464
    hits = 0
    for _ in range(50_000):
        p, t = rng.uniform(-3.0, 3.0, 2), rng.uniform(-3.0, 3.0, 2)
        span, ux, uy = passing.way_direction(p[0], p[1], t[0], t[1])
        along = rng.uniform(-0.1, span + lane + 1e-12)
        across = rng.choice([-1.0, 1.0]) * rng.uniform(0.0, lane + 1e-12)
        q = p + along * np.array([ux, uy]) + across * np.array([uy, -ux])
        if passing.on_way(p[0], p[1], span, ux, uy, q[0], q[1], lane):
            hits += 1
            assert float(np.sum((q - p) ** 2)) < passing.way_reach(span, lane) ** 2
    assert hits > 20_000


@pytest.mark.parametrize("seed", SEEDS)
def test_passing_matches_numpy(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 9
    xy = rng.uniform(0.0, 3.0, (n, 2))
    xy[1] = xy[0]  # coincident
    xy[3] = xy[2] + [5e-10, 0.0]  # closer than 1e-9
    group = rng.integers(0, 3, n).astype(np.intp)
    att = rng.normal(size=(n, 2))
    i, j = np.triu_indices(n, 1)
    i, j = i.astype(np.intp), j.astype(np.intp)
    extra_i, extra_j = random_pairs(rng, n, 5)  # repeats and reversed pairs
    i, j = np.concatenate([i, extra_i]), np.concatenate([j, extra_j])
    target = rng.uniform(0.0, 3.0, (n, 2))
    target[4] = xy[4]  # at its target: no way
    none = np.zeros((0, 2))
    for gain in (1.0, 0.0):
        close(
            passing.passing_force(xy, att, i, j, gain, 2.5, none, 0.0),
            forces.passing_force(xy, att, i, j, gain, 2.5),
        )
        close(
            passing.passing_force(xy, att, i, j, gain, 2.5, target, 0.8),
            forces.passing_force(xy, att, i, j, gain, 2.5, target, 0.8),
        )
        for on_way in (False, True):
            keys = {"passing.gain": gain, "passing.distance": 2.5, "passing.on_way": on_way}
            ctrl = controller(group, **keys)
            lane = 2.0 * (ctrl.robot.half_diagonal + 0.02) if on_way else 0.0
            close(
                passing.passing(xy, att, i, j, group, gain, 2.5, target, lane),
                ctrl._passing(xy, att, i, j, target),
            )
    e = np.zeros(0, np.intp)
    assert not passing.passing(xy, att, e, e, group, 1.0, 2.5, none, 0.0).any()


# --- knot ------------------------------------------------------------------------------
def test_knot_yield_hand_values() -> None:
    # as test_knot: knots {0, 1, 2} (0-2 at 10 cm does not touch) and {4, 5}; 3 is not
    # pinned, 6 is alone. The lowest of each knot yields.
    pinned = np.array([1, 1, 1, 0, 1, 1, 1], bool)
    i, j = np.array([0, 1, 0, 2, 5]), np.array([1, 2, 2, 3, 4])
    clear = np.array([0.02, 0.03, 0.10, 0.01, 0.05])
    touch = DEFAULT.knot.touch  # 0.06 m
    assert np.flatnonzero(knot.knot_yield(pinned, i, j, clear, touch)).tolist() == [0, 4]
    assert not knot.knot_yield(pinned, i, j, np.full(5, touch), touch).any()
    # the touch distance is an argument (knot.touch): at 0.025 m only 0-1 touches
    assert np.flatnonzero(knot.knot_yield(pinned, i, j, clear, 0.025)).tolist() == [0]
    # a chain 0-2-1: both 0 and 1 are below their only partner 2, both yield
    ones, chain_i, chain_j = np.ones(3, bool), np.array([0, 2]), np.array([2, 1])
    chain = knot.knot_yield(ones, chain_i, chain_j, np.zeros(2), touch)
    assert chain.tolist() == [True, True, False]


def test_backoff_hand_values() -> None:
    # robots 0 (group 0) and 1 (group 1) touch and are pinned; 0 draws and yields: 2 s.
    # Robot 2 is still backing off (0.5 s -> 0.45 s, not pinned); robot 3 moved last tick
    # (0.3 s -> 0.25 s); robot 4 touches 0 but is of the same group 0: no knot, 0 s.
    stuck = np.array([1, 1, 1, 1, 1], bool)
    draw = np.array([1, 1, 1, 1, 1], bool)
    v = np.array([0.0, 0.005, 0.0, 0.2, 0.0])
    w = np.zeros(5)
    prev = np.array([0.0, 0.0, 0.5, 0.3, 0.0])
    i, j, c = np.array([1, 4]), np.array([0, 0]), np.array([0.01, 0.0])
    group = np.array([0, 1, 0, 0, 0], np.intp)
    left = knot.backoff(stuck, draw, v, w, prev, i, j, c, group, 0.05, 2.0, 0.01, 0.05, 0.06)
    close(left, [2.0, 0.0, 0.45, 0.25, 0.0])


@pytest.mark.parametrize("seed", SEEDS)
def test_knot_matches_numpy(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, k = 10, int(rng.integers(0, 30))
    i, j = random_pairs(rng, n, k)
    touch = DEFAULT.knot.touch
    clear = rng.choice([0.0, 0.03, touch, 0.1], k)
    pinned = rng.uniform(size=n) < 0.7
    np.testing.assert_array_equal(
        knot.knot_yield(pinned, i, j, clear, touch),
        conflict.knot_yield(pinned, i, j, clear, touch),
    )
    # the back-off timers through ReferenceController._backoff
    group = rng.integers(0, 3, n).astype(np.intp)
    stuck, draw = rng.uniform(size=n) < 0.8, rng.uniform(size=n) < 0.8
    v = rng.choice([0.0, 0.005, -0.009, 0.01, 0.3], n)
    w = rng.choice([0.0, 0.04, -0.05, 1.0], n)
    ctrl = controller(group)
    state = FleetState(np.zeros((n, 2)), np.zeros(n), v, w)
    bodies = BodyPairs(i, j, clear, np.zeros((k, 2)), np.zeros((k, 2)), np.zeros((k, 2)))
    p = ctrl.params
    for prev in (None, rng.choice([0.0, 0.03, 0.05, 1.0], n)):
        mem = dataclasses.replace(ctrl.initial_memory(state), backoff=prev)
        ref = ctrl._backoff(stuck, draw, bodies, mem)
        assert ref is not None
        timers = np.zeros(n) if prev is None else prev
        got = knot.backoff(
            stuck,
            draw,
            v,
            w,
            timers,
            i,
            j,
            clear,
            group,
            p.dt,
            p.knot.hold,
            p.knot.pinned_speed,
            p.knot.pinned_turn,
            p.knot.touch,
        )
        close(got, ref)


@settings(max_examples=100, deadline=None)
@given(n=st.integers(2, 12), seed=st.integers(0, 2**32 - 1))
def test_every_knot_opens_at_its_lowest_robot(n: int, seed: int) -> None:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    rng = np.random.default_rng(seed)
    pinned = rng.uniform(size=n) < 0.7
    i, j = (a.astype(np.intp) for a in np.triu_indices(n, 1))
    clear = rng.uniform(0.0, 0.12, len(i))
    reach = DEFAULT.knot.touch
    yields = knot.knot_yield(pinned, i, j, clear, reach)
    np.testing.assert_array_equal(yields, conflict.knot_yield(pinned, i, j, clear, reach))
    touch = pinned[i] & pinned[j] & (clear < reach)
    graph = coo_matrix((np.ones(touch.sum()), (i[touch], j[touch])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    for comp in np.unique(label):
        members = np.flatnonzero(label == comp)
        if len(members) < 2:
            assert not yields[members].any()
        else:
            assert yields[members.min()]
    assert not yields[~pinned].any()
    assert not yields[np.maximum(i, j)[touch]].any()


# --- exchange --------------------------------------------------------------------------
def test_exchange_hand_values() -> None:
    # robots 0 at (0, 0) and 1 at (1, 0) on each other's slots: gain = 1 + 1 - 0 - 0 = 2.
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]])
    slot = np.array([[1.0, 0.0], [0.0, 0.0], [3.0, 0.0]])
    i, j = np.array([0, 1]), np.array([1, 2])
    close(exchange.swap_gain(xy, slot, i, j), [2.0, 1.0 + 0.0 - 9.0 - 4.0])
    cur = np.arange(3)
    one, none = np.zeros(3, np.intp), np.zeros(3, np.bool_)
    assert exchange.reassign(xy, slot, i, j, cur, one, none, 0.05).tolist() == [1, 0, 2]
    # of different formations: no exchange
    assert exchange.reassign(xy, slot, i, j, cur, np.array([0, 1, 1]), none, 0.05).tolist() == [
        0,
        1,
        2,
    ]
    # robot 0 leads its formation (keeps its slot): it never exchanges, whatever the gain
    lead = np.array([True, False, False])
    assert exchange.reassign(xy, slot, i, j, cur, one, lead, 0.05).tolist() == [0, 1, 2]
    assert exchange.reassign(xy, slot, i, j, cur, one, lead[::-1].copy(), 0.05).tolist() == [
        1,
        0,
        2,
    ]
    # an exact tie between (0, 1) and (1, 2): neither swaps; (3, 4) still does
    gain = np.array([0.3, 0.3, 0.2])
    a, b = np.array([0, 1, 3]), np.array([1, 2, 4])
    assert exchange.greedy_swaps(np.arange(5), a, b, gain, 0.05).tolist() == [0, 1, 2, 4, 3]
    # the larger gain wins a shared robot: (1, 2) swaps, (0, 1) waits
    gain = np.array([0.3, 0.4, 0.01])
    assert exchange.greedy_swaps(np.arange(5), a, b, gain, 0.05).tolist() == [0, 2, 1, 3, 4]


@pytest.mark.parametrize("seed", SEEDS)
def test_exchange_matches_numpy(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, k = 10, int(rng.integers(0, 25))
    i, j = random_pairs(rng, n, k)
    cur = rng.permutation(n).astype(np.intp)
    gain = rng.choice([-1.0, 0.05, 0.1, 0.2, 0.3], k)  # ties and the threshold itself
    np.testing.assert_array_equal(
        exchange.greedy_swaps(cur, i, j, gain, 0.05), assign.greedy_swaps(cur, i, j, gain, 0.05)
    )
    xy = rng.uniform(0.0, 2.0, (n, 2))
    slot = rng.uniform(0.0, 2.0, (n, 2))
    close(exchange.swap_gain(xy, slot, i, j), assign.swap_gain(xy, slot, i, j))
    group = rng.integers(0, 2, n).astype(np.intp)
    ctrl = controller(group)
    slots = SlotTargets(slot, np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(n), np.zeros(n))
    for memory in (None, cur):
        ref = ctrl._reassign(xy, slots, i, j, memory)
        current = np.arange(n) if memory is None else memory
        keeps = np.zeros(n, np.bool_)
        got = exchange.reassign(
            xy, slot, i, j, current, group, keeps, ctrl.params.exchange.min_gain
        )
        np.testing.assert_array_equal(got, ref)


# --- estimator -------------------------------------------------------------------------
def test_estimator_hand_values() -> None:
    # straight: prediction (0.1, 0, 0); halfway to the measurement (0.2, 0, 0.1):
    # (0.15, 0, 0.05). Robot 1: the measurement is 0.9 m away, so it is taken. Robot 2:
    # a quarter turn, v/omega = 2/pi: (2/pi, 2/pi, pi/2) with gain 0 (0.01 m away).
    est = np.zeros((3, 2))
    th = np.zeros(3)
    q = 2.0 / np.pi
    meas = np.array([[0.2, 0.0], [1.0, 0.0], [q + 0.01, q]])
    mth = np.array([0.1, 0.3, np.pi / 2])
    v, w = np.array([1.0, 1.0, 0.1]), np.array([0.0, 0.0, np.pi / 20])
    xy, t = estimator.blend_pose(est[:2], th[:2], meas[:2], mth[:2], v[:2], w[:2], 0.1, 0.0, 0.5)
    close(xy, [[0.15, 0.0], [1.0, 0.0]])
    close(t, [0.05, 0.3])
    xy, t = estimator.blend_pose(est[2:], th[2:], meas[2:], mth[2:], v[2:], w[2:], 10.0, 0.0, 0.0)
    close(xy, [[q, q]])
    close(t, [np.pi / 2])


@pytest.mark.parametrize("seed", SEEDS)
def test_estimator_matches_numpy(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 40
    est = rng.uniform(-2.0, 2.0, (n, 2))
    th = rng.uniform(-np.pi, np.pi, n)
    v = rng.uniform(-0.5, 0.5, n)
    w = rng.uniform(-3.0, 3.0, n)
    w[:6] = [0.0, 1e-10, -5e-10, 2e-9, np.pi / 0.05, -np.pi / 0.05]
    meas = est + v[:, None] * 0.05 + rng.normal(0.0, 0.1, (n, 2))  # some beyond RESET
    mth = th + rng.uniform(-4.0, 4.0, n)  # differences beyond pi: wrapped
    mth[6] = th[6] + np.pi
    for gain in (0.1, 1.0):
        ref = estimate.blend_pose(est, th, meas, mth, v, w, 0.05, 0.04, gain)
        got = estimator.blend_pose(est, th, meas, mth, v, w, 0.05, 0.04, gain)
        close(got[0], ref[0])
        close(got[1], ref[1])
    assert estimator.RESET == estimate.RESET
