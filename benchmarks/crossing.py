"""The built-in ``crossing`` scene (formation_control.scenario.crossing), timed.

    python benchmarks/crossing.py [--scenario crossing] [--out DIR] [--picture PNG]

Simulates the scenario with its own controller and seed, one tick at a time, and prints
one Markdown table row: robots, formations, steps, wall time per step (the simulation
loop only: sensing, controller, plant, recording), collision steps, minimum clearances,
``arrived_share`` and the time summary.json took; then writes the run's outputs
(summary.json, errors.png, trajectory.png) into DIR (default: a temporary directory),
with the machine's description above the table; ``--picture`` also saves trajectory.png
1,400 pixels wide in 128 colours (the copy in the docs).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from formation_control.bench.machine import describe_machine
from formation_control.outputs.run_files import write_outputs
from formation_control.scenario import load_builtin
from formation_control.sim import metrics
from formation_control.sim.simulator import Simulation


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="crossing")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--picture", type=Path, default=None)
    args = ap.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="crossing-"))
    _, setup, params, seed = load_builtin(args.scenario)
    sim = Simulation(setup, params)
    sim.reset(seed)
    sim.step()  # the first tick compiles what the cache lacks: not timed
    start = time.perf_counter()
    while not sim.done:
        sim.step()
    wall = time.perf_counter() - start
    steps = sim.steps - 1
    result = sim.result()
    t0 = time.perf_counter()
    summary = metrics.summarize(result, setup, setup.name, "default", seed)
    t_summary = time.perf_counter() - t0
    groups = int(np.max(setup.group)) + 1
    print(describe_machine())
    print()
    print(
        "| scenario | robots | formations | steps | ms / step | robot-steps / s | collision "
        "steps (rr, ro) | min clearance rr / ro (m) | arrived_share | summary (s) |"
    )
    print("|---|---:|---:|---:|---:|---:|---|---|---:|---:|")
    coll = summary["collision_steps"]
    clear = summary["min_clearance_m"]
    print(
        f"| {setup.name} | {setup.n} | {groups} | {steps} | {1000 * wall / steps:.1f} | "
        f"{setup.n * steps / wall:,.0f} | {coll['robot_robot']}, {coll['robot_obstacle']} | "
        f"{clear['robot_robot']} / {clear['robot_obstacle']} | {summary.get('arrived_share')} "
        f"| {t_summary:.1f} |"
    )
    print()
    print(f"verdict: {summary['verdict']}")
    t0 = time.perf_counter()
    write_outputs(out, setup, result, summary, [], tables=False, arrays=False)
    print(f"outputs in {out} ({time.perf_counter() - t0:.0f} s to draw)")
    if args.picture is not None:
        from PIL import Image  # matplotlib's own dependency

        with Image.open(out / "trajectory.png") as im:
            im.thumbnail((1400, 1400))
            im.convert("P", palette=Image.Palette.ADAPTIVE, colors=128).save(
                args.picture, optimize=True
            )


if __name__ == "__main__":
    main()
