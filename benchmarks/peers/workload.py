"""The common workload of the peer comparison (pure numpy: no simulator is imported here).

N disc robots of the project's size and speed go to goals 5 m away:

* radius 0.212 m: the circle circumscribing the 30 x 30 cm square footprint
  (``RobotParams().half_diagonal``);
* top speed 0.5 m/s (``RobotParams().speed_max``);
* start on a square grid of 0.60 m pitch centred on the origin, each point moved by
  up to +-0.08 m per axis (seeded), which keeps every pair apart (0.60 - 2 * 0.08 =
  0.44 m > 2 * 0.212 m); that puts about 38 other centres inside 2.1 m of an
  interior robot, close to the paper's density;
* each robot's goal lies 5 m away in a random direction (seeded) and the robot starts
  facing it;
* one step is dt = 0.05 s (20 Hz).

Every runner (``run_irsim.py``, ``run_navground.py``, ``run_pyrvo.py`` and this
project's ``compare.py``) builds its scene from :func:`make_workload`, times
:data:`STEPS` steps after :data:`WARMUP` warm-up steps one by one with
:func:`time_steps` and reports the median with :func:`row`. The same function records
the robots after every step, outside the timed region, for the safety columns of
``crowd_safety.py`` (``--safety-steps`` runs further untimed steps for them).

Every figure of the comparison is single-threaded: each runner sets
``OMP_NUM_THREADS=1`` (and the BLAS equivalents) before numpy or a simulator is
imported, and importing this module does the same for a script that imports it first.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
os.environ.setdefault("NUMEXPR_NUM_THREADS", "1")
os.environ.setdefault("VECLIB_MAXIMUM_THREADS", "1")
os.environ.setdefault("BLIS_NUM_THREADS", "1")

import argparse
import csv
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

RADIUS = 0.212
"""Robot radius, m: half the diagonal of the 0.30 x 0.30 m footprint (rounded)."""
MAX_SPEED = 0.5
"""Top speed, m/s."""
SPACING = 0.60
"""Grid pitch of the start positions, m."""
JITTER = 0.08
"""Largest shift of a start position from its grid point along each axis, m."""
GOAL_DISTANCE = 5.0
"""Distance from each start to its goal, m."""
DT = 0.05
"""Time step, s (20 Hz)."""
NEIGHBOUR_DIST = 2.1
"""Sensing range, m (the paper's P = 2.1 m): ORCA neighbour distance of every peer."""
MAX_NEIGHBOURS = 10
"""ORCA neighbours per agent (the RVO2 examples' value)."""
TIME_HORIZON = 5.0
"""ORCA time horizon for agents (and for obstacles; the workload has none), s."""
GOAL_TOLERANCE = 0.05
"""A robot this close to its goal counts as arrived, m."""
SEED = 0
STEPS = 50
WARMUP = 5
SAFETY_STEPS = 300
"""Steps of the whole run over which the safety columns count (warm-up, timed, then
untimed): 15 s, past the 10 s a robot needs for its 5 m at top speed."""
COLUMNS = (
    "simulator",
    "version",
    "n",
    "ms_per_step",
    "robot_steps_per_s",
    "cpu_ms_per_step",
    "run_steps",
    "overlap_pairs",
    "overlap_pair_steps",
    "min_clearance_m",
    "arrived",
    "median_to_goal_m",
    "square_overlap_pairs",
    "square_overlap_pair_steps",
    "square_min_clearance_m",
)
"""CSV columns: the speed (wall time; the process CPU time beside it, which other jobs on
the machine inflate less), then the safety over the run (``crowd_safety.py``; the
``square_*`` ones only for this project's rows, whose footprints are squares)."""


@dataclass(frozen=True)
class Workload:
    """Start poses and goals of N robots (robots on the leading axis)."""

    xy: np.ndarray
    """(N, 2) start positions, m."""
    theta: np.ndarray
    """(N,) start headings, rad (each robot faces its goal)."""
    goals: np.ndarray
    """(N, 2) goal positions, m."""
    radius: float = RADIUS
    max_speed: float = MAX_SPEED
    dt: float = DT

    @property
    def n(self) -> int:
        return int(self.xy.shape[0])

    def preferred_velocity(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) velocity towards the goal at top speed, slowing to arrive in one step."""
        delta = self.goals - xy
        dist = np.linalg.norm(delta, axis=1, keepdims=True)
        speed = np.minimum(self.max_speed, dist / self.dt)
        return np.where(dist > 1e-9, delta / np.maximum(dist, 1e-12) * speed, 0.0)


def make_workload(n: int, seed: int = SEED) -> Workload:
    """The seeded scene of ``n`` robots described in the module docstring."""
    if n < 1:
        raise ValueError(f"need at least one robot, got n={n}")
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(n)))
    idx = np.arange(n)
    grid = np.stack([idx % side, idx // side], axis=1).astype(float)
    grid -= (side - 1) / 2.0
    xy = grid * SPACING + rng.uniform(-JITTER, JITTER, size=(n, 2))
    angle = rng.uniform(-np.pi, np.pi, size=n)
    goals = xy + GOAL_DISTANCE * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    return Workload(xy=xy, theta=angle.copy(), goals=goals)


def neighbour_counts(xy: np.ndarray, radius: float = NEIGHBOUR_DIST) -> np.ndarray:
    """(N,) number of other robots whose centre lies within ``radius`` (brute force, chunked)."""
    counts = np.empty(xy.shape[0], dtype=np.int64)
    for lo in range(0, xy.shape[0], 1000):
        d2 = np.sum((xy[lo : lo + 1000, None, :] - xy[None, :, :]) ** 2, axis=2)
        counts[lo : lo + 1000] = np.count_nonzero(d2 <= radius * radius, axis=1) - 1
    return counts


def time_steps(
    step: Callable[[], object],
    steps: int = STEPS,
    warmup: int = WARMUP,
    record: Callable[[], object] | None = None,
    run_steps: int = 0,
    cpu: list[float] | None = None,
) -> list[float]:
    """Call ``step`` ``warmup`` times untimed, then ``steps`` times; seconds of each timed call.

    ``record`` (when given) is called after every step, outside the timed region; then
    ``step`` (and ``record``) run untimed until ``run_steps`` steps have run in all.
    ``cpu`` (when given) receives the process CPU seconds of each timed call.
    """
    for _ in range(warmup):
        step()
        if record is not None:
            record()
    times = []
    for _ in range(steps):
        c0 = time.process_time()
        t0 = time.perf_counter()
        step()
        times.append(time.perf_counter() - t0)
        if cpu is not None:
            cpu.append(time.process_time() - c0)
        if record is not None:
            record()
    for _ in range(run_steps - warmup - steps):
        step()
        if record is not None:
            record()
    return times


def run_length(args: argparse.Namespace) -> int:
    """Steps of the whole run: warm-up + timed, or ``--safety-steps`` when that is more."""
    return max(int(args.warmup) + int(args.steps), int(args.safety_steps))


def row(
    simulator: str, version: str, n: int, times: Sequence[float], cpu: Sequence[float] = ()
) -> dict[str, object]:
    """One CSV row from the per-step wall times: the median, and robots moved per second;
    with the per-step process CPU times ``cpu``, their median too."""
    ms = 1000.0 * float(np.median(times))
    out: dict[str, object] = {
        "simulator": simulator,
        "version": version,
        "n": n,
        "ms_per_step": round(ms, 4),
        "robot_steps_per_s": round(n / (ms / 1000.0), 1),
    }
    if len(cpu):
        out["cpu_ms_per_step"] = round(1000.0 * float(np.median(cpu)), 4)
    return out


def write_rows(path: str | Path | None, rows: Iterable[dict[str, object]]) -> None:
    """Write ``rows`` as CSV with :data:`COLUMNS` (a header even when there is no row;
    a column a row lacks stays empty)."""
    rows = list(rows)
    if path is None:
        return
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def parse_args(
    description: str | None,
    argv: Sequence[str] | None = None,
    extra: Iterable[tuple[str, dict[str, Any]]] = (),
) -> argparse.Namespace:
    """The options every runner takes: ``--n 1000,10000 --steps 50 --warmup 5 --out FILE``.

    ``extra`` adds runner-specific options as ``(flag, add_argument keywords)``.
    """
    ap = argparse.ArgumentParser(
        description=description, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--n", default="1000,10000", help="comma-separated fleet sizes")
    ap.add_argument("--steps", type=int, default=STEPS, help="timed steps per fleet size")
    ap.add_argument("--warmup", type=int, default=WARMUP, help="untimed steps first")
    ap.add_argument("--seed", type=int, default=SEED, help="seed of the scene")
    ap.add_argument(
        "--safety-steps",
        type=int,
        default=SAFETY_STEPS,
        help="steps of the whole run, over which overlaps are counted: warm-up, timed, then"
        f" untimed steps (default {SAFETY_STEPS}; 0: warm-up + timed only)",
    )
    ap.add_argument("--out", default=None, help="CSV file to write (default: print only)")
    for flag, kwargs in extra:
        ap.add_argument(flag, **kwargs)
    args = ap.parse_args(argv)
    args.sizes = [int(x) for x in str(args.n).split(",") if x.strip()]
    return args


def report(line: str) -> None:
    """Progress and notes go to stderr so stdout stays the result table."""
    print(line, file=sys.stderr, flush=True)


def print_rows(rows: Iterable[dict[str, object]]) -> None:
    """The rows as an aligned plain-text table on stdout."""
    print(
        f"{'simulator':<28} {'version':<10} {'n':>7} {'ms/step':>10} {'robot-steps/s':>14}"
        f" {'run steps':>9} {'overlap pairs':>13} {'pair-steps':>10} {'min clear m':>11}"
    )
    for r in rows:
        print(
            f"{r['simulator']!s:<28} {r['version']!s:<10} {r['n']:>7} "
            f"{float(r['ms_per_step']):>10.2f} {float(r['robot_steps_per_s']):>14.0f}"
            f" {r.get('run_steps', '')!s:>9} {r.get('overlap_pairs', '')!s:>13}"
            f" {r.get('overlap_pair_steps', '')!s:>10} {r.get('min_clearance_m', '')!s:>11}"
        )


if __name__ == "__main__":
    for size in (1000, 10000):
        w = make_workload(size)
        counts = neighbour_counts(w.xy)
        print(
            f"n={size}: neighbours within {NEIGHBOUR_DIST} m: median {np.median(counts):.0f}, "
            f"max {counts.max()}, min {counts.min()}"
        )
