"""The neighbour list kept between ticks (control.pairs.listed_pairs, a Verlet list):
the same pairs, in the same order, as the search afresh, whatever the robots did since
the list was built; and the fleet controller's ticks bit for bit the same with it."""

from __future__ import annotations

import numpy as np
import pytest

from formation_control.bench.scale import _stepper
from formation_control.control import fleet as fleet_module
from formation_control.control.fleet import FleetController, pair_list
from formation_control.control.pairs import SKIN, list_holds, listed_pairs, neighbour_pairs
from formation_control.model import RobotParams, preset
from formation_control.model.state import FleetState, SlotTargets

P = 2.1


def _new_list(n: int, cap: int) -> tuple[np.ndarray, np.ndarray]:
    buf = np.zeros((2, cap + 1), np.intp)
    buf[0, 0] = -1
    return buf, np.zeros((n + 1, 2))


def _same(xy, buf, at, radius=P):
    a = listed_pairs(xy, radius, SKIN, buf, at)
    b = neighbour_pairs(xy, radius)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    return a


def test_kept_list_gives_the_search_pairs_along_a_random_walk():
    rng = np.random.default_rng(5)
    xy = rng.uniform(0.0, 30.0, (400, 2))
    buf, at = _new_list(400, 20 * 400)
    rebuilt = 0
    for _ in range(60):
        built_at = at.copy()
        _same(xy, buf, at)
        rebuilt += int(not np.array_equal(built_at, at))
        xy = xy + rng.normal(0.0, 0.012, xy.shape)  # about 15 mm a tick
    # the list holds for several ticks (robots move SKIN / 2 = 0.1 m first), not all 60
    assert 2 <= rebuilt <= 30
    assert buf[0, 0] > 0 and at[-1].tolist() == [P, SKIN]


def test_a_robot_moving_half_the_skin_rebuilds_the_list():
    xy = np.array([[0.0, 0.0], [2.25, 0.0], [10.0, 0.0]] + [[20.0 + k, 20.0] for k in range(5)])
    buf, at = _new_list(len(xy), 100)
    assert (0, 1) not in set(zip(*_same(xy, buf, at), strict=True))  # in the list only
    assert list_holds(xy, at, P, SKIN)
    moved = xy.copy()
    moved[1, 0] = 2.25 - 0.5 * SKIN  # exactly SKIN / 2: the list no longer holds
    assert not list_holds(moved, at, P, SKIN)
    moved[1, 0] = 2.09  # closer than P now, and found (the list is rebuilt)
    assert (0, 1) in set(zip(*_same(moved, buf, at), strict=True))
    assert at[1, 0] == 2.09


def test_a_list_of_another_radius_or_fleet_does_not_hold():
    xy = np.random.default_rng(1).uniform(0.0, 10.0, (80, 2))
    buf, at = _new_list(80, 4000)
    _same(xy, buf, at)
    assert list_holds(xy, at, P, SKIN)
    assert not list_holds(xy, at, 1.5, SKIN) and not list_holds(xy, at, P, 0.1)
    assert not list_holds(xy[:-1], at, P, SKIN)
    _same(xy, buf, at, radius=1.5)  # rebuilt for the new radius
    assert at[-1, 0] == 1.5


def test_non_finite_positions_rebuild_and_have_no_neighbours():
    xy = np.random.default_rng(2).uniform(0.0, 6.0, (70, 2))
    buf, at = _new_list(70, 4000)
    _same(xy, buf, at)
    xy[3] = np.nan
    xy[9, 0] = np.inf
    assert not list_holds(xy, at, P, SKIN)
    i, j = _same(xy, buf, at)
    assert not ({3, 9} & set(i.tolist()) | {3, 9} & set(j.tolist()))
    xy[3], xy[9] = 1.0, 2.0  # back from nowhere: a finite robot the list never saw
    _same(xy, buf, at)


