"""A node as a process: open the bus, warm the compiled code, say ``ready``, wait for the
start time, tick until the scenario's end or a signal, then stop cleanly.

A robot started as a standby (``formation robot FILE --standby``) loads the scenario and
the compiled code, says ``standby``, and waits for the line ``robot <N> [X,Y,THETA]``
on its standard input: it then becomes robot N (from that pose) as if started with
``--id N``. ``formation launch`` keeps one ready to replace a robot it restarts, so that
the replacement skips the process start.

The start time is ``--start-at`` (Unix epoch seconds), or, under ``formation launch``,
the line ``start <epoch>`` the launcher writes on the process's standard input once
every process is ready; without either, the next whole second. SIGTERM and SIGINT end
the loop after the current tick; the controller then tells every robot to stop. On the
way out a node writes its statistics (and the controller its diagnostics) where asked.
"""

from __future__ import annotations

import json
import math
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from formation_control.model import ControllerParams
from formation_control.model.state import FleetState
from formation_control.runtime.clock import (
    Clock,
    DeferredClock,
    ManualClock,
    ScaledClock,
    WallClock,
    run_ticks,
)
from formation_control.runtime.robot import DEFAULT_SAFETY, RobotNode, RobotSafety
from formation_control.runtime.transport import LocalBus, TransportConfig, open_bus
from formation_control.sim.setup import Setup


@dataclass(frozen=True)
class Timing:
    """When a process starts and how fast its time runs (``rate`` 1: real time)."""

    start: float | None = None
    wait_start: bool = False
    rate: float = 1.0


def _stop_event() -> threading.Event:
    stop = threading.Event()

    def handler(signum: int, frame: Any) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGINT, handler)
    return stop


def _start_time(timing: Timing, stop: threading.Event) -> float | None:
    """The agreed start (None when stopped while waiting for it)."""
    print("ready", flush=True)
    if timing.start is not None:
        return timing.start
    if not timing.wait_start:
        return float(math.ceil(time.time()) + 1)
    line = sys.stdin.readline()
    if stop.is_set() or not line.startswith("start "):
        return None
    return float(line.split()[1])


def _clock(timing: Timing, start: float) -> Clock:
    return WallClock() if timing.rate == 1.0 else ScaledClock(start, timing.rate)


def _threads() -> int:
    """The process's threads, native ones (the transport's) included where the system
    tells."""
    try:
        return len(os.listdir("/proc/self/task"))
    except OSError:
        return threading.active_count()


class _CpuMeter:
    """The process's CPU time (every thread: the node's and the transport's) and wall
    time from its creation on; ``read`` gives both, and the CPU time per tick."""

    def __init__(self) -> None:
        self.cpu, self.wall = time.process_time(), time.time()

    def read(self, ticks: int) -> dict[str, Any]:
        cpu = time.process_time() - self.cpu
        return {
            "cpu_s": cpu,
            "wall_s": time.time() - self.wall,
            "cpu_ms_per_tick": 1e3 * cpu / max(ticks, 1),
            "threads": _threads(),
        }


def _realtime() -> bool:
    """Whether this process runs under a real-time scheduling policy."""
    try:
        return os.sched_getscheduler(0) in (os.SCHED_FIFO, os.SCHED_RR)
    except (AttributeError, OSError):
        return False


def _write_json(path: Path | None, data: dict[str, Any]) -> None:
    if path is not None:
        path.write_text(json.dumps(data))


def parse_pose(text: str) -> FleetState:
    """The 1-robot state at rest of ``X,Y,THETA`` (ValueError when it is not three
    finite numbers)."""
    try:
        x, y, th = (float(p) for p in text.split(","))
    except ValueError:
        raise ValueError(f"expected X,Y,THETA, got {text!r}") from None
    if not all(map(math.isfinite, (x, y, th))):
        raise ValueError(f"expected finite X,Y,THETA, got {text!r}")
    return FleetState(np.array([[x, y]]), np.array([th]), np.zeros(1), np.zeros(1))


