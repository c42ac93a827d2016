"""Tests for formation_control.forces (eqs. 1-4): hand values, symmetry properties of the
whole controller step, and agreement of the vectorised kernels with plain loops."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from formation_control import geometry
from formation_control import model as params
from formation_control.control.fleet import FleetController
from formation_control.model.state import FleetState, SlotTargets
from numpy_ref import forces
from numpy_ref.neighbours import neighbour_pairs
from reference_controller import obstacle_clearance

PROP = settings(max_examples=40, deadline=None)
LOOP = settings(max_examples=60, deadline=None)
SEEDS = st.integers(0, 2**32 - 1)
I1 = I2 = I3 = 0.15
MU = RHO = SIGMA = 0.05


def arr(*rows: object) -> np.ndarray:
    return np.array(rows, dtype=float)


def idx(*values: int) -> np.ndarray:
    return np.array(values, dtype=np.intp)


# ==================================================================== eq. 1 hand values


def test_eq1_attraction_paper_hand_value() -> None:
    # robot at the origin at rest, slot at (3, 4) moving with (0.1, 0) m/s:
    # d = 5, u = (0.6, 0.8), v_r = 0.1 * 0.6 = 0.06, v_ir = 0
    # |F| = I1 * 5 + mu * (0.06 - 0) = 0.75 + 0.003 = 0.753, F = 0.753 * u
    f = forces.attraction_paper(arr([0, 0]), arr([0, 0]), arr([3, 4]), arr([0.1, 0]), I1, MU)
    assert_allclose(f, [[0.753 * 0.6, 0.753 * 0.8]], rtol=0, atol=1e-15)
    assert_allclose(np.linalg.norm(f), 0.753, rtol=1e-14)


def test_eq1_attraction_paper_only_projected_velocity_counts() -> None:
    # robot at the origin moving with (0.2, 0.2), slot at (2, 0) at rest: u = (1, 0),
    # v_r = 0, v_ir = 0.2 (the sideways 0.2 is ignored): |F| = 0.15 * 2 - 0.05 * 0.2 = 0.29
    f = forces.attraction_paper(arr([0, 0]), arr([0.2, 0.2]), arr([2, 0]), arr([0, 0]), I1, MU)
    assert_allclose(f, [[0.29, 0.0]], atol=1e-15)


def test_eq1_attraction_paper_zero_on_the_slot() -> None:
    # d = 0: the direction is undefined, the force is zero (and not NaN), whatever the speeds
    f = forces.attraction_paper(arr([1, 2]), arr([0.3, 0]), arr([1, 2]), arr([0, 0.4]), I1, MU)
    assert np.array_equal(f, np.zeros((1, 2)))


def test_eq1_attraction_pd_hand_values_with_saturation() -> None:
    xy, vel = arr([0, 0]), arr([0, 0.2])
    slot, slot_vel, slot_acc = arr([3, 4]), arr([0.1, 0]), arr([0.5, 0])
    # spring I1 * (3, 4) = (0.45, 0.60), |spring| = 0.75
    # damper mu * ((0.1, 0) - (0, 0.2)) = (0.005, -0.010); feed-forward M a* = (0.0125, 0)
    # unlimited: (0.45 + 0.005 + 0.0125, 0.60 - 0.010) = (0.4675, 0.59)
    f = forces.attraction_pd(xy, vel, slot, slot_vel, slot_acc, I1, MU, 0.025)
    assert_allclose(f, [[0.4675, 0.59]], atol=1e-15)
    # limit 0.3 N: spring scaled to 0.3 * (0.6, 0.8) = (0.18, 0.24); damper and M a* unchanged
    # -> (0.18 + 0.005 + 0.0125, 0.24 - 0.010) = (0.1975, 0.23)
    f = forces.attraction_pd(xy, vel, slot, slot_vel, slot_acc, I1, MU, 0.025, limit=0.3)
    assert_allclose(f, [[0.1975, 0.23]], atol=1e-15)
    # a limit above |spring| (1 N > 0.75 N) changes nothing
    f = forces.attraction_pd(xy, vel, slot, slot_vel, slot_acc, I1, MU, 0.025, limit=1.0)
    assert_allclose(f, [[0.4675, 0.59]], atol=1e-15)


def test_eq1_attraction_pd_distance_term_equals_eq1() -> None:
    # with all velocities and accelerations zero both variants are I1 * (p* - p)
    rng = np.random.default_rng(1)
    xy, slot = rng.normal(size=(7, 2)), rng.normal(size=(7, 2))
    z = np.zeros((7, 2))
    pd = forces.attraction_pd(xy, z, slot, z, z, I1, MU, 0.025)
    paper = forces.attraction_paper(xy, z, slot, z, I1, MU)
    assert_allclose(pd, paper, atol=1e-15)
    assert_allclose(pd, I1 * (slot - xy), atol=1e-15)


# ==================================================================== eq. 2 hand values


def two_robots(dist: float, v0: float = 0.0, v1: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    return arr([0, 0], [dist, 0]), arr([v0, 0], [v1, 0])


def nb(xy: np.ndarray, vel: np.ndarray, **kw: object) -> np.ndarray:
    return forces.neighbour_force(xy, vel, idx(0), idx(1), arr(0.4), I2, RHO, **kw)  # type: ignore[arg-type]


def test_eq2_attractive_above_rest_length() -> None:
    # d = 0.5 > L = 0.4: F = I2 (0.5 - 0.4) = 0.015 N, each towards the other
    f = nb(*two_robots(0.5))
    assert_allclose(f, [[0.015, 0.0], [-0.015, 0.0]], atol=1e-15)


def test_eq2_repulsive_below_rest_length() -> None:
    # d = 0.3 < L = 0.4: F = I2 (0.3 - 0.4) = -0.015 N, each away from the other
    f = nb(*two_robots(0.3))
    assert_allclose(f, [[-0.015, 0.0], [0.015, 0.0]], atol=1e-15)


def test_eq2_zero_at_rest_length() -> None:
    f = nb(*two_robots(0.4))
    assert_allclose(f, np.zeros((2, 2)), atol=1e-15)


def test_eq2_closing_velocity_is_damped() -> None:
    # d = 0.5, robot 0 at +0.1, robot 1 at -0.1 m/s: closing speed (v_0 - v_1) . u = 0.2
    # F = 0.015 - rho * 0.2 = 0.015 - 0.010 = 0.005 N (still attractive, but weaker)
    f = nb(*two_robots(0.5, 0.1, -0.1))
    assert_allclose(f, [[0.005, 0.0], [-0.005, 0.0]], atol=1e-15)
    # opening at 0.2 m/s: F = 0.015 + 0.010 = 0.025 N
    f = nb(*two_robots(0.5, -0.1, 0.1))
    assert_allclose(f, [[0.025, 0.0], [-0.025, 0.0]], atol=1e-15)
    # a common velocity of both robots does not count
    f = nb(*two_robots(0.5, 0.3, 0.3))
    assert_allclose(f, [[0.015, 0.0], [-0.015, 0.0]], atol=1e-15)


def test_eq2_repulsive_only_mode() -> None:
    # above the rest length: zero, even while closing fast
    assert np.array_equal(nb(*two_robots(0.5), repulsive_only=True), np.zeros((2, 2)))
    assert np.array_equal(nb(*two_robots(0.5, 1.0, -1.0), repulsive_only=True), np.zeros((2, 2)))
    # d = 0.3, at rest: the spring pushes, -0.015 N
    f = nb(*two_robots(0.3), repulsive_only=True)
    assert_allclose(f, [[-0.015, 0.0], [0.015, 0.0]], atol=1e-15)
    # d = 0.3, closing at 0.2 m/s: -0.015 - 0.010 = -0.025 N
    f = nb(*two_robots(0.3, 0.1, -0.1), repulsive_only=True)
    assert_allclose(f, [[-0.025, 0.0], [0.025, 0.0]], atol=1e-15)
    # d = 0.3, opening at 0.2 m/s: the damper is off (it would pull them together)
    f = nb(*two_robots(0.3, -0.1, 0.1), repulsive_only=True)
    assert_allclose(f, [[-0.015, 0.0], [0.015, 0.0]], atol=1e-15)


def test_eq2_part_repulsive_keeps_only_pushing_pairs() -> None:
    # attractive pair (d = 0.5): dropped
    assert np.array_equal(nb(*two_robots(0.5), part="repulsive"), np.zeros((2, 2)))
    # repulsive pair (d = 0.3): kept, -0.015 N
    f = nb(*two_robots(0.3), part="repulsive")
    assert_allclose(f, [[-0.015, 0.0], [0.015, 0.0]], atol=1e-15)
    # d = 0.5 but closing at 1 m/s: 0.015 - 0.05 = -0.035 N pushes, so it is kept
    f = nb(*two_robots(0.5, 0.5, -0.5), part="repulsive")
    assert_allclose(f, [[-0.035, 0.0], [0.035, 0.0]], atol=1e-15)


def test_eq2_three_robots_sum_on_the_middle_one() -> None:
    # robots at x = 0, 0.5, 1.1 (pairs 0-1 and 1-2): robot 1 is pulled back by 0.015 N
    # (d = 0.5) and forward by I2 (0.6 - 0.4) = 0.03 N: net +0.015 N
    xy = arr([0, 0], [0.5, 0], [1.1, 0])
    f = forces.neighbour_force(xy, np.zeros((3, 2)), idx(0, 1), idx(1, 2), arr(0.4, 0.4), I2, RHO)
    assert_allclose(f, [[0.015, 0], [0.015, 0], [-0.03, 0]], atol=1e-15)


def test_eq2_no_pairs_gives_zero() -> None:
    f = forces.neighbour_force(arr([0, 0], [1, 0]), np.zeros((2, 2)), idx(), idx(), arr(), I2, RHO)
    assert np.array_equal(f, np.zeros((2, 2)))


# ==================================================================== eq. 3 hand values


def test_eq3_obstacle_force_hand_values() -> None:
    # one robot, three obstacles, d0 = 0.4:
    #  k=0: c = 0.1, normal (1, 0), robot moving (-0.2, 0) -> v_ik = 0.2 towards it:
    #       |F| = 0.15 (0.4 - 0.1) + 0.05 * 0.2 = 0.045 + 0.010 = 0.055 along (1, 0)
    #  k=1: c = 0.5 > d0: zero
    #  k=2: c = 0.3, normal (0, 1), v_ik = -vel . n = 0: |F| = 0.15 * 0.1 = 0.015 along (0, 1)
    clear = arr([0.1, 0.5, 0.3])
    normal = np.array([[[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]]])
    f = forces.obstacle_force(clear, normal, arr([-0.2, 0]), I3, SIGMA, 0.4)
    assert_allclose(f, [[0.055, 0.015]], atol=1e-15)


def test_eq3_obstacle_force_zero_beyond_influence() -> None:
    normal = np.array([[[0.6, 0.8]]])
    for c in (0.4, 0.41, 3.0):
        f = forces.obstacle_force(arr([c]), normal, arr([-1.0, -1.0]), I3, SIGMA, 0.4)
        assert np.array_equal(f, np.zeros((1, 2))), c


def test_eq3_obstacle_force_clipped_at_zero_when_receding() -> None:
    # c = 0.35: I3 (0.4 - 0.35) = 0.0075; moving away at 1 m/s: sigma v_ik = -0.05
    # 0.0075 - 0.05 < 0 -> clipped to 0 (a repulsion never attracts)
    normal = np.array([[[1.0, 0.0]]])
    f = forces.obstacle_force(arr([0.35]), normal, arr([1.0, 0]), I3, SIGMA, 0.4)
    assert np.array_equal(f, np.zeros((1, 2)))
    # moving away slowly (0.1 m/s): 0.0075 - 0.005 = 0.0025 N
    f = forces.obstacle_force(arr([0.35]), normal, arr([0.1, 0]), I3, SIGMA, 0.4)
    assert_allclose(f, [[0.0025, 0.0]], atol=1e-15)


def test_eq3_obstacle_force_when_penetrating() -> None:
    # c = -0.1 (overlap): 0.15 (0.4 + 0.1) = 0.075 N along the normal
    normal = np.array([[[0.0, -1.0]]])
    f = forces.obstacle_force(arr([-0.1]), normal, arr([0, 0]), I3, SIGMA, 0.4)
    assert_allclose(f, [[0.0, -0.075]], atol=1e-15)


def test_eq3_no_obstacles() -> None:
    f = forces.obstacle_force(np.zeros((3, 0)), np.zeros((3, 0, 2)), np.ones((3, 2)), 1, 1, 1)
    assert np.array_equal(f, np.zeros((3, 2)))


# ========================================================= barriers and eq. 4 hand values


def test_contact_force_hand_values() -> None:
    # gain 2e-4 N m, distance 0.03 m
    #  pair (0, 1): c = 0.01 -> 2e-4 (1/0.01 - 1/0.03) = 2e-4 * 66.667 = 0.0133333 N
    #  pair (1, 2): c = 0.0 -> c clamped to 1 mm: 2e-4 (1000 - 33.333) = 0.1933333 N
    #  pair (0, 2): c = 0.05 > 0.03 -> 0
    clear = arr(0.01, 0.0, 0.05)
    normal = arr([-1, 0], [0, 1], [1, 0])  # from j's body towards i's
    f = forces.contact_force(clear, normal, idx(0, 1, 0), idx(1, 2, 2), 2e-4, 0.03, 3)
    m01 = 2e-4 * (1 / 0.01 - 1 / 0.03)
    m12 = 2e-4 * (1 / 1e-3 - 1 / 0.03)
    assert_allclose(m01, 0.0133333333, rtol=1e-8)
    assert_allclose(m12, 0.1933333333, rtol=1e-8)
    expected = [[-m01, 0.0], [m01, m12], [0.0, -m12]]
    assert_allclose(f, expected, atol=1e-15)
    assert_allclose(f.sum(axis=0), 0.0, atol=1e-15)


def test_contact_force_off_and_empty() -> None:
    clear, normal = arr(0.0), arr([1, 0])
    assert np.array_equal(
        forces.contact_force(clear, normal, idx(0), idx(1), 0.0, 0.03, 2), np.zeros((2, 2))
    )
    assert np.array_equal(
        forces.contact_force(arr(), np.zeros((0, 2)), idx(), idx(), 1.0, 0.03, 2),
        np.zeros((2, 2)),
    )


def test_obstacle_barrier_hand_values() -> None:
    # robot 0: c = 0.02 -> 2e-4 (50 - 33.333) = 0.0033333 N along (0, 1); c = 0.1 -> 0
    # robot 1: c = -0.05 (inside) -> clamped to 1 mm: 0.1933333 N along (-1, 0)
    clear = arr([0.02, 0.1], [-0.05, 0.5])
    normal = np.array([[[0.0, 1.0], [1.0, 0.0]], [[-1.0, 0.0], [0.0, 1.0]]])
    f = forces.obstacle_barrier(clear, normal, 2e-4, 0.03)
    m0 = 2e-4 * (1 / 0.02 - 1 / 0.03)
    m1 = 2e-4 * (1 / 1e-3 - 1 / 0.03)
    assert_allclose(m0, 0.00333333333, rtol=1e-8)
    assert_allclose(f, [[0.0, m0], [-m1, 0.0]], atol=1e-15)


def test_eq4_resultant_sums_parts() -> None:
    a, b, c = arr([1, 2], [3, 4]), arr([0.5, -1], [0, 0]), arr([-1, 0], [0.25, 0.25])
    assert_allclose(forces.resultant(a, b, c), [[0.5, 1.0], [3.25, 4.25]], atol=1e-15)
    assert_allclose(forces.resultant(a), a, atol=0)


def test_eq4_resultant_zeroes_nan_and_inf() -> None:
    a = arr([np.nan, 1.0], [np.inf, -np.inf], [1.0, 2.0])
    b = arr([1.0, 1.0], [1.0, 1.0], [1.0, 1.0])
    out = forces.resultant(a, b)
    assert np.all(np.isfinite(out))
    assert_allclose(out, [[0.0, 2.0], [0.0, 0.0], [2.0, 3.0]], atol=0)


def test_unit_fallback_and_zero() -> None:
    v = arr([3, 4], [0, 0], [1e-13, 0])
    u, n = forces.unit(v)
    assert_allclose(n, [5.0, 0.0, 1e-13])
    assert_allclose(u, [[0.6, 0.8], [0, 0], [0, 0]], atol=1e-15)
    u, _ = forces.unit(v, arr([0, 1], [0, 1], [0, 1]))
    assert_allclose(u, [[0.6, 0.8], [0, 1], [0, 1]], atol=1e-15)


# ============================================================ property: Newton's third law


@PROP
@given(seed=SEEDS, n=st.integers(2, 9), repulsive_only=st.booleans())
def test_neighbour_force_newton_third_law(seed: int, n: int, repulsive_only: bool) -> None:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-1.5, 1.5, (n, 2))
    if n > 2:
        xy[2] = xy[1]  # one exactly coincident pair
    vel = rng.uniform(-0.5, 0.5, (n, 2))
    i, j = np.triu_indices(n, 1)
    i, j = i.astype(np.intp), j.astype(np.intp)
    rest = rng.uniform(0.1, 1.0, len(i))
    f = forces.neighbour_force(xy, vel, i, j, rest, I2, RHO, repulsive_only)
    assert np.all(np.isfinite(f))
    assert_allclose(f.sum(axis=0), 0.0, atol=1e-13)
    # every pair on its own: equal and opposite, along the line between them
    for k in range(len(i)):
        fk = forces.neighbour_force(xy, vel, i[k : k + 1], j[k : k + 1], rest[k : k + 1], I2, RHO)
        assert_allclose(fk[i[k]], -fk[j[k]], atol=1e-15)
        d = xy[j[k]] - xy[i[k]]
        assert abs(fk[i[k], 0] * d[1] - fk[i[k], 1] * d[0]) < 1e-13
        others = np.setdiff1d(np.arange(n), [i[k], j[k]])
        assert np.array_equal(fk[others], np.zeros((len(others), 2)))


@PROP
@given(seed=SEEDS, n=st.integers(2, 6))
def test_contact_force_newton_third_law(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-0.3, 0.3, (n, 2))
    theta = rng.uniform(-np.pi, np.pi, n)
    body = geometry.rect_vertices(xy, theta, 0.3, 0.3)
    i, j = (a.astype(np.intp) for a in np.triu_indices(n, 1))
    c, nrm, _, _ = geometry.clearance(body[i], 0.0, body[j], 0.0)
    f = forces.contact_force(c, nrm, i, j, 2e-4, 0.03, n)
    assert np.all(np.isfinite(f))
    assert_allclose(f.sum(axis=0), 0.0, atol=1e-12)


# ====================================================== helpers: random controller scenes


def random_obstacles(rng: np.random.Generator, k: int, span: float = 2.0) -> geometry.Shapes:
    parts = []
    for _ in range(k):
        kind = rng.integers(0, 3)
        c = rng.uniform(-span, span, 2)
        if kind == 0:
            parts.append(geometry.circle(c, rng.uniform(0.05, 0.4)))
        elif kind == 1:
            parts.append(
                geometry.rectangle(
                    c, rng.uniform(0.1, 0.8), rng.uniform(0.1, 0.8), rng.uniform(-3, 3)
                )
            )
        else:
            parts.append(geometry.wall(c, c + rng.uniform(-0.8, 0.8, 2), rng.uniform(0.02, 0.2)))
    return geometry.concat(*parts)


def random_scene(
    rng: np.random.Generator, n: int, k: int
) -> tuple[FleetState, SlotTargets, geometry.Shapes, np.ndarray]:
    xy = rng.uniform(-2.0, 2.0, (n, 2))
    theta = rng.uniform(-np.pi, np.pi, n)
    state = FleetState(xy, theta, rng.uniform(-0.3, 0.3, n), rng.uniform(-1.0, 1.0, n))
    offsets = rng.uniform(-0.6, 0.6, (n, 2))
    centre = rng.uniform(-1.0, 1.0, 2)
    heading = float(rng.uniform(-np.pi, np.pi))
    c, s = np.cos(heading), np.sin(heading)
    slots = SlotTargets(
        xy=centre + offsets @ np.array([[c, s], [-s, c]]),
        vel=rng.uniform(-0.2, 0.2, (n, 2)),
        acc=rng.uniform(-0.1, 0.1, (n, 2)),
        heading=np.full(n, heading),
        rate=np.full(n, float(rng.uniform(-0.3, 0.3))),
    )
    return state, slots, random_obstacles(rng, k), offsets


def rot(phi: float) -> np.ndarray:
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


def move_world(
    state: FleetState,
    slots: SlotTargets,
    obstacles: geometry.Shapes,
    phi: float,
    shift: np.ndarray,
) -> tuple[FleetState, SlotTargets, geometry.Shapes]:
    """Rotate the whole world by phi about the origin, then translate it by shift."""
    r = rot(phi)
    st2 = FleetState(state.xy @ r.T + shift, state.theta + phi, state.v, state.omega)
    sl2 = SlotTargets(
        xy=slots.xy @ r.T + shift,
        vel=slots.vel @ r.T,
        acc=slots.acc @ r.T,
        heading=slots.heading + phi,
        rate=slots.rate,
    )
    ob2 = geometry.Shapes(obstacles.vertices @ r.T + shift, obstacles.radius, obstacles.kind)
    return st2, sl2, ob2


def run_steps(
    ctrl: FleetController,
    state: FleetState,
    slots: SlotTargets,
    obstacles: geometry.Shapes,
    steps: int,
) -> list[tuple[object, object]]:
    """A few ticks at fixed slots with the plant driven by the commands (no noise)."""
    from formation_control.sim.plant import integrate_unicycle

    mem = ctrl.initial_memory(state)
    out = []
    for _ in range(steps):
        cmd, mem, diag = ctrl.step(state, slots, obstacles, mem, np.random.default_rng(0))
        out.append((cmd, diag))
        xy, th = integrate_unicycle(state.xy, state.theta, cmd.v, cmd.omega, ctrl.params.dt)
        state = FleetState(xy, th, cmd.v, cmd.omega)
    return out


DIAG_VECTORS = ("attraction", "neighbour", "obstacle", "feedback")
PRESET_NAMES = ("paper", "default")
# (preset, changes, tolerance). Slot relaxation brackets the exit shift on a grid whose step
# is the obstacle's axis-aligned bounding-box diagonal / 2304 (relax._exit_shift), and that
# box depends on the world's orientation: relaxed slots then move by up to ~1e-4 m under a
# rotation, so the default preset with relaxation is checked with a looser tolerance.
#
# kp = 0 in the default variants: while two bodies overlap by more than the 1 mm clamp of the
# contact barrier its magnitude is constant, |F^ip_t+1| = |F^ip_t| up to round-off, and
# eq. 10's strict "is growing" test then flips on 1e-18 differences, switching a
# kp (F^ip_t+1 - F^ip_t) term of ~0.01 N on or off (see test_conflict.py,
# test_repulsion_feedback_not_triggered_by_round_off). Found here with seed=140042, n=4,
# k=0, ("default", {"relaxation.enabled": False}), phi=0, (dx, dy) = (0, 1).
#
# detours.enabled = False: the detour's clearance field is sampled on an axis-aligned grid, so a
# detour rotates with the world only to the grid's resolution (test_navigate.py checks that).
VARIANTS = (
    ("paper", {}, 1e-9),
    ("default", {"relaxation.enabled": False, "detours.enabled": False, "conflict.kp": 0.0}, 1e-9),
    ("default", {"detours.enabled": False, "conflict.kp": 0.0}, 5e-4),
)


def controller(name: str, offsets: np.ndarray, **changes: object) -> FleetController:
    # tau = 0: the eq. 9 draw is a world-frame random vector and would break the symmetry
    p = params.preset(name).replace(**{"conflict.tau": 0.0}, **changes)
    return FleetController(p, params.RobotParams(), offsets)


# ============================================ property: symmetries of the controller step


@PROP
@given(
    seed=SEEDS,
    n=st.integers(1, 5),
    k=st.integers(0, 3),
    variant=st.sampled_from(VARIANTS),
    phi=st.floats(-np.pi, np.pi),
    dx=st.floats(-5, 5),
    dy=st.floats(-5, 5),
)
def test_controller_forces_translate_and_rotate_with_the_world(
    seed: int, n: int, k: int, variant: tuple, phi: float, dx: float, dy: float
) -> None:
    name, changes, tol = variant
    rng = np.random.default_rng(seed)
    state, slots, obstacles, offsets = random_scene(rng, n, k)
    ctrl = controller(name, offsets, **changes)
    r = rot(phi)
    base = run_steps(ctrl, state, slots, obstacles, 3)
    moved = run_steps(ctrl, *move_world(state, slots, obstacles, phi, np.array([dx, dy])), 3)
    for (cmd0, d0), (cmd1, d1) in zip(base, moved, strict=True):
        # forces are world vectors: they rotate with the world, translation does nothing
        for name_ in DIAG_VECTORS:
            assert_allclose(getattr(d1, name_), getattr(d0, name_) @ r.T, atol=tol, err_msg=name_)
        assert_allclose(d1.total - d1.disturbance, (d0.total - d0.disturbance) @ r.T, atol=tol)
        # wheel commands are body-frame quantities: unchanged
        assert_allclose(cmd1.left, cmd0.left, atol=tol)
        assert_allclose(cmd1.right, cmd0.right, atol=tol)


@PROP
@given(seed=SEEDS, n=st.integers(1, 4), k=st.integers(0, 3), dx=st.floats(-5, 5))
def test_default_controller_translation_exact_even_with_relaxation(
    seed: int, n: int, k: int, dx: float
) -> None:
    rng = np.random.default_rng(seed)
    state, slots, obstacles, offsets = random_scene(rng, n, k)
    ctrl = controller("default", offsets, **{"conflict.kp": 0.0})
    base = run_steps(ctrl, state, slots, obstacles, 2)
    moved = run_steps(ctrl, *move_world(state, slots, obstacles, 0.0, np.array([dx, -dx])), 2)
    for (cmd0, d0), (cmd1, d1) in zip(base, moved, strict=True):
        for name_ in (*DIAG_VECTORS, "total"):
            assert_allclose(getattr(d1, name_), getattr(d0, name_), atol=1e-9, err_msg=name_)
        assert_allclose(cmd1.left, cmd0.left, atol=1e-9)


# The full default preset (safety filter included) is checked with a looser tolerance: the
# filter picks among candidate points whose costs can tie to round-off. kp = 0 as above.
PERMUTATION_VARIANTS = (
    ("paper", {}, 1e-9),
    ("default", {"safety.enabled": False, "conflict.kp": 0.0}, 1e-9),
    ("default", {"conflict.kp": 0.0}, 1e-6),
)


@PROP
@given(
    seed=SEEDS,
    n=st.integers(2, 6),
    k=st.integers(0, 3),
    variant=st.sampled_from(PERMUTATION_VARIANTS),
    perm_seed=SEEDS,
)
def test_controller_forces_permute_with_robot_labels(
    seed: int, n: int, k: int, variant: tuple, perm_seed: int
) -> None:
    name, changes, tol = variant
    rng = np.random.default_rng(seed)
    state, slots, obstacles, offsets = random_scene(rng, n, k)
    p = np.random.default_rng(perm_seed).permutation(n)
    st_p = FleetState(state.xy[p], state.theta[p], state.v[p], state.omega[p])
    sl_p = SlotTargets(slots.xy[p], slots.vel[p], slots.acc[p], slots.heading[p], slots.rate[p])
    base = run_steps(controller(name, offsets, **changes), state, slots, obstacles, 3)
    perm = run_steps(controller(name, offsets[p], **changes), st_p, sl_p, obstacles, 3)
    for (cmd0, d0), (cmd1, d1) in zip(base, perm, strict=True):
        for name_ in (*DIAG_VECTORS, "total"):
            assert_allclose(getattr(d1, name_), getattr(d0, name_)[p], atol=tol, err_msg=name_)
        assert_allclose(cmd1.left, cmd0.left[p], atol=tol)
        assert_allclose(cmd1.right, cmd0.right[p], atol=tol)


@PROP
@given(seed=SEEDS, phi=st.floats(-np.pi, np.pi), dx=st.floats(-5, 5), dy=st.floats(-5, 5))
def test_kernels_rotate_covariantly(seed: int, phi: float, dx: float, dy: float) -> None:
    rng = np.random.default_rng(seed)
    n, k = 5, 3
    xy, vel = rng.uniform(-1, 1, (n, 2)), rng.uniform(-0.5, 0.5, (n, 2))
    slot, slot_vel, slot_acc = (rng.uniform(-1, 1, (n, 2)) for _ in range(3))
    clear = rng.uniform(-0.1, 0.6, (n, k))
    normal, _ = forces.unit(rng.normal(size=(n * k, 2)))
    normal = normal.reshape(n, k, 2)
    r, t = rot(phi), np.array([dx, dy])
    i, j = (a.astype(np.intp) for a in np.triu_indices(n, 1))
    rest = rng.uniform(0.2, 0.8, len(i))

    def all_forces(xy_, vel_, slot_, sv, sa, nrm):
        return [
            forces.attraction_paper(xy_, vel_, slot_, sv, I1, MU),
            forces.attraction_pd(xy_, vel_, slot_, sv, sa, I1, MU, 0.025, 0.05),
            forces.neighbour_force(xy_, vel_, i, j, rest, I2, RHO),
            forces.neighbour_force(xy_, vel_, i, j, rest, I2, RHO, True),
            forces.obstacle_force(clear, nrm, vel_, I3, SIGMA, 0.4),
            forces.obstacle_barrier(clear, nrm, 2e-4, 0.03),
        ]

    before = all_forces(xy, vel, slot, slot_vel, slot_acc, normal)
    after = all_forces(
        xy @ r.T + t, vel @ r.T, slot @ r.T + t, slot_vel @ r.T, slot_acc @ r.T, normal @ r.T
    )
    for f0, f1 in zip(before, after, strict=True):
        assert_allclose(f1, f0 @ r.T, atol=1e-12)


# ================================================== property: nothing beyond the radius P


@PROP
@given(seed=SEEDS, n=st.integers(2, 12), radius=st.floats(0.3, 2.1))
def test_neighbour_force_zero_beyond_P(seed: int, n: int, radius: float) -> None:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-3, 3, (n, 2))
    vel = rng.uniform(-0.5, 0.5, (n, 2))
    i, j = neighbour_pairs(xy, radius)
    f = forces.neighbour_force(xy, vel, i, j, np.full(len(i), 0.4), I2, RHO)
    dist = np.linalg.norm(xy[:, None] - xy[None], axis=2)
    np.fill_diagonal(dist, np.inf)
    isolated = dist.min(axis=1) >= radius
    assert np.array_equal(f[isolated], np.zeros((int(isolated.sum()), 2)))
    # same as summing the spring-damper over every pair closer than P, each pair once
    expected = np.zeros((n, 2))
    for a in range(n):
        for b in range(a + 1, n):
            if dist[a, b] < radius:
                fa = loop_pair(xy[a], xy[b], vel[a], vel[b], 0.4, I2, RHO, False, "all")
                expected[a] += fa
                expected[b] -= fa
    assert_allclose(f, expected, atol=1e-12)


@PROP
@given(seed=SEEDS, n=st.integers(1, 4), name=st.sampled_from(PRESET_NAMES))
def test_far_robot_does_not_change_the_others(seed: int, n: int, name: str) -> None:
    """A robot farther than P from all others adds no neighbour force to them."""
    rng = np.random.default_rng(seed)
    state, slots, obstacles, offsets = random_scene(rng, n, 2)
    far = np.array([[40.0, -30.0]])
    st2 = FleetState(
        np.vstack([state.xy, far]),
        np.append(state.theta, 0.3),
        np.append(state.v, 0.1),
        np.append(state.omega, 0.0),
    )
    sl2 = SlotTargets(
        np.vstack([slots.xy, far + 0.5]),
        np.vstack([slots.vel, [[0.1, 0]]]),
        np.vstack([slots.acc, [[0.0, 0]]]),
        np.append(slots.heading, 0.0),
        np.append(slots.rate, 0.0),
    )
    # detours.openings: detour. Under auto the openings' choice samples its lines at the
    # count the batch's longest needs, so a far robot's long lines change the others'
    # samples and, rarely, their choice (seed 4110102, n = 1): a known coupling.
    alone = {"detours.openings": "detour"}
    ((cmd0, d0),) = run_steps(controller(name, offsets, **alone), state, slots, obstacles, 1)
    ((cmd1, d1),) = run_steps(
        controller(name, np.vstack([offsets, [[0, 0]]]), **alone), st2, sl2, obstacles, 1
    )
    assert np.array_equal(d1.neighbour[-1], [0.0, 0.0])
    for name_ in (*DIAG_VECTORS, "total"):
        assert_allclose(getattr(d1, name_)[:n], getattr(d0, name_), atol=1e-13, err_msg=name_)
    assert_allclose(cmd1.left[:n], cmd0.left, atol=1e-13)


# ======================================================== property: no NaN at coincidence


def test_neighbour_force_coincident_robots_finite_and_separating() -> None:
    # d = 0: direction falls back to u = (1, 0); spring I2 (0 - 0.4) = -0.06 N;
    # closing speed ((0.1, 0) - (0, 0.1)) . u = 0.1 -> damper -0.05 * 0.1 = -0.005 N
    # total -0.065 N along u: robot 0 pushed to -x, robot 1 to +x
    xy = arr([1, 1], [1, 1])
    f = forces.neighbour_force(xy, arr([0.1, 0], [0, 0.1]), idx(0), idx(1), arr(0.4), I2, RHO)
    assert np.all(np.isfinite(f))
    assert_allclose(f, [[-0.065, 0], [0.065, 0]], atol=1e-15)
    assert f[0, 0] < 0 < f[1, 0]


def test_contact_force_coincident_bodies_finite() -> None:
    body = geometry.rect_vertices(arr([0.5, 0.5], [0.5, 0.5]), np.zeros(2), 0.3, 0.3)
    c, nrm, _, _ = geometry.clearance(body[:1], 0.0, body[1:], 0.0)
    f = forces.contact_force(c, nrm, idx(0), idx(1), 2e-4, 0.03, 2)
    assert np.all(np.isfinite(f))
    # fully overlapping: clamped 1 mm clearance -> 0.19333 N each, opposite
    assert_allclose(np.linalg.norm(f, axis=1), 2e-4 * (1000 - 1 / 0.03), rtol=1e-12)
    assert_allclose(f[0], -f[1], atol=0)


@pytest.mark.parametrize("name", PRESET_NAMES)
def test_controller_finite_with_coincident_robots_and_penetrated_obstacles(name: str) -> None:
    # robots 0 and 1 coincide exactly; robot 2 sits on a circle's centre; robot 3 on a
    # rectangle's centre with the same orientation; robot 4 just touches a wall
    # (robots 2-4 are farther than P = 2.1 m from the pair and from each other)
    xy = arr([0, 0], [0, 0], [5, 0], [0, 5], [-5, 0.15])
    theta = np.array([0.0, 0.0, 0.5, 0.0, 0.0])
    obstacles = geometry.concat(
        geometry.circle([5, 0], 0.2),
        geometry.rectangle([0, 5], 0.3, 0.3),
        geometry.wall([-6, 0], [-4, 0], 0.0),
    )
    n = 5
    offsets = np.zeros((n, 2))
    slots = SlotTargets(xy + 1.0, np.full((n, 2), 0.1), np.zeros((n, 2)), np.zeros(n), np.zeros(n))
    ctrl = FleetController(params.preset(name), params.RobotParams(), offsets)
    oc = obstacle_clearance(geometry.rect_vertices(xy, theta, 0.3, 0.3), obstacles)[0]
    assert oc[2, 0] < 0 and oc[3, 1] < 0 and abs(oc[4, 2]) < 1e-12
    state = FleetState.at_rest(xy, theta)
    mem = ctrl.initial_memory(state)
    for _ in range(5):
        cmd, mem, diag = ctrl.step(state, slots, obstacles, mem, np.random.default_rng(3))
        for a in (cmd.left, cmd.right, cmd.v, cmd.omega, diag.total):
            assert np.all(np.isfinite(a))
    # coincident robots are pushed apart (the fallback direction is symmetric)
    assert np.linalg.norm(diag.neighbour[0] + diag.neighbour[1]) < 1e-12
    assert np.linalg.norm(diag.neighbour[0]) > 0


# ============================================== vectorised kernels vs plain-loop reference


def loop_attraction_paper(xy, vel, slot, slot_vel, i1, mu):
    """Eq. 1, one robot at a time, from the docstring's definitions."""
    out = np.zeros((len(xy), 2))
    for r in range(len(xy)):
        dx, dy = slot[r][0] - xy[r][0], slot[r][1] - xy[r][1]
        dist = math.hypot(dx, dy)
        if dist <= 1e-12:
            continue
        ux, uy = dx / dist, dy / dist
        v_r = slot_vel[r][0] * ux + slot_vel[r][1] * uy
        v_ir = vel[r][0] * ux + vel[r][1] * uy
        mag = i1 * dist + mu * (v_r - v_ir)
        out[r] = (mag * ux, mag * uy)
    return out


