"""The whole runtime in one process on a manual clock: every robot node, the controller
node and the recorder on a :class:`~formation_control.runtime.transport.LocalBus`,
ticked in the order the processes run in (robots at ``k dt``, the controller half a
period later). The same bytes cross the bus as over Zenoh; it runs as fast as the
machine allows, for tests and for checking the runtime against the simulator."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from formation_control.model import ControllerParams
from formation_control.runtime.clock import ManualClock
from formation_control.runtime.controller import ControllerNode
from formation_control.runtime.recorder import Recorder
from formation_control.runtime.robot import DEFAULT_SAFETY, RobotNode, RobotSafety
from formation_control.runtime.transport import LocalBus
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import SimResult


@dataclass
class LocalRun:
    result: SimResult
    robots: list[RobotNode]
    controller: ControllerNode
    recorder: Recorder


def run_local(
    setup: Setup,
    params: ControllerParams,
    seed: int,
    *,
    loss: float = 0.0,
    safety: RobotSafety = DEFAULT_SAFETY,
    start: float = 1_000_000.0,
    on_tick: Any = None,
) -> LocalRun:
    """Run ``setup`` for its duration; ``on_tick(k, robots, controller)`` (optional) runs
    before each tick (to inject faults)."""
    dt = params.dt
    steps = int(round(setup.duration / dt))
    clock = ManualClock(start)
    bus = LocalBus(clock)
    recorder = Recorder(setup, dt, start, steps + 1, bus)
    robots = [
        RobotNode(setup, i, dt, seed, bus, clock, start, safety=safety, loss=loss)
        for i in range(setup.n)
    ]
    controller = ControllerNode(setup, params, seed, bus, clock, start, steps, loss=loss)
    for k in range(steps + 1):
        if on_tick is not None:
            on_tick(k, robots, controller)
        clock.sleep_until(start + k * dt)
        for r in robots:
            if r is not None:
                r.tick(k)
        if k < steps:
            clock.sleep_until(start + (k + 0.5) * dt)
            controller.tick(k)
    return LocalRun(recorder.result(controller.diag), robots, controller, recorder)
