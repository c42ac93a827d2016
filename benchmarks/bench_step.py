"""Cost of one controller + plant step as the fleet grows (not a unit test).

Run: ``.venv/bin/python benchmarks/bench_step.py [--n 3,30,300,3000] [--steps 50]``.
Prints median milliseconds per step and robot-steps per second for the default
and paper controllers on a grid of triangles (3 robots each) at the paper's
0.40 m spacing with a few obstacles. The scale issue will replace this with
``formation bench scale``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from formation_control import formation, geometry
from formation_control.control.fleet import FleetController
from formation_control.model import RobotParams, preset
from formation_control.model.state import FleetState, SlotTargets
from formation_control.sim.noise import IDEAL
from formation_control.sim.plant import DiffDrivePlant


def fleet(n: int) -> tuple[FleetState, SlotTargets, np.ndarray, np.ndarray]:
    groups = max(1, n // 3)
    side = int(np.ceil(np.sqrt(groups)))
    gx, gy = np.meshgrid(np.arange(side), np.arange(side))
    centres = np.stack([gx.ravel(), gy.ravel()], axis=1)[:groups] * 1.2
    tri = formation.triangle(0.40)
    xy = (centres[:, None, :] + tri[None]).reshape(-1, 2)[:n]
    offsets = np.tile(tri, (groups, 1))[:n]
    group = np.repeat(np.arange(groups), 3)[:n].astype(np.intp)
    m = xy.shape[0]
    state = FleetState.at_rest(xy, np.zeros(m))
    vel = np.tile([0.1, 0.0], (m, 1))
    slots = SlotTargets(xy + [0.02, 0.0], vel, np.zeros((m, 2)), np.zeros(m), np.zeros(m))
    return state, slots, offsets, group


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", default="3,30,300,3000")
    ap.add_argument("--steps", type=int, default=30)
    args = ap.parse_args()
    robot = RobotParams()
    obstacles = geometry.concat(
        geometry.circle([0.6, -0.8], 0.2), geometry.rectangle([-0.8, 0.6], 0.3, 0.4)
    )
    print(f"{'n':>7} {'controller':>10} {'ms/step':>9} {'robot-steps/s':>14}")
    for n in (int(x) for x in args.n.split(",")):
        for name in ("default", "paper"):
            state, slots, offsets, group = fleet(n)
            ctrl = FleetController(preset(name), robot, offsets, group)
            plant = DiffDrivePlant(robot, IDEAL)
            mem = ctrl.initial_memory(state)
            rng = np.random.default_rng(0)
            left = right = np.zeros(state.n)
            times = []
            for _ in range(args.steps):
                t0 = time.perf_counter()
                cmd, mem, _ = ctrl.step(state, slots, obstacles, mem, rng)
                state, left, right = plant.step(state, cmd.left, cmd.right, left, right, 0.05, rng)
                times.append(time.perf_counter() - t0)
            ms = 1000 * float(np.median(times))
            print(f"{state.n:>7} {name:>10} {ms:>9.2f} {state.n / (ms / 1000):>14.0f}")


if __name__ == "__main__":
    main()
