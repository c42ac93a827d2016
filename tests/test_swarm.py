"""The compiled swarm controller equals the numpy fleet controller; cell-list pairs equal
all-pairs / cKDTree pairs; batched scenes equal scenes run one by one."""

from __future__ import annotations

import numpy as np
import pytest

from formation_control import geometry
from formation_control.bench.scale import field
from formation_control.control.fleet import FleetController
from formation_control.formation.leader import LeaderSet, slot_targets
from formation_control.model import ControllerParams, RobotParams, preset
from formation_control.model.state import FleetState
from formation_control.sim.noise import IDEAL
from formation_control.sim.plant import DiffDrivePlant
from formation_control.swarm import make_controller
from formation_control.swarm.batch import batch_controller, split, stack_slots, stack_states
from formation_control.swarm.cells import cell_pairs
from formation_control.swarm.controller import SwarmController
from numpy_ref.neighbours import all_pairs, tree_pairs

ROBOT = RobotParams()
DEFAULT_LIKE = preset("default").replace(
    **{
        "safety.enabled": False,
        "relaxation.enabled": False,
        "escape.gain": 0.0,
        "contact.gain": 0.0,
        "detours.enabled": False,
        "passing.gain": 0.0,
        "estimator.gain": 1.0,
        "exchange.enabled": False,
        "reciprocal.horizon": 0.0,
        "knot.speed": 0.0,
    }
)
EAGER = {"conflict.force": 0.5, "conflict.window": 0.25, "conflict.hold": 0.2}
"""Deadlock settings under which many robots are stuck and draw every few ticks."""

FIELDS_CMD = ("left", "right", "v", "omega")
FIELDS_MEM = ("v", "omega", "rep_prev", "disturbance", "hold", "history")
FIELDS_DIAG = ("attraction", "neighbour", "obstacle", "disturbance", "feedback", "total")
FLAGS_DIAG = ("deadlocked", "new_deadlocks", "feedback_active", "governed")


def _fleet(n: int, seed: int = 1):
    """A perturbed paper-density field of n robots (slots, start state, leaders)."""
    offsets, group, leaders = field(n, "paper")
    ls = LeaderSet(leaders)
    slots = slot_targets(ls, group, offsets, 0.0)
    rs = np.random.default_rng(seed)
    state = FleetState.at_rest(
        slots.xy + rs.normal(0.0, 0.3, slots.xy.shape), slots.heading + rs.normal(0.0, 0.5, n)
    )
    return offsets, group, ls, state


def _compare(params: ControllerParams, n: int, steps: int, obstacles=None) -> int:
    """Step both controllers side by side from the same inputs; return the draws seen."""
    offsets, group, ls, state = _fleet(n)
    obstacles = geometry.empty_shapes() if obstacles is None else obstacles
    a = FleetController(params, ROBOT, offsets, group)
    b = SwarmController(params, ROBOT, offsets, group)
    ma, mb = a.initial_memory(state), b.initial_memory(state)
    ra, rb = np.random.default_rng(7), np.random.default_rng(7)
    plant = DiffDrivePlant(ROBOT, IDEAL)
    left = right = np.zeros(n)
    draws = 0
    for k in range(steps):
        slots = slot_targets(ls, group, offsets, k * params.dt)
        ca, ma, da = a.step(state, slots, obstacles, ma, ra)
        cb, mb, db = b.step(state, slots, obstacles, mb, rb)
        for name in FIELDS_CMD:
            np.testing.assert_allclose(getattr(cb, name), getattr(ca, name), rtol=0, atol=1e-9)
        for name in FIELDS_MEM:
            np.testing.assert_allclose(getattr(mb, name), getattr(ma, name), rtol=0, atol=1e-9)
        for name in FIELDS_DIAG:
            np.testing.assert_allclose(getattr(db, name), getattr(da, name), rtol=0, atol=1e-9)
        for name in FLAGS_DIAG:
            np.testing.assert_array_equal(getattr(db, name), getattr(da, name))
        np.testing.assert_array_equal(mb.stuck, ma.stuck)
        assert (mb.filled, mb.head) == (ma.filled, ma.head)
        draws += int(np.sum(ma.hold == params.conflict.hold))
        state, left, right = plant.step(state, ca.left, ca.right, left, right, params.dt, ra)
    assert ra.bit_generator.state == rb.bit_generator.state  # the same draws were made
    return draws


@pytest.mark.parametrize("n", [10, 300, 2000])
def test_paper_preset_matches_fleet_controller(n):
    _compare(preset("paper"), n, 45)


@pytest.mark.parametrize("n", [10, 300])
def test_paper_preset_with_deadlock_draws_matches(n):
    assert _compare(preset("paper").replace(**EAGER), n, 30) > 0


