"""Whether a run arrived: final errors, arrival time, stalled robots, formations arrived.

Pure functions over a :class:`~formation_control.sim.simulator.SimResult` and its
:class:`~formation_control.sim.setup.Setup`; no plotting, no I/O. Distances in m, times
in s. Robots are indexed 0..N-1, as in scenario files and messages.

* A formation has **arrived** at sample k when every one of its robots is within the
  tolerance (``Setup.arrival_tolerance``, 0.05 m by default, ``metrics:
  arrival_tolerance`` in a scenario) of the slot it tracks (``SimResult.slot_xy``: with
  slot exchange, the slot it took). The run has arrived when every formation has at the
  last sample; where the slots are then is the scenario's business (by default a run
  lasts until the leaders stop, plus 10 s, so they are the goal slots).
* **arrival time**: the first sample time from which every robot stays within the
  tolerance to the end of the run (None when the run did not arrive; 0 for a run that
  starts on its slots and never leaves them by more than the tolerance).
* A robot is **stalled** when, over the last :data:`STALL_WINDOW` (10 s) of the run, it
  is farther than the tolerance from its slot at every sample and never gets
  :data:`STALL_MOTION` (0.10 m) or more from where it was at the window's start: the
  trap benchmark's deadlock test (:mod:`formation_control.scenario.trap_families`), held
  at the end of the run. It reads the trajectory only, so it scores any controller and recorded runs
  alike. A run shorter than the window has no stalled robot.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from formation_control.sim.setup import Setup
from formation_control.sim.simulator import SimResult

Array = NDArray[np.float64]
Bool = NDArray[np.bool_]

__all__ = [
    "STALL_MOTION",
    "STALL_WINDOW",
    "Arrival",
    "arrival",
    "formations_arrived",
    "stalled",
    "verdict",
]

STALL_WINDOW = 10.0  # s, a stalled robot has stayed put this long at the end ...
STALL_MOTION = 0.10  # m, ... moving less than this from where it was at the window's start

_LISTED = 8  # robot numbers shown in a verdict before "..."


@dataclass(frozen=True)
class Arrival:
    """How a run ended (see the module docstring).

    final_error : (N,) distance of every robot from its slot at the last sample, m (NaN
        for a robot whose pose is not finite).
    arrived : every formation arrived at the last sample.
    arrival_s : first time from which every formation stays arrived, s (None if never).
    stalled : (N,) bool, robots stalled at the end.
    formations : (G,) bool, formations arrived at the last sample (group order).
    """

    final_error: Array
    arrived: bool
    arrival_s: float | None
    stalled: Bool
    formations: Bool

    @property
    def share(self) -> float:
        """Share of the formations that arrived, 0..1 (1.0 with no formation)."""
        return float(np.mean(self.formations)) if self.formations.size else 1.0


def formations_arrived(err: Array, group: NDArray[np.intp], tolerance: float) -> Bool:
    """(T+1, G) whether every robot of formation g is within ``tolerance`` at sample k.

    err (T+1, N) m; group (N,) formation of each robot (0..G-1); tolerance m. A NaN error
    counts as not within it; a formation without robots has arrived."""
    far = ~np.asarray(err <= tolerance)  # (T+1, N)
    g = int(group.max()) + 1 if group.size else 0
    order = np.argsort(group, kind="stable")
    counts = np.bincount(group, minlength=g)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.intp)
    any_far = np.zeros((far.shape[0], g), dtype=bool)
    some = counts > 0
    if far.shape[1]:
        any_far[:, some] = np.logical_or.reduceat(far[:, order], starts[some], axis=1)
    return ~any_far


def stalled(
    xy: Array,
    err: Array,
    t: Array,
    tolerance: float,
    window: float = STALL_WINDOW,
    motion: float = STALL_MOTION,
) -> Bool:
    """(N,) robots stalled at the end of the run (see the module docstring).

    xy (T+1, N, 2) m; err (T+1, N) m; t (T+1,) s; tolerance, motion m; window s. The
    window holds the samples with ``t >= t[-1] - window``; all False when the run is
    shorter than ``window``."""
    n = xy.shape[1]
    if t.shape[0] < 2 or t[-1] - t[0] < window - 1e-9:
        return np.zeros(n, dtype=bool)
    k0 = int(np.searchsorted(t, t[-1] - window - 1e-9))
    away = np.all(~(err[k0:] <= tolerance), axis=0)  # NaN: away
    reach = np.linalg.norm(xy[k0:] - xy[k0], axis=2).max(axis=0)
    return np.asarray(away & (reach < motion))


def arrival(result: SimResult, setup: Setup) -> Arrival:
    """Score how ``result`` (a run of ``setup``) ended, with ``setup.arrival_tolerance``."""
    t = np.asarray(result.t, dtype=np.float64)
    err = np.asarray(result.error, dtype=np.float64)
    n = err.shape[1]
    tol = float(setup.arrival_tolerance)
    group = np.asarray(setup.group, dtype=np.intp).reshape(-1)
    if group.shape != (n,):
        group = np.zeros(n, dtype=np.intp)
    if t.size == 0:
        none = np.zeros(int(group.max()) + 1 if n else 0, dtype=bool)
        return Arrival(np.full(n, np.nan), False, None, np.zeros(n, dtype=bool), none)
    ok = formations_arrived(err[-1:], group, tol)[0]  # (G,) at the last sample
    every = np.all(err <= tol, axis=1)  # (T+1,)
    arrived = bool(every[-1])
    arrival_s: float | None = None
    if arrived:
        late = np.flatnonzero(~every)
        arrival_s = float(t[late[-1] + 1]) if late.size else float(t[0])
    final = np.where(np.isfinite(result.xy[-1]).all(axis=1), err[-1], np.nan)
    return Arrival(
        final_error=final,
        arrived=arrived,
        arrival_s=arrival_s,
        stalled=stalled(np.asarray(result.xy), err, t, tol),
        formations=ok,
    )


def _robots(numbers: Sequence[int]) -> str:
    """``"robot 3"`` / ``"robots 1, 3"`` / ``"robots 1, 2, ..., 8, ... (40 in all)"``."""
    shown = ", ".join(str(k) for k in numbers[:_LISTED])
    if len(numbers) > _LISTED:
        shown += f", ... ({len(numbers)} in all)"
    return ("robot " if len(numbers) == 1 else "robots ") + shown


def verdict(
    arrived: bool,
    stalled_robots: Sequence[int],
    final_error_mm: Sequence[float | None],
    tolerance_mm: float,
    arrived_share: float | None = None,
) -> str:
    """The one-line verdict of a run: ``"arrived"`` or ``"did not arrive: ..."`` naming
    why: the stalled robots (indices from 0), the other robots that ended off their slots
    (``final_error_mm`` per robot, None for a lost one), the share of formations that
    arrived."""
    if arrived:
        return "arrived"
    why = []
    if stalled_robots:
        why.append(f"{_robots(list(stalled_robots))} stalled")
    held = set(stalled_robots)
    off = [
        k
        for k, e in enumerate(final_error_mm)
        if (e is None or not e <= tolerance_mm) and k not in held
    ]
    if off:
        slots = "its slot" if len(off) == 1 else "their slots"
        why.append(f"{_robots(off)} ended over {tolerance_mm:g} mm from {slots}")
    if arrived_share is not None:
        why.append(f"{100.0 * arrived_share:.1f} % of the formations arrived")
    return "did not arrive: " + ("; ".join(why) or "not every robot ended on its slot")