def loop_attraction_pd(xy, vel, slot, slot_vel, slot_acc, i1, mu, mass, limit):
    out = np.zeros((len(xy), 2))
    for r in range(len(xy)):
        sx, sy = i1 * (slot[r][0] - xy[r][0]), i1 * (slot[r][1] - xy[r][1])
        mag = math.hypot(sx, sy)
        if limit > 0 and mag > limit:
            sx, sy = sx * limit / mag, sy * limit / mag
        out[r, 0] = sx + mu * (slot_vel[r][0] - vel[r][0]) + mass * slot_acc[r][0]
        out[r, 1] = sy + mu * (slot_vel[r][1] - vel[r][1]) + mass * slot_acc[r][1]
    return out


def loop_pair(pi, pj, vi, vj, rest, i2, rho, repulsive_only, part):
    """Eq. 2 force on robot i from neighbour j (robot j gets the opposite)."""
    dx, dy = pj[0] - pi[0], pj[1] - pi[1]
    d = math.hypot(dx, dy)
    ux, uy = (dx / d, dy / d) if d > 1e-12 else (1.0, 0.0)
    v_ij = vi[0] * ux + vi[1] * uy  # velocity of i along u (positive direction)
    v_ji = vj[0] * ux + vj[1] * uy  # velocity of j along the same direction
    spring = i2 * (d - rest)
    damper = -rho * (v_ij - v_ji)
    if repulsive_only:
        spring = min(spring, 0.0)
        if not (v_ij - v_ji > 0.0 and spring < 0.0):
            damper = 0.0
    mag = spring + damper
    if part == "repulsive":
        mag = min(mag, 0.0)
    return np.array([mag * ux, mag * uy])


