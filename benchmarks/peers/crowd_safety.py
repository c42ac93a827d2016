"""Safety over a run: overlapping robot pairs and the minimum clearance (numpy and scipy).

Every runner records its robots' positions after every step it runs (warm-up, timed and
any further untimed steps) with a :class:`Recorder`, outside the timed region: one copy
into a preallocated (T, N, 2) array. After the run :func:`disc_safety` counts, with a
``scipy.spatial.cKDTree`` per step (never the N^2 distance matrix):

* ``overlap_pairs``: distinct robot pairs whose discs of radius ``radius`` overlapped or
  touched (centre distance <= 2 * radius) at one step at least;
* ``overlap_pair_steps``: the sum over steps of the pairs overlapping at that step;
* ``min_clearance_m``: the smallest centre distance minus 2 * radius over every pair and
  step (negative: the deepest overlap).

A simulator that pushes overlapping discs apart inside its step (navground does, by
1 mm past contact) leaves no overlap in the positions it returns; its runner records the
pairs its own collision check found at each step (:meth:`Recorder.add_pairs`), and
those count as overlapping too.

The peers simulate discs, so their footprint is that disc. This project's robots are
0.30 x 0.30 m squares; ``compare.py`` adds their exact square-footprint figures to the
disc ones.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

Array = NDArray[np.float64]
Pairs = NDArray[np.intp]

SAFETY_COLUMNS = ("run_steps", "overlap_pairs", "overlap_pair_steps", "min_clearance_m")
"""CSV columns of the disc figures, in every row."""
PROGRESS_COLUMNS = ("arrived", "median_to_goal_m")
"""CSV columns of how far the robots got in the run (a fleet that stands still is safe)."""


class Recorder:
    """Positions (and, when asked, headings) of N robots after each of ``steps`` steps."""

    def __init__(self, n: int, steps: int, headings: bool = False) -> None:
        self.xy = np.zeros((steps, n, 2))
        self.theta = np.zeros((steps, n)) if headings else None
        self.count = 0
        self.reported: list[Pairs] = []

    def add_pairs(self, pairs: Pairs) -> None:
        """Pairs (P, 2) that the simulator itself found in contact at the step just recorded."""
        self.reported.append(np.asarray(pairs, dtype=np.intp).reshape(-1, 2))

    def __call__(self, xy: Array, theta: Array | None = None) -> None:
        """Store one step: ``xy`` (N, 2) positions, m; ``theta`` (N,) headings, rad."""
        if self.count >= self.xy.shape[0]:
            raise IndexError(f"Recorder holds {self.xy.shape[0]} steps; step {self.count + 1}")
        self.xy[self.count] = xy
        if self.theta is not None and theta is not None:
            self.theta[self.count] = theta
        self.count += 1

    @property
    def positions(self) -> Array:
        """(T, N, 2) the recorded steps."""
        return self.xy[: self.count]

    @property
    def headings(self) -> Array:
        """(T, N) the recorded headings (empty when none were recorded)."""
        return np.zeros((0, 0)) if self.theta is None else self.theta[: self.count]


def close_pairs(xy: Array, distance: float) -> Pairs:
    """(P, 2) index pairs i < j whose centres lie within ``distance`` (cKDTree)."""
    if xy.shape[0] < 2:
        return np.zeros((0, 2), dtype=np.intp)
    pairs = cKDTree(xy).query_pairs(distance, output_type="ndarray")
    return np.asarray(pairs, dtype=np.intp).reshape(-1, 2)


def nearest_distance(xy: Array) -> float:
    """The smallest centre distance between two robots, m (+inf for fewer than 2)."""
    if xy.shape[0] < 2:
        return float("inf")
    dist, _ = cKDTree(xy).query(xy, k=2)
    return float(dist[:, 1].min())


def _keys(pairs: Pairs, n: int) -> NDArray[np.int64]:
    """One integer per pair i < j of (P, 2) ``pairs`` over ``n`` robots: i * n + j."""
    return pairs[:, 0].astype(np.int64) * n + pairs[:, 1]


def count_pairs(per_step: list[Pairs], n: int) -> tuple[int, int]:
    """(distinct pairs, pair-steps) of per-step (P, 2) pair lists (i < j) over ``n`` robots."""
    if not per_step:
        return 0, 0
    keys = np.concatenate([_keys(p, n) for p in per_step])
    return int(np.unique(keys).size), int(keys.size)


def progress(positions: Array, goals: Array, tolerance: float) -> dict[str, object]:
    """:data:`PROGRESS_COLUMNS` at the last recorded step: robots within ``tolerance`` of
    their (N, 2) ``goals``, and the median distance still to go, m."""
    to_go = np.linalg.norm(positions[-1] - goals, axis=1)
    return {
        "arrived": int(np.count_nonzero(to_go <= tolerance)),
        "median_to_goal_m": round(float(np.median(to_go)), 3),
    }


def disc_safety(
    positions: Array, radius: float, reported: Sequence[Pairs] = ()
) -> dict[str, object]:
    """The disc figures of :data:`SAFETY_COLUMNS` over the (T, N, 2) ``positions``, with
    the pairs the simulator ``reported`` in contact at some step (:meth:`Recorder.add_pairs`)
    counted as overlapping at that step too."""
    t, n = positions.shape[0], positions.shape[1]
    overlapping = [close_pairs(positions[k], 2.0 * radius) for k in range(t)]
    for k, pairs in enumerate(reported):
        ordered = np.sort(np.asarray(pairs, dtype=np.intp).reshape(-1, 2), axis=1)
        keys = np.unique(np.concatenate([_keys(overlapping[k], n), _keys(ordered, n)]))
        overlapping[k] = np.stack([keys // n, keys % n], axis=1).astype(np.intp)
    nearest = min((nearest_distance(positions[k]) for k in range(t)), default=float("inf"))
    pairs, pair_steps = count_pairs(overlapping, n)
    return {
        "run_steps": t,
        "overlap_pairs": pairs,
        "overlap_pair_steps": pair_steps,
        "min_clearance_m": round(nearest - 2.0 * radius, 4),
    }
