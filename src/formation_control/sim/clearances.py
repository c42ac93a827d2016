"""Body clearances of a recorded run: robot footprints, robot-robot clearance (every
pair, or the near pairs that can hold the minimum), robot-obstacle clearance.

Robot footprints are ``setup.robot.length x setup.robot.width`` rectangles centred on
each robot's recorded position and rotated by its heading; clearances are the signed
distances of :func:`formation_control.geometry.clearance` (``<= 0``: contact/overlap), in
metres, with the time axis first (``(T+1, ...)``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from formation_control.geometry import clearance, rect_vertices
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import SimResult

Array = NDArray[np.float64]

# Rows handed to geometry.clearance at once (bounds the O(rows * V * W) temporaries).
_CHUNK_ROWS = 65536
# Fleets with at most this many robot pairs measure every pair (min_robot_clearance).
_ALL_PAIRS = 256
# Tolerance on the limit checks (commands exactly at a limit are not violations).


def footprints(result: SimResult, setup: Setup) -> Array:
    """(T+1, N, 4, 2) corners of every robot's footprint at every sample, m (CCW)."""
    rb = setup.robot
    return rect_vertices(result.xy, result.theta, rb.length, rb.width)


def _time_chunks(n_t: int, rows_per_step: int) -> list[slice]:
    """Slices of whole time steps holding about ``_CHUNK_ROWS`` clearance rows each."""
    step = max(1, _CHUNK_ROWS // max(rows_per_step, 1))
    return [slice(s, min(n_t, s + step)) for s in range(0, n_t, step)]


def robot_robot_clearance(result: SimResult, setup: Setup) -> Array:
    """(T+1, P) body clearance of every robot pair i < j (P = N (N-1) / 2), m.

    Pairs are in ``numpy.triu_indices(N, 1)`` order; P = 0 gives a (T+1, 0) array.
    Vectorised over time x pairs, evaluated in chunks of time steps.
    """
    fp = footprints(result, setup)
    n_t, n = fp.shape[0], fp.shape[1]
    i, j = np.triu_indices(n, 1)
    p = i.size
    out = np.zeros((n_t, p))
    if p == 0:
        return out
    for sl in _time_chunks(n_t, p):
        k = (sl.stop - sl.start) * p
        a = fp[sl, i].reshape(k, 4, 2)
        b = fp[sl, j].reshape(k, 4, 2)
        rad = setup.robot.radius
        out[sl] = clearance(a, rad, b, rad)[0].reshape(-1, p)
    return out


def min_robot_clearance(result: SimResult, setup: Setup, all_pairs: bool | None = None) -> Array:
    """(T+1,) smallest body clearance over every robot pair at each sample, m.

    The minimum over pairs of :func:`robot_robot_clearance` (``+inf`` with fewer than two
    robots; NaN at a sample with a non-finite pose), measured on the pairs that can hold
    it: a footprint contains its centre, so a pair's clearance is at most its centres'
    distance d and at least d - 2c (c: the footprint's circumradius plus its rounding
    radius); at a sample whose closest centres are d* apart only pairs with d <= d* + 2c
    can hold the minimum, and a k-d tree (scipy) finds them. Work and memory follow the
    robots' near pairs, not all N (N-1) / 2. ``all_pairs`` forces either way (default:
    every pair for fleets of at most 256 pairs); both give the same values."""
    xy = np.asarray(result.xy, dtype=np.float64)
    n_t, n = xy.shape[0], xy.shape[1]
    if n < 2:
        return np.full(n_t, np.inf)
    fp = footprints(result, setup)
    finite = np.isfinite(fp).all(axis=(1, 2, 3))
    if all_pairs if all_pairs is not None else n * (n - 1) // 2 <= _ALL_PAIRS:
        every = robot_robot_clearance(result, setup).min(axis=1)
        return np.where(finite, every, np.nan)
    from scipy.spatial import cKDTree  # only here: a robot process never loads it

    rb = setup.robot
    reach = 2.0 * (0.5 * float(np.hypot(rb.length, rb.width)) + rb.radius)
    out = np.full(n_t, np.inf)
    out[~finite] = np.nan
    rows: list[NDArray[np.intp]] = []
    held = 0

    def measure() -> None:
        tij = np.concatenate(rows)
        for sl in _time_chunks(len(tij), 1):
            t, i, j = tij[sl, 0], tij[sl, 1], tij[sl, 2]
            clear = clearance(fp[t, i], rb.radius, fp[t, j], rb.radius)[0]
            np.minimum.at(out, t, clear)
        rows.clear()

    for t in np.flatnonzero(finite):  # a loop over samples; the robots go to the tree
        tree = cKDTree(xy[t])
        d, _ = tree.query(xy[t], k=2)
        pairs = tree.query_pairs(float(d[:, 1].min()) + reach, output_type="ndarray")
        rows.append(np.column_stack([np.full(len(pairs), t, dtype=np.intp), pairs]))
        held += len(pairs)
        if held >= _CHUNK_ROWS:
            measure()
            held = 0
    if rows:
        measure()
    return out


def robot_obstacle_pairs(result: SimResult, setup: Setup) -> Array:
    """(T+1, N, K) signed body clearance of every robot to every obstacle, m."""
    fp = footprints(result, setup)
    n_t, n = fp.shape[0], fp.shape[1]
    obs = setup.obstacles
    m = len(obs)
    out = np.full((n_t, n, m), np.inf)
    if m == 0 or n == 0:
        return out
    for sl in _time_chunks(n_t, n * m):
        rows = (sl.stop - sl.start) * n  # (time, robot) rows, each against every obstacle
        a = np.repeat(fp[sl].reshape(rows, 4, 2), m, axis=0)
        b = np.tile(obs.vertices, (rows, 1, 1))
        rb = np.tile(obs.radius, rows)
        clear = clearance(a, setup.robot.radius, b, rb)[0]
        out[sl] = clear.reshape(-1, n, m)
    return out


def robot_obstacle_clearance(result: SimResult, setup: Setup) -> Array:
    """(T+1, N) body clearance of every robot to its nearest obstacle, m.

    The minimum over ``setup.obstacles`` (rounded by each obstacle's radius) of the signed
    clearance to the robot's footprint; ``+inf`` everywhere when there is no obstacle.
    Vectorised over time x robots x obstacles, evaluated in chunks of time steps.
    """
    pairs = robot_obstacle_pairs(result, setup)
    if pairs.shape[2] == 0:
        return np.full(pairs.shape[:2], np.inf)
    return np.asarray(pairs.min(axis=2))


def body_clearances(result: SimResult, setup: Setup) -> tuple[Array, Array]:
    """Minimum body clearances per sample, m.

    Returns
    -------
    robot_robot : (T+1,) minimum over all robot pairs of the footprint clearance
        (``+inf`` with fewer than two robots).
    robot_obstacle : (T+1,) minimum over all robots and obstacles (``+inf`` with no
        obstacle).
    """
    rr_min = min_robot_clearance(result, setup)
    ro = robot_obstacle_clearance(result, setup)
    n_t = result.t.shape[0]
    ro_min = ro.min(axis=1) if ro.shape[1] else np.full(n_t, np.inf)
    return rr_min, ro_min
