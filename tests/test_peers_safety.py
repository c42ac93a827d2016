"""The peer comparison's safety columns (benchmarks/peers): counts against brute force.

``crowd_safety.disc_safety`` (cKDTree per step) and ``compare.square_safety`` (exact
footprint clearance on the pairs that can matter) must give exactly what an all-pairs
evaluation gives; ``workload.time_steps`` must record every step it runs and keep the
recording out of the timed region.
"""

from __future__ import annotations

import importlib
import os
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from formation_control import geometry
from formation_control.model import RobotParams

PEERS = Path(__file__).resolve().parents[1] / "benchmarks" / "peers"


def _load(name: str) -> ModuleType:
    """Import a module of benchmarks/peers; its one-thread settings of os.environ are
    undone so that they do not leak into the rest of the test session."""
    saved = dict(os.environ)
    sys.path.insert(0, str(PEERS))
    try:
        return importlib.import_module(name)
    finally:
        sys.path.remove(str(PEERS))
        os.environ.clear()
        os.environ.update(saved)


wl = _load("workload")
cs = _load("crowd_safety")
compare = _load("compare")


def _crowd(seed: int, steps: int = 6, n: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """(T, N, 2) positions packed densely enough to overlap, and (T, N) headings."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, 2.5, size=(steps, n, 2))
    theta = rng.uniform(-np.pi, np.pi, size=(steps, n))
    return xy, theta


def _brute_disc(xy: np.ndarray, radius: float) -> tuple[int, int, float]:
    n = xy.shape[1]
    i, j = np.triu_indices(n, 1)
    d = np.linalg.norm(xy[:, i] - xy[:, j], axis=2)  # (T, P)
    over = d <= 2 * radius
    distinct = int(np.count_nonzero(over.any(axis=0)))
    return distinct, int(over.sum()), float(d.min() - 2 * radius)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_disc_safety_matches_all_pairs(seed: int) -> None:
    xy, _ = _crowd(seed)
    got = cs.disc_safety(xy, wl.RADIUS)
    distinct, pair_steps, lowest = _brute_disc(xy, wl.RADIUS)
    assert pair_steps > distinct > 0  # the crowd overlaps, and some pairs for several steps
    assert got["run_steps"] == xy.shape[0]
    assert got["overlap_pairs"] == distinct
    assert got["overlap_pair_steps"] == pair_steps
    assert got["min_clearance_m"] == pytest.approx(lowest, abs=1e-4)


def test_reported_pairs_count_once_with_the_geometric_ones() -> None:
    xy = np.array([[[0.0, 0.0], [0.3, 0.0], [5.0, 0.0]], [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]])
    # step 0: (0, 1) overlaps and is also reported; step 1: (1, 2) reported only
    reported = [np.array([[1, 0]]), np.array([[1, 2]])]
    got = cs.disc_safety(xy, wl.RADIUS, reported)
    assert (got["overlap_pairs"], got["overlap_pair_steps"]) == (2, 2)
    assert got["min_clearance_m"] == pytest.approx(0.3 - 2 * wl.RADIUS, abs=1e-4)


@pytest.mark.parametrize("seed", [0, 3])
def test_square_safety_matches_all_pairs(seed: int) -> None:
    xy, theta = _crowd(seed, steps=4, n=40)
    robot = RobotParams()
    got = compare.square_safety(xy, theta, robot)
    n = xy.shape[1]
    i, j = np.triu_indices(n, 1)
    over_any = np.zeros(i.size, dtype=bool)
    pair_steps, lowest = 0, np.inf
    for k in range(xy.shape[0]):
        verts = geometry.rect_vertices(xy[k], theta[k], robot.length, robot.width)
        clear = geometry.footprint_clearance_matrix(verts, verts)[i, j]
        over = geometry.overlaps(clear)
        over_any |= over
        pair_steps += int(over.sum())
        lowest = min(lowest, float(clear.min()))
    assert pair_steps > 0
    assert got["square_overlap_pairs"] == int(over_any.sum())
    assert got["square_overlap_pair_steps"] == pair_steps
    assert got["square_min_clearance_m"] == pytest.approx(lowest, abs=1e-4)
    # squares inside their discs: never more overlap than the discs of the same run
    disc = cs.disc_safety(xy, robot.half_diagonal)
    assert got["square_overlap_pair_steps"] <= disc["overlap_pair_steps"]


def test_square_safety_sees_the_nearest_pair_when_nothing_overlaps() -> None:
    robot = RobotParams()
    # two squares side by side 0.20 m apart, a third far away: their centres are farther
    # apart than the discs' 2 * 0.212 m, so only the search radius grown from the nearest
    # distance reaches them
    xy = np.array([[[0.0, 0.0], [0.5, 0.0], [9.0, 9.0]]])
    theta = np.zeros((1, 3))
    got = compare.square_safety(xy, theta, robot)
    assert got["square_overlap_pairs"] == 0
    assert got["square_min_clearance_m"] == pytest.approx(0.5 - robot.length, abs=1e-9)


def test_time_steps_records_every_step_outside_the_timer(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    clock = {"t": 0.0}
    log: list[str] = []

    def step() -> None:
        clock["t"] += 0.001
        log.append("step")

    def record() -> None:
        clock["t"] += 1.0  # would dominate any timed figure it leaked into
        log.append("record")

    monkeypatch.setattr(wl.time, "perf_counter", lambda: clock["t"])
    times = wl.time_steps(step, steps=4, warmup=2, record=record, run_steps=9)
    assert times == pytest.approx([0.001] * 4)
    assert log == ["step", "record"] * 9


def test_recorder_refuses_a_step_past_its_length() -> None:
    rec = cs.Recorder(3, 1)
    rec(np.zeros((3, 2)))
    with pytest.raises(IndexError, match="holds 1 steps"):
        rec(np.zeros((3, 2)))


def test_progress_counts_arrivals_and_the_median_distance_left() -> None:
    goals = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
    last = np.array([[0.03, 0.0], [1.0, 0.5], [0.0, 0.0]])  # 3 cm, 0.5 m and 2 m to go
    got = cs.progress(np.stack([np.zeros((3, 2)), last]), goals, 0.05)
    assert got == {"arrived": 1, "median_to_goal_m": 0.5}