@pytest.mark.parametrize("n", [10, 300, 2000])
def test_default_like_preset_matches_fleet_controller(n):
    _compare(DEFAULT_LIKE.replace(**{"dynamics.damping": 0.01}), n, 30)


def test_default_like_with_deadlock_draws_matches():
    assert _compare(DEFAULT_LIKE.replace(**EAGER), 300, 30) > 0


def test_obstacles_match_fleet_controller():
    obstacles = geometry.concat(
        geometry.circle([0.6, 0.2], 0.3), geometry.rectangle([1.5, 1.4], 0.6, 0.3, 0.4)
    )
    _compare(preset("paper"), 30, 30, obstacles)


@pytest.mark.parametrize(
    "name, value",
    [
        ("safety.enabled", True),
        ("relaxation.enabled", True),
        ("escape.gain", 1.0),
        ("contact.gain", 1e-4),
    ],
)
def test_unsupported_switches_are_refused(name, value):
    params = preset("paper").replace(**{name: value})
    with pytest.raises(ValueError, match=f"ControllerParams.{name}="):
        SwarmController(params, ROBOT, np.zeros((3, 2)))
    assert isinstance(make_controller(params, ROBOT, np.zeros((500, 2))), FleetController)
    with pytest.raises(ValueError, match=name):
        make_controller(params, ROBOT, np.zeros((500, 2)), backend="swarm")


def test_make_controller_chooses_by_fleet_size():
    p = preset("paper")
    assert isinstance(make_controller(p, ROBOT, np.zeros((10, 2))), FleetController)
    assert isinstance(make_controller(p, ROBOT, np.zeros((500, 2))), SwarmController)
    assert isinstance(
        make_controller(p, ROBOT, np.zeros((500, 2)), backend="fleet"), FleetController
    )
    with pytest.raises(ValueError, match="backend"):
        make_controller(p, ROBOT, np.zeros((5, 2)), backend="gpu")


def test_non_finite_positions_are_refused():
    offsets, group, ls, state = _fleet(10)
    ctrl = SwarmController(preset("paper"), ROBOT, offsets, group)
    memory = ctrl.initial_memory(state)
    xy = state.xy.copy()
    xy[3, 0] = np.nan
    bad = FleetState(xy, state.theta, state.v, state.omega)
    slots = slot_targets(ls, group, offsets, 0.0)
    with pytest.raises(ValueError, match="finite"):
        ctrl.step(bad, slots, geometry.empty_shapes(), memory, np.random.default_rng(0))


def _as_set(i, j):
    return set(zip(i.tolist(), j.tolist(), strict=True))


@pytest.mark.parametrize("n, side", [(0, 1.0), (1, 1.0), (50, 3.0), (600, 12.0), (3000, 30.0)])
def test_cell_pairs_equal_all_pairs_and_tree(n, side):
    rs = np.random.default_rng(n)
    xy = rs.uniform(-side, side, (n, 2))
    if n > 10:
        xy[5] = xy[4]  # coincident robots
        xy[7] = xy[6] + [2.1, 0.0]  # exactly at P: not a pair
    i, j = cell_pairs(xy, 2.1)
    ref = all_pairs(xy, 2.1) if n <= 600 else tree_pairs(xy, 2.1)
    assert _as_set(i, j) == _as_set(*ref)
    assert np.all(i < j)
    if n > 600:
        assert _as_set(*tree_pairs(xy, 2.1)) == _as_set(*all_pairs(xy, 2.1))


def test_simd_compaction_equals_the_scalar_loop():
    """compact_lanes keeps the candidates closer than P with the scalar loop's values, in
    order and bit for bit, for any number of live lanes, and writes nothing more (on a
    CPU without AVX-512 LLVM lowers it to scalar code; the kernel then does not use it)."""
    from numba import njit

    from formation_control.swarm.simd import LANES, compact_lanes

    @njit
    def run(sx, sy, svx, svy, lo, hi, xa, ya, vxa, vya, p2, bdx, bdy, bdv, hit):
        k = 0
        for j in range(lo, hi, LANES):
            k += compact_lanes(
                sx, sy, svx, svy, j, hi - j, xa, ya, vxa, vya, p2, bdx, bdy, bdv, hit, k
            )
        return k

    rs = np.random.default_rng(5)
    n = 40
    sx, sy, svx, svy = (rs.uniform(-3.0, 3.0, n) for _ in range(4))
    xa, ya, vxa, vya, p2 = 0.3, -0.2, 0.1, -0.4, 2.1**2
    sx[7], sy[7] = xa, ya  # coincident with a
    sx[9], sy[9] = xa + 2.1, ya  # exactly at P: not kept
    for lo, hi in [(0, 40), (3, 4), (5, 5), (2, 19), (33, 40), (39, 40)]:
        bdx, bdy, bdv = (np.full(n + 1, np.nan) for _ in range(3))
        hit = np.full(n + 1, -1, np.intp)
        k = run(sx, sy, svx, svy, lo, hi, xa, ya, vxa, vya, p2, bdx, bdy, bdv, hit)
        dx, dy = sx[lo:hi] - xa, sy[lo:hi] - ya
        dv = (vxa - svx[lo:hi]) * dx + (vya - svy[lo:hi]) * dy
        keep = dx * dx + dy * dy < p2
        assert k == np.count_nonzero(keep)
        for got, want in ((bdx, dx), (bdy, dy), (bdv, dv)):
            np.testing.assert_array_equal(got[:k], want[keep])
            assert np.all(np.isnan(got[k:]))
        np.testing.assert_array_equal(hit[:k], lo + np.flatnonzero(keep))
        assert np.all(hit[k:] == -1)


