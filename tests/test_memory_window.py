"""The deadlock window of the fleet controller's memory: a window of a shared buffer that
no step ever changes under an older memory (control.memory.advance_history)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from formation_control import geometry
from formation_control.control.fleet import FleetController
from formation_control.control.memory import advance_history
from formation_control.model import RobotParams, preset
from formation_control.model.state import FleetState, SlotTargets


def _ring_memory(w: int, n: int, head: int):
    ctrl = FleetController(preset("paper"), RobotParams(), np.zeros((n, 2)), np.zeros(n, np.intp))
    mem = ctrl.initial_memory(FleetState.at_rest(np.zeros((n, 2)), np.zeros(n)))
    ring = np.arange(w * n * 2, dtype=float).reshape(w, n, 2)
    return replace(mem, history=ring, head=head)


def test_the_window_drops_the_oldest_row_and_appends_the_new_one_oldest_first() -> None:
    w, n = 5, 3
    for head in range(w):
        mem = _ring_memory(w, n, head)
        oldest_first = np.roll(mem.history, -head, axis=0)
        row = np.full((n, 2), -1.0)
        hist, window = advance_history(mem, row)
        assert np.array_equal(hist, np.concatenate([oldest_first[1:], row[None]]))
        assert window[0].shape == (2 * w, n, 2) and window[2] == 0


def test_a_chain_of_steps_writes_in_place_and_matches_a_ring() -> None:
    w, n = 4, 2
    mem = _ring_memory(w, n, 0)
    ring, head = mem.history.copy(), 0
    first_buffer = None
    for k in range(3 * w):
        row = np.full((n, 2), float(k))
        hist, window = advance_history(mem, row)
        ring[head] = row
        head = (head + 1) % w
        assert np.array_equal(hist, np.roll(ring, -head, axis=0))
        if k == 0:
            first_buffer = window[0]
        if 0 < k < w + 1:  # the first buffer (2 W rows) holds W + 1 more rows in place
            assert window[0] is first_buffer
        mem = replace(mem, history=hist, head=0, window=window)


def test_stepping_one_memory_twice_changes_neither_it_nor_the_first_result() -> None:
    w, n = 4, 2
    mem = _ring_memory(w, n, 0)
    hist, window = advance_history(mem, np.zeros((n, 2)))
    parent = replace(mem, history=hist, head=0, window=window)
    kept = parent.history.copy()
    a, wa = advance_history(parent, np.full((n, 2), 1.0))
    a_kept = a.copy()
    b, wb = advance_history(parent, np.full((n, 2), 2.0))  # a second child: copies
    assert np.array_equal(parent.history, kept)
    assert np.array_equal(a, a_kept) and wb[0] is not wa[0]
    assert np.array_equal(b[:-1], a[:-1]) and np.all(b[-1] == 2.0) and np.all(a[-1] == 1.0)


def test_the_controller_gives_the_same_tick_from_the_same_memory_twice() -> None:
    n = 6
    xy = np.c_[np.arange(n) * 0.5, np.zeros(n)]
    ctrl = FleetController(preset("default"), RobotParams(), np.zeros((n, 2)), np.arange(n))
    slots = SlotTargets(
        xy + [1.0, 0.3], np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(n), np.zeros(n)
    )
    state = FleetState.at_rest(xy, np.zeros(n))
    mem = ctrl.initial_memory(state)
    rng = np.random.default_rng(0)
    for _ in range(3):
        _, mem, _ = ctrl.step(state, slots, geometry.empty_shapes(), mem, rng)
    first = ctrl.step(state, slots, geometry.empty_shapes(), mem, np.random.default_rng(1))
    again = ctrl.step(state, slots, geometry.empty_shapes(), mem, np.random.default_rng(1))
    assert np.array_equal(first[1].history, again[1].history)
    assert np.array_equal(first[0].left, again[0].left)