def _await_assignment(setup: Setup, dt: float, seed: int) -> tuple[int, FleetState | None]:
    """A standby's wait: warm the compiled plant and the serialisers on a throwaway robot
    0, say ``standby``, and read ``robot <N> [X,Y,THETA]`` (ValueError otherwise)."""
    warm = ManualClock(0.0)
    RobotNode(setup, 0, dt, seed, LocalBus(warm), warm, 0.0).warm_up()
    print("standby", flush=True)
    words = sys.stdin.readline().split()
    if len(words) not in (2, 3) or words[0] != "robot" or not words[1].isdigit():
        raise ValueError(f"standby: expected 'robot <N> [X,Y,THETA]', got {' '.join(words)!r}")
    index = int(words[1])
    if index >= setup.n:
        raise ValueError(f"standby: robot {index}; the scenario has robots 0-{setup.n - 1}")
    return index, parse_pose(words[2]) if len(words) == 3 else None


def serve_robot(
    setup: Setup,
    params: ControllerParams,
    seed: int,
    index: int | None,
    cfg: TransportConfig,
    timing: Timing,
    *,
    safety: RobotSafety = DEFAULT_SAFETY,
    initial: FleetState | None = None,
    loss: float = 0.0,
    stats: Path | None = None,
) -> int:
    """Run robot ``index`` until the scenario's end; returns the exit status. ``index``
    None: a standby, told its robot (and pose) on its standard input."""
    stop = _stop_event()
    dt = params.dt
    if index is None:
        index, initial = _await_assignment(setup, dt, seed)
    steps = int(round(setup.duration / dt))
    clock = DeferredClock(WallClock())
    bus = open_bus(cfg, clock, f"robot_{index}")
    try:
        node = RobotNode(
            setup, index, dt, seed, bus, clock, 0.0, safety=safety, initial=initial, loss=loss
        )
        node.warm_up()
        start = _start_time(timing, stop)
        if start is None:
            return 0
        clock.source = _clock(timing, start)
        node.start = start
        first = max(0, math.ceil((clock.now() - start) / dt))
        cpu = _CpuMeter()
        missed = run_ticks(
            clock, start, dt, steps + 1, node.tick, catch_up=False, first=first, stop=stop
        )
        _write_json(
            stats,
            {
                **node.stats(),
                "missed_ticks": missed,
                "first_tick": first,
                **cpu.read(steps + 1 - first),
            },
        )
    finally:
        bus.close()
    return 0


def serve_controller(
    setup: Setup,
    params: ControllerParams,
    seed: int,
    cfg: TransportConfig,
    timing: Timing,
    *,
    state_timeout: float = 0.3,
    loss: float = 0.0,
    stats: Path | None = None,
    diagnostics: Path | None = None,
) -> int:
    """Run the fleet controller until the scenario's end; returns the exit status."""
    from formation_control.runtime.controller import ControllerNode  # not in a robot's process

    stop = _stop_event()
    dt = params.dt
    steps = int(round(setup.duration / dt))
    clock = DeferredClock(WallClock())
    bus = open_bus(cfg, clock, "formation_controller")
    try:
        node = ControllerNode(
            setup, params, seed, bus, clock, 0.0, steps, state_timeout=state_timeout, loss=loss
        )
        node.warm_up()
        start = _start_time(timing, stop)
        if start is None:
            return 0
        clock.source = _clock(timing, start)
        node.start = start
        first = max(0, math.ceil((clock.now() - start) / dt - 0.5))
        cpu = _CpuMeter()
        missed = run_ticks(
            clock, start, dt, steps, node.tick, phase=0.5, catch_up=False, first=first, stop=stop
        )
        if not stop.is_set():  # let the robots execute the last tick's commands first
            clock.sleep_until(start + (steps + 0.5) * dt)
        node.stop_all()
        time.sleep(0.05)  # let the stop commands leave before the session closes
        _write_json(
            stats,
            {
                **node.stats(),
                "missed_ticks": missed,
                "first_tick": first,
                "realtime": _realtime(),
                **cpu.read(steps - first),
            },
        )
        if diagnostics is not None:
            arrays: dict[str, Any] = {"steered": node.steered, **node.diag}
            np.savez(diagnostics, **arrays)
    finally:
        bus.close()
    return 0