def test_cell_pairs_never_cross_scenes_and_handle_spread_scenes():
    rs = np.random.default_rng(3)
    xy = np.concatenate(
        [rs.uniform(0, 5, (40, 2)), rs.uniform(0, 5, (40, 2)), [[0, 0], [1e5, 1e5]]]
    )
    scene = np.repeat([0, 1, 2], [40, 40, 2])
    i, j = cell_pairs(xy, 2.1, scene)
    want = set()
    for s in range(3):
        idx = np.flatnonzero(scene == s)
        a, b = all_pairs(xy[idx], 2.1)
        want |= _as_set(idx[a], idx[b])
    assert _as_set(i, j) == want


def test_batch_equals_scenes_one_by_one():
    params = preset("paper").replace(**EAGER)
    scenes = [_fleet(k, seed=k) for k in (3, 4, 5, 4, 3)]
    sizes = [len(s[0]) for s in scenes]
    batch = batch_controller(params, ROBOT, [s[0] for s in scenes], [s[1] for s in scenes])
    alone = [SwarmController(params, ROBOT, s[0], s[1]) for s in scenes]
    numpy_alone = [FleetController(params, ROBOT, s[0], s[1]) for s in scenes]
    states = [s[3] for s in scenes]
    mem_b = batch.initial_memory(stack_states(states))
    mem_a = [c.initial_memory(st) for c, st in zip(alone, states, strict=True)]
    mem_n = [c.initial_memory(st) for c, st in zip(numpy_alone, states, strict=True)]
    rng_b = [np.random.default_rng(100 + k) for k in range(5)]
    rng_a = [np.random.default_rng(100 + k) for k in range(5)]
    rng_n = [np.random.default_rng(100 + k) for k in range(5)]
    obstacles = geometry.empty_shapes()
    plant = DiffDrivePlant(ROBOT, IDEAL)
    lr = [(np.zeros(k), np.zeros(k)) for k in sizes]
    draws = 0
    for k in range(40):
        slots = [slot_targets(s[2], s[1], s[0], k * params.dt) for s in scenes]
        cmd_b, mem_b, diag_b = batch.step(
            stack_states(states), stack_slots(slots), obstacles, mem_b, rng_b
        )
        for s in range(5):
            ca, mem_a[s], _ = alone[s].step(states[s], slots[s], obstacles, mem_a[s], rng_a[s])
            cn, mem_n[s], _ = numpy_alone[s].step(
                states[s], slots[s], obstacles, mem_n[s], rng_n[s]
            )
            for name in FIELDS_CMD:
                got = split(getattr(cmd_b, name), sizes)[s]
                np.testing.assert_array_equal(got, getattr(ca, name))
                np.testing.assert_allclose(got, getattr(cn, name), rtol=0, atol=1e-12)
            np.testing.assert_array_equal(split(mem_b.hold, sizes)[s], mem_a[s].hold)
            draws += int(np.sum(mem_a[s].hold == params.conflict.hold))
            states[s], *lr[s] = plant.step(
                states[s], ca.left, ca.right, *lr[s], params.dt, rng_n[s]
            )
    assert draws > 0
    for s in range(5):
        assert rng_b[s].bit_generator.state == rng_a[s].bit_generator.state


def test_batch_needs_one_generator_per_scene():
    scenes = [_fleet(3), _fleet(4)]
    ctrl = batch_controller(preset("paper"), ROBOT, [s[0] for s in scenes])
    state = stack_states([s[3] for s in scenes])
    slots = stack_slots([slot_targets(s[2], s[1], s[0], 0.0) for s in scenes])
    with pytest.raises(ValueError, match="2 scene"):
        ctrl.step(state, slots, geometry.empty_shapes(), ctrl.initial_memory(state), [])


