"""Clocks of the runtime's nodes: injected, so one loop runs on the wall clock for real,
faster than real time for quick end-to-end checks, or by hand in tests.

Times are seconds on the Unix epoch (what ROS stamps carry). A node ticks at
``start + (k + phase) * dt`` for k = 0, 1, ...; :func:`run_ticks` is that loop.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Protocol


class Clock(Protocol):
    def now(self) -> float: ...

    def sleep_until(self, t: float) -> None: ...


class WallClock:
    """Real time."""

    def now(self) -> float:
        return time.time()

    def sleep_until(self, t: float) -> None:
        while (left := t - time.time()) > 0:
            time.sleep(min(left, 0.5))


class ScaledClock:
    """Time running ``rate`` times faster than the wall clock from ``origin`` on (every
    process of one run shares origin and rate, so they agree on the time)."""

    def __init__(self, origin: float, rate: float) -> None:
        if rate <= 0:
            raise ValueError(f"clock rate {rate}; expected > 0")
        self.origin, self.rate = origin, rate

    def now(self) -> float:
        return self.origin + (time.time() - self.origin) * self.rate

    def sleep_until(self, t: float) -> None:
        while (left := t - self.now()) > 0:
            time.sleep(min(left / self.rate, 0.5))


class DeferredClock:
    """A clock whose source is chosen later: a process reads the wall clock until the
    start is agreed, then the run's clock (scaled or not) from that start."""

    def __init__(self, source: Clock) -> None:
        self.source = source

    def now(self) -> float:
        return self.source.now()

    def sleep_until(self, t: float) -> None:
        self.source.sleep_until(t)


class ManualClock:
    """Time that moves only when told to (``sleep_until`` jumps there)."""

    def __init__(self, t: float = 0.0) -> None:
        self.t = t

    def now(self) -> float:
        return self.t

    def sleep_until(self, t: float) -> None:
        self.t = max(self.t, t)


def run_ticks(
    clock: Clock,
    start: float,
    dt: float,
    ticks: int,
    tick: Callable[[int], None],
    *,
    phase: float = 0.0,
    catch_up: bool = True,
    first: int = 0,
    stop: threading.Event | None = None,
) -> int:
    """Call ``tick(k)`` at ``start + (k + phase) dt`` for k = first .. ticks - 1; stops early
    when ``stop`` is set. A tick more than a period late counts as missed; with
    ``catch_up`` it still runs (a plant integrates every period), without it the loop
    jumps to the current tick (a controller acts on the present). Returns the number of
    ticks missed."""
    missed = 0
    k = first
    while k < ticks:
        if stop is not None and stop.is_set():
            break
        due = start + (k + phase) * dt
        clock.sleep_until(due)
        late = clock.now() - due
        if late > dt:
            skip = 0 if catch_up else int(late / dt + 1e-9)
            missed += max(skip, 1)
            k += skip
            if k >= ticks:
                break
        tick(k)
        k += 1
    return missed
