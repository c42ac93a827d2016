"""Metrics of a recorded run: tracking error, body clearances, recovery, limit checks.

Pure functions over a :class:`~formation_control.sim.simulator.SimResult` and its
:class:`~formation_control.sim.setup.Setup`; no plotting, no I/O.  Arrays keep the
time axis first: ``(T+1, ...)`` with one row per recorded sample.  Distances are in
metres unless a name or docstring says millimetres (``_mm``); times in seconds.

Robot footprints are ``setup.robot.length x setup.robot.width`` rectangles centred on
each robot's recorded position and rotated by its heading; clearances are the signed
distances of :func:`formation_control.geometry.clearance` (``<= 0``: contact/overlap).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from formation_control.sim.arrival import arrival, verdict
from formation_control.sim.clearances import (
    body_clearances,
    footprints,
    min_robot_clearance,
    robot_obstacle_clearance,
    robot_obstacle_pairs,
    robot_robot_clearance,
)
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import SimResult

Array = NDArray[np.float64]

__all__ = [
    "body_clearances",
    "error_stats",
    "footprints",
    "limit_violations",
    "min_robot_clearance",
    "recovery_time",
    "robot_obstacle_clearance",
    "robot_robot_clearance",
    "summarize",
    "table1",
    "tracking_error",
]

_LIMIT_TOL = 1e-9


def _round(x: float | None, ndigits: int = 4) -> float | None:
    """Plain-float rounding for JSON; None and non-finite values become None."""
    if x is None:
        return None
    val = float(x)
    if not np.isfinite(val):
        return None
    return round(val, ndigits)


# ------------------------------------------------------------------------ tracking error


def tracking_error(result: SimResult) -> Array:
    """(T+1, N) tracking error ``||p_i - p_i*||`` of every robot at every sample, m."""
    return result.error


# -------------------------------------------------------------------------- clearances


# ---------------------------------------------------------------------------- errors


def error_stats(
    err: ArrayLike, t: ArrayLike, steady_windows: Sequence[tuple[float, float]]
) -> dict[str, dict[str, float | None]]:
    """Per-robot statistics of a tracking-error series, in millimetres.

    Parameters
    ----------
    err : (T+1, N) tracking error, m.
    t : (T+1,) sample times, s.
    steady_windows : (start, end) windows in s; ``steady_mean`` averages the samples with
        ``start <= t <= end`` for any window.

    Returns
    -------
    ``{"1": {"mean", "rms", "p95", "max", "steady_mean"}, ..., "N": {...}}`` in mm (plain,
    unrounded floats); ``steady_mean`` is None when no sample lies in a window.  With no
    sample at all every value is None.
    """
    e = np.asarray(err, dtype=np.float64) * 1000.0
    tt = np.asarray(t, dtype=np.float64)
    if e.ndim != 2 or tt.shape != (e.shape[0],):
        raise ValueError(f"err must be (T+1, N) and t (T+1,), got {e.shape} and {tt.shape}")
    mask = np.zeros(tt.shape, dtype=bool)
    for a, b in steady_windows:
        mask |= (tt >= a) & (tt <= b)
    out: dict[str, dict[str, float | None]] = {}
    for i in range(e.shape[1]):
        col = e[:, i]
        if col.size == 0:
            out[str(i + 1)] = dict.fromkeys(("mean", "rms", "p95", "max", "steady_mean"))
            continue
        out[str(i + 1)] = {
            "mean": float(np.mean(col)),
            "rms": float(np.sqrt(np.mean(col * col))),
            "p95": float(np.percentile(col, 95.0)),
            "max": float(np.max(col)),
            "steady_mean": float(np.mean(col[mask])) if mask.any() else None,
        }
    return out


def passing_time(
    result: SimResult, setup: Setup, near: float = 1.0, clear: Array | None = None
) -> float | None:
    """When the last robot has passed the last obstacle it came close to, s.

    Robot i has passed obstacle k at time t when its whole footprint lies beyond the
    obstacle's far side along the heading of i's leader at t (the smallest projection of
    the footprint on that heading exceeds the largest projection of the obstacle,
    radius included). Only robot/obstacle pairs that came within ``setup.passing_radius``
    count, and only samples with the body within ``near`` (m) of the obstacle are
    examined, so a later turn of the path cannot make an obstacle "ahead" again.
    Returns the sample time just after the last not-yet-passed sample, or None when no
    robot came within the passing radius. ``clear``: the run's
    :func:`~formation_control.sim.clearances.robot_obstacle_pairs`, when already computed.
    """
    t = result.t
    k = len(setup.obstacles)
    if k == 0:
        return None
    if setup.leaders:
        heads = np.stack([ld.sample(t).heading for ld in setup.leaders], axis=1)  # (T+1, G)
        h = heads[:, setup.group]  # (T+1, N)
    else:  # no leader to follow: the robots' own headings
        h = result.theta
    hv = np.stack([np.cos(h), np.sin(h)], axis=-1)  # (T+1, N, 2)
    body = footprints(result, setup)  # (T+1, N, 4, 2)
    rob_min = np.einsum("tnvd,tnd->tnv", body, hv).min(axis=2)  # (T+1, N)
    obs_v = setup.obstacles.vertices  # (K, V, 2)
    obs_max = np.einsum("kvd,tnd->tnkv", obs_v, hv).max(axis=3) + setup.obstacles.radius
    passed = rob_min[:, :, None] > obs_max  # (T+1, N, K)
    if clear is None:
        clear = robot_obstacle_pairs(result, setup)  # (T+1, N, K)
    close = np.any(clear < setup.passing_radius, axis=0)  # (N, K)
    if not np.any(close):
        return None
    pending = (~passed) & (clear < near) & close[None]
    idx = np.flatnonzero(np.any(pending, axis=(1, 2)))
    if idx.size == 0:
        return float(t[0])
    last = int(idx[-1])
    return float(t[min(last + 1, len(t) - 1)])


def recovery_time(
    err: ArrayLike, t: ArrayLike, t_pass: float | None, threshold: float
) -> float | None:
    """Time the formation needs to restore itself after passing the obstacles, s.

    err (T+1, N) tracking error, m; t (T+1,) s; t_pass from :func:`passing_time`.
    Returns ``t_rec - t_pass`` with t_rec the first sample ``>= t_pass`` from which every
    robot's error stays below ``threshold`` (m) to the end of the run; None when there
    is no t_pass or the formation had not recovered by the end.
    """
    e = np.asarray(err, dtype=np.float64)
    tt = np.asarray(t, dtype=np.float64)
    if e.ndim != 2 or tt.shape != (e.shape[0],):
        raise ValueError(f"err must be (T+1, N) and t (T+1,), got {e.shape}, {tt.shape}")
    if t_pass is None:
        return None
    k_pass = int(np.searchsorted(tt, t_pass - 1e-9))
    ok = np.all(e < threshold, axis=1)  # NaN errors count as not recovered
    bad = np.flatnonzero(~ok[k_pass:])
    if bad.size == 0:
        k_rec = k_pass
    else:
        k_rec = k_pass + int(bad[-1]) + 1
        if k_rec >= tt.shape[0]:
            return None
    return float(tt[k_rec] - tt[k_pass])


# ---------------------------------------------------------------------- limit checks


def limit_violations(result: SimResult, setup: Setup, dt: float) -> dict[str, int]:
    """Commanded wheel speeds that break the robot's limits (``setup.robot``).

    The commands are ``result.left`` / ``result.right`` (T+1, N) m/s at samples
    0..T-1; the last sample only repeats the previous command and is not checked (a run
    with a single sample checks that one).  Counts, over robots and ticks:

    * ``wheel_speed``: wheels with ``|left|`` or ``|right| > wheel_speed_max`` (each wheel
      counts once);
    * ``body_speed``: ``|(left + right) / 2| > speed_max``;
    * ``wheel_accel``: wheels changing by more than ``accel_max * dt`` from the previous
      command (from 0 at rest before the first one);
    * ``non_finite``: non-finite left or right commands (each wheel once);
    * ``total``: the sum of the four.

    All comparisons have a tolerance of 1e-9.
    """
    left = np.asarray(result.left, dtype=np.float64)
    right = np.asarray(result.right, dtype=np.float64)
    if left.shape[0] > 1:
        left, right = left[:-1], right[:-1]
    rb = setup.robot
    wheels = np.stack([left, right])  # (2, T, N)
    speed = np.abs(wheels) > rb.wheel_speed_max + _LIMIT_TOL
    body = np.abs(0.5 * (left + right)) > rb.speed_max + _LIMIT_TOL
    prev = np.concatenate([np.zeros_like(wheels[:, :1]), wheels[:, :-1]], axis=1)
    accel = np.abs(wheels - prev) > rb.accel_max * dt + _LIMIT_TOL
    non_finite = ~np.isfinite(wheels)
    detail = {
        "wheel_speed": int(speed.sum()),
        "body_speed": int(body.sum()),
        "wheel_accel": int(accel.sum()),
        "non_finite": int(non_finite.sum()),
    }
    detail["total"] = sum(detail.values())
    return detail


# ------------------------------------------------------------------------- summaries


def _sample_dt(t: Array) -> float:
    return float(t[1] - t[0]) if t.shape[0] > 1 else 0.0


def summarize(
    result: SimResult, setup: Setup, experiment: str, controller: str, seed: int
) -> dict[str, Any]:
    """JSON-ready summary of one run (plain Python values, floats rounded).

    Keys: ``experiment, controller, noise, seed, n_robots, collision_steps {robot_robot,
    robot_obstacle}`` (samples whose minimum clearance is ``<= 0``), ``min_clearance_m``
    (same keys, m, None without pairs/obstacles), ``tracking_error_mm`` (per robot "1".."N",
    see :func:`error_stats`, 0.1 mm), ``recovery_s`` (see :func:`recovery_time`, None if
    not applicable), ``recovery_threshold_mm``, ``passing_radius_m``, ``steady_windows_s``,
    ``deadlock_events``, ``feedback_activations``, ``governor_steps`` (robot-ticks),
    ``limit_violations`` (total) and ``limit_violation_detail``, ``duration_s``, ``steps``;
    how the run ended (:mod:`formation_control.sim.arrival`): ``final_error_mm`` (a list,
    robot 0 first), ``arrival_tolerance_mm``, ``arrived``, ``arrival_s`` (None if it did
    not arrive), ``stalled_robots`` (robot indices from 0), ``verdict`` (``"arrived"`` or
    ``"did not arrive: ..."``) and, with more than one formation, ``arrived_share``.
    Metres and seconds are rounded to 1e-4, millimetres to 0.1.
    """

    t = np.asarray(result.t, dtype=np.float64)
    err = tracking_error(result)
    rr = min_robot_clearance(result, setup)
    ro_pairs = robot_obstacle_pairs(result, setup)  # (T+1, N, K), once for both uses
    ro = ro_pairs.min(axis=(1, 2)) if ro_pairs.size else np.full(t.shape, np.inf)
    stats = error_stats(err, t, setup.steady_windows)
    t_pass = passing_time(result, setup, clear=ro_pairs)
    rec = recovery_time(err, t, t_pass, setup.recovery_threshold)
    limits = limit_violations(result, setup, _sample_dt(t))

    def _min(x: Array) -> float | None:
        x = x[~np.isnan(x)]
        return _round(float(np.min(x))) if x.size else None

    end = arrival(result, setup)
    final_mm = [_round(e * 1000.0, 1) for e in end.final_error]
    tol_mm = float(setup.arrival_tolerance * 1000.0)
    stalled = [int(k) for k in np.flatnonzero(end.stalled)]
    share = end.share if end.formations.size > 1 else None
    arrived = {
        "final_error_mm": final_mm,
        "arrival_tolerance_mm": _round(tol_mm, 1),
        "arrived": end.arrived,
        "arrival_s": _round(end.arrival_s),
        "stalled_robots": stalled,
        "verdict": verdict(end.arrived, stalled, final_mm, tol_mm, share),
    }
    if share is not None:
        arrived["arrived_share"] = _round(share)
    return {
        "experiment": str(experiment),
        "controller": str(controller),
        "noise": setup.noise.name,
        "seed": int(seed),
        "n_robots": setup.n,
        "collision_steps": {
            "robot_robot": int(np.count_nonzero(~(rr > 0.0))),  # NaN: a lost robot
            "robot_obstacle": int(np.count_nonzero(ro <= 0.0)),
        },
        "min_clearance_m": {"robot_robot": _min(rr), "robot_obstacle": _min(ro)},
        "tracking_error_mm": {
            k: {name: _round(v, 1) for name, v in s.items()} for k, s in stats.items()
        },
        "recovery_s": _round(rec),
        "recovery_threshold_mm": _round(setup.recovery_threshold * 1000.0, 1),
        "passing_radius_m": _round(setup.passing_radius),
        "steady_windows_s": [[_round(a), _round(b)] for a, b in setup.steady_windows],
        "deadlock_events": int(np.count_nonzero(result.new_deadlocks)),
        "feedback_activations": int(np.count_nonzero(result.feedback_active)),
        "governor_steps": int(np.count_nonzero(result.governed)),
        "limit_violations": int(limits["total"]),
        "limit_violation_detail": limits,
        "duration_s": _round(float(t[-1] - t[0])) if t.size else 0.0,
        "steps": max(int(t.shape[0]) - 1, 0),
        **arrived,
    }


def table1(
    err: ArrayLike,
    t: ArrayLike,
    table_times: Sequence[float],
    paper_table: Mapping[str, Sequence[float]],
) -> list[dict[str, float | None]]:
    """Tracking error per robot at given times, beside the paper's values (Table 1).

    Parameters
    ----------
    err : (T+1, N) tracking error, m.
    t : (T+1,) sample times, s.
    table_times : times at which to read the error, s; each uses the nearest sample, and
        times more than half a sample period outside the run are skipped.
    paper_table : ``{"E1": [...], ...}`` the paper's values in mm, the k-th entry belonging
        to ``table_times[k]``.

    Returns
    -------
    One dict per kept time: ``{"time_s", "E1", "E1_paper", "E2", ...}`` with ``time_s``
    the sample time used (s, 1e-4) and ``E<i>`` the error in mm (0.1); ``E<i>_paper`` is
    present when paper_table has the key ``E<i>`` (None if its list is too short).
    """
    e = np.asarray(err, dtype=np.float64)
    tt = np.asarray(t, dtype=np.float64)
    if e.ndim != 2 or tt.shape != (e.shape[0],):
        raise ValueError(f"err must be (T+1, N) and t (T+1,), got {e.shape} and {tt.shape}")
    rows: list[dict[str, float | None]] = []
    if tt.size == 0:
        return rows
    half = 0.5 * _sample_dt(tt)
    for k, when in enumerate(table_times):
        if when < tt[0] - half - 1e-9 or when > tt[-1] + half + 1e-9:
            continue
        idx = int(np.argmin(np.abs(tt - when)))
        row: dict[str, float | None] = {"time_s": _round(float(tt[idx]))}
        for i in range(e.shape[1]):
            key = f"E{i + 1}"
            row[key] = _round(e[idx, i] * 1000.0, 1)
            if key in paper_table:
                vals = paper_table[key]
                row[key + "_paper"] = float(vals[k]) if k < len(vals) else None
        rows.append(row)
    return rows