def test_compiled_slot_targets_and_plant_match_numpy():
    from formation_control.formation.leader import PolylineLeader
    from formation_control.swarm.plant import plant_step
    from formation_control.swarm.slots import slot_targets as compiled_slots

    leaders = [
        PolylineLeader([[0, 0], [3, 0], [3, 4], [-1, 6]], speed=0.3, accel=0.2, turn_radius=0.8),
        PolylineLeader([[1, 1], [2, 1]], speed=0.2, accel=0.1, stop_at_end=False),
        PolylineLeader([[0, 5], [5, 5], [5, 0]], speed=0.4, accel=0.3, start_time=1.0),
    ]
    ls = LeaderSet(leaders)
    rs = np.random.default_rng(4)
    group = rs.integers(0, 3, 40).astype(np.intp)
    offsets = rs.normal(0, 0.5, (40, 2))
    for t in (0.0, 0.5, 1.2, 3.3, 7.0, 15.0, 40.0):
        want, got = slot_targets(ls, group, offsets, t), compiled_slots(ls, group, offsets, t)
        for name in ("xy", "vel", "acc", "heading", "rate"):
            np.testing.assert_allclose(getattr(got, name), getattr(want, name), atol=1e-12)
    plant = DiffDrivePlant(ROBOT, IDEAL)
    state = FleetState(rs.normal(0, 3, (40, 2)), rs.uniform(-3, 3, 40), np.zeros(40), np.zeros(40))
    left, right = np.zeros(40), np.zeros(40)
    for k in range(20):
        lc, rc = rs.normal(0, 0.5, 40), rs.normal(0, 0.5, 40)
        if k == 3:
            rc = lc.copy()  # straight motion
        want = plant.step(state, lc, rc, left, right, 0.05, rs)
        got = plant_step(ROBOT, state, lc, rc, left, right, 0.05)
        for name in ("xy", "theta", "v", "omega"):
            np.testing.assert_allclose(getattr(got[0], name), getattr(want[0], name), atol=1e-12)
        np.testing.assert_allclose(got[1], want[1], atol=1e-15)
        np.testing.assert_allclose(got[2], want[2], atol=1e-15)
        state, left, right = want


def test_simulate_accepts_the_swarm_controller():
    """simulate(controller=SwarmController(...)) gives the fleet controller's run (paper
    preset, the paper's scenario past its obstacle, 40 s)."""
    from formation_control.scenario.library import load_builtin
    from formation_control.sim.simulator import simulate

    _, setup, _, seed = load_builtin("simulation", duration=40.0)
    params = preset("paper")
    ctrl = SwarmController(params, setup.robot, setup.offsets, setup.group)
    want = simulate(setup, params, seed=seed)
    got = simulate(setup, params, seed=seed, controller=ctrl)
    for name in ("xy", "theta", "left", "right", "f_total", "f_obstacle"):
        np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=0, atol=1e-9)
    np.testing.assert_array_equal(got.deadlocked, want.deadlocked)
    assert np.abs(want.f_obstacle).max() > 0  # the obstacle was met


def test_step_and_drive_equals_step_then_plant():
    from formation_control.swarm.plant import plant_step

    params = preset("paper").replace(**EAGER)
    offsets, group, ls, state = _fleet(300)
    a = SwarmController(params, ROBOT, offsets, group)
    b = SwarmController(params, ROBOT, offsets, group)
    ma, mb = a.initial_memory(state), b.initial_memory(state)
    ra, rb = np.random.default_rng(3), np.random.default_rng(3)
    sa = sb = state
    la = ra_ = lb = rb_ = np.zeros(300)
    obstacles = geometry.empty_shapes()
    for k in range(30):
        slots = slot_targets(ls, group, offsets, k * params.dt)
        ca, ma, _ = a.step(sa, slots, obstacles, ma, ra)
        sa, la, ra_ = plant_step(ROBOT, sa, ca.left, ca.right, la, ra_, params.dt)
        cb, mb, _, sb, lb, rb_ = b.step_and_drive(sb, slots, obstacles, mb, rb, lb, rb_)
        for name in ("xy", "theta", "v", "omega"):
            np.testing.assert_array_equal(getattr(sb, name), getattr(sa, name))
        np.testing.assert_array_equal(cb.left, ca.left)
        np.testing.assert_array_equal((lb, rb_), (la, ra_))
    assert np.any(ma.hold > 0)  # some robots drew
    with pytest.raises(ValueError, match="exec_left"):
        b.step_and_drive(sb, slots, obstacles, mb, rb, np.zeros(3), np.zeros(3))