def loop_neighbour(xy, vel, i, j, rest, i2, rho, repulsive_only, part):
    out = np.zeros((len(xy), 2))
    for k in range(len(i)):
        f = loop_pair(
            xy[i[k]], xy[j[k]], vel[i[k]], vel[j[k]], rest[k], i2, rho, repulsive_only, part
        )
        out[i[k]] += f
        out[j[k]] -= f
    return out


def loop_obstacle(clear, normal, vel, i3, sigma, d0):
    out = np.zeros((clear.shape[0], 2))
    for r in range(clear.shape[0]):
        for k in range(clear.shape[1]):
            if clear[r, k] >= d0:
                continue
            nx, ny = normal[r, k]
            v_ik = -(vel[r][0] * nx + vel[r][1] * ny)  # speed towards the obstacle
            mag = max(i3 * (d0 - clear[r, k]) + sigma * v_ik, 0.0)
            out[r] += (mag * nx, mag * ny)
    return out


@LOOP
@given(seed=SEEDS, n=st.integers(1, 8), gains=st.tuples(*[st.floats(0, 2)] * 2))
def test_eq1_kernels_match_loops(seed: int, n: int, gains: tuple[float, float]) -> None:
    i1, mu = gains
    rng = np.random.default_rng(seed)
    xy, vel = rng.uniform(-3, 3, (n, 2)), rng.uniform(-1, 1, (n, 2))
    slot, slot_vel, slot_acc = (
        rng.uniform(-3, 3, (n, 2)),
        rng.uniform(-1, 1, (n, 2)),
        rng.uniform(-1, 1, (n, 2)),
    )
    slot[0] = xy[0]  # one robot exactly on its slot
    assert_allclose(
        forces.attraction_paper(xy, vel, slot, slot_vel, i1, mu),
        loop_attraction_paper(xy, vel, slot, slot_vel, i1, mu),
        rtol=0,
        atol=1e-12,
    )
    limit = float(rng.choice([0.0, 0.05, 0.5]))
    assert_allclose(
        forces.attraction_pd(xy, vel, slot, slot_vel, slot_acc, i1, mu, 0.025, limit),
        loop_attraction_pd(xy, vel, slot, slot_vel, slot_acc, i1, mu, 0.025, limit),
        rtol=0,
        atol=1e-12,
    )