def test_a_list_too_small_says_how_many_pairs_it_needs():
    xy = np.random.default_rng(4).uniform(0.0, 5.0, (100, 2))
    buf, at = _new_list(100, 10)
    _same(xy, buf, at)
    need = neighbour_pairs(xy, P + SKIN)[0].shape[0]
    assert buf[0, 0] == -1 and buf[1, 0] == need > 10
    memory = _memory_with(buf, at)
    grown, at2 = pair_list(memory, 100)
    assert at2 is at and grown.shape[1] - 1 >= need and grown[0, 0] == -1
    _same(xy, grown, at2)
    assert grown[0, 0] == need
    assert pair_list(_memory_with(grown, at2), 100)[0] is grown  # fits: kept as it is


def test_no_column_keeps_no_list():
    xy = np.random.default_rng(6).uniform(0.0, 5.0, (50, 2))
    buf, at = np.zeros((2, 0), np.intp), np.zeros((0, 2))
    _same(xy, buf, at)
    assert buf.size == 0


def _memory_with(buf, at):
    from dataclasses import replace

    ctrl = _controller(100)
    state = FleetState.at_rest(np.zeros((100, 2)), np.zeros(100))
    return replace(ctrl.initial_memory(state), pairs=(buf, at))


def _controller(n: int) -> FleetController:
    offsets = np.zeros((n, 2))
    return FleetController(preset("default"), RobotParams(), offsets, np.arange(n) // 5)


def _run(n: int, ticks: int) -> list[np.ndarray]:
    """The states of the scale benchmark's field of n robots over ``ticks`` ticks (leaders
    at 0.1 m/s: the robots move the list's SKIN / 2 in about 20 ticks)."""
    step, state, _ = _stepper(n, "default", "paper", 1)
    out = []
    for k in range(ticks):
        step(k)
        s = state()
        out += [s.xy, s.theta, s.v, s.omega]
    return out


def _empty():
    from formation_control import geometry

    return geometry.empty_shapes()


def test_fleet_ticks_are_bit_identical_with_and_without_the_list(monkeypatch):
    n, ticks = 300, 50
    built = []
    keep = fleet_module.pair_list

    def spy(memory, n):
        out = keep(memory, n)
        built.append(out[1].copy())
        return out

    monkeypatch.setattr(fleet_module, "pair_list", spy)
    with_list = _run(n, ticks)
    rebuilds = sum(not np.array_equal(a, b) for a, b in zip(built, built[1:], strict=False))
    assert 2 <= rebuilds <= 10  # the list was rebuilt, and reused in most ticks
    monkeypatch.setattr(fleet_module, "LIST_FLEET", 10**9)
    without = _run(n, ticks)
    assert len(with_list) == len(without)
    for a, b in zip(with_list, without, strict=True):
        np.testing.assert_array_equal(a, b)


def test_small_fleets_keep_no_list():
    memory = _memory_with(*_new_list(100, 10))
    buf, at = pair_list(memory, fleet_module.LIST_FLEET - 1)
    assert buf.shape == (2, 0) and at.shape == (0, 2)


@pytest.mark.parametrize("n", [64, 200])
def test_the_controller_keeps_and_reuses_its_list(n):
    ctrl = _controller(n)
    xy = 0.55 * np.stack(np.divmod(np.arange(n), 15), axis=1).astype(float)
    state = FleetState.at_rest(xy, np.zeros(n))
    memory = ctrl.initial_memory(state)
    slots = SlotTargets(xy, np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(n), np.zeros(n))
    rng = np.random.default_rng(0)
    need = neighbour_pairs(xy, P + SKIN)[0].shape[0]
    _, m1, _ = ctrl.step(state, slots, _empty(), memory, rng)
    _, m2, _ = ctrl.step(state, slots, _empty(), m1, rng)  # grown if the first was short
    _, m3, _ = ctrl.step(state, slots, _empty(), m2, rng)
    assert m2.pairs is not None and m3.pairs[0] is m2.pairs[0]
    assert m3.pairs[0][0, 0] == need and m3.pairs[0].shape[1] - 1 >= need