@LOOP
@given(
    seed=SEEDS,
    n=st.integers(2, 8),
    repulsive_only=st.booleans(),
    part=st.sampled_from(["all", "repulsive"]),
)
def test_eq2_kernel_matches_loop(seed: int, n: int, repulsive_only: bool, part: str) -> None:
    rng = np.random.default_rng(seed)
    xy, vel = rng.uniform(-1, 1, (n, 2)), rng.uniform(-0.5, 0.5, (n, 2))
    xy[-1] = xy[0]  # a coincident pair
    i, j = (a.astype(np.intp) for a in np.triu_indices(n, 1))
    keep = rng.random(len(i)) < 0.8
    i, j = i[keep], j[keep]
    rest = rng.uniform(0.1, 1.5, len(i))
    assert_allclose(
        forces.neighbour_force(xy, vel, i, j, rest, I2, RHO, repulsive_only, part),
        loop_neighbour(xy, vel, i, j, rest, I2, RHO, repulsive_only, part),
        rtol=0,
        atol=1e-12,
    )


@LOOP
@given(seed=SEEDS, n=st.integers(1, 6), k=st.integers(1, 5))
def test_eq3_kernel_matches_loop(seed: int, n: int, k: int) -> None:
    rng = np.random.default_rng(seed)
    clear = rng.uniform(-0.2, 0.8, (n, k))
    normal, _ = forces.unit(rng.normal(size=(n * k, 2)))
    normal = normal.reshape(n, k, 2)
    vel = rng.uniform(-1, 1, (n, 2))
    assert_allclose(
        forces.obstacle_force(clear, normal, vel, I3, SIGMA, 0.4),
        loop_obstacle(clear, normal, vel, I3, SIGMA, 0.4),
        rtol=0,
        atol=1e-12,
    )


@PROP
@given(seed=SEEDS, n=st.integers(1, 5), k=st.integers(0, 4))
def test_eq3_with_geometry_clearances_matches_loop(seed: int, n: int, k: int) -> None:
    """Eq. 3 on the clearances the controller really computes (robot bodies vs shapes)."""
    rng = np.random.default_rng(seed)
    state, _, obstacles, _ = random_scene(rng, n, k)
    body = geometry.rect_vertices(state.xy, state.theta, 0.3, 0.3)
    oc, on = obstacle_clearance(body, obstacles)[:2]
    assert oc.shape == (n, k) and on.shape == (n, k, 2)
    assert_allclose(np.linalg.norm(on, axis=2), 1.0, atol=1e-12)
    for r in range(n):
        for q in range(k):
            c, _, _, _ = geometry.clearance(
                body[r : r + 1], 0.0, obstacles.vertices[q : q + 1], obstacles.radius[q : q + 1]
            )
            assert_allclose(oc[r, q], c[0], atol=1e-12)
    vel = state.velocity
    assert_allclose(
        forces.obstacle_force(oc, on, vel, I3, SIGMA, 0.4),
        loop_obstacle(oc, on, vel, I3, SIGMA, 0.4),
        atol=1e-12,
    )
