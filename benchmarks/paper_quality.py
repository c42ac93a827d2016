"""Quality of the paper's two experiments over many seeds, on the default controller.

    python benchmarks/paper_quality.py [--entity 60] [--simulation 10]

For each seed: collision steps (robot-robot, robot-obstacle), minimum clearances, the
worst steady tracking error over the robots and the recovery time, as summary.json
reports them (:func:`formation_control.sim.metrics.summarize`); then the worst of each
over the seeds and the wall time per run (outputs excluded).
"""

from __future__ import annotations

import argparse
import time

from formation_control.model import DEFAULT
from formation_control.scenario import experiments
from formation_control.sim import metrics
from formation_control.sim.simulator import simulate


def run(name: str, seeds: int) -> None:
    setup = getattr(experiments, name)()
    simulate(setup, DEFAULT, 0)  # compile and warm up
    worst = {"collisions": 0, "steady_mm": 0.0, "recovery_s": 0.0, "clear_rr": 9.0, "clear_ro": 9.0}
    walls = []
    for seed in range(seeds):
        t = time.perf_counter()
        result = simulate(setup, DEFAULT, seed)
        walls.append(time.perf_counter() - t)
        s = metrics.summarize(result, setup, setup.name, "default", seed)
        worst["collisions"] += sum(s["collision_steps"].values())
        steady = max(e["steady_mean"] for e in s["tracking_error_mm"].values())
        worst["steady_mm"] = max(worst["steady_mm"], steady)
        worst["recovery_s"] = max(worst["recovery_s"], s["recovery_s"] or 0.0)
        worst["clear_rr"] = min(worst["clear_rr"], s["min_clearance_m"]["robot_robot"])
        worst["clear_ro"] = min(worst["clear_ro"], s["min_clearance_m"]["robot_obstacle"])
    walls.sort()
    print(
        f"| {name} | seeds 0-{seeds - 1} | {worst['collisions']} | {worst['clear_rr']:.4f} | "
        f"{worst['clear_ro']:.4f} | {worst['steady_mm']:.1f} | {worst['recovery_s']:.2f} | "
        f"{walls[len(walls) // 2]:.3f} s for {setup.duration:.0f} s |"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--entity", type=int, default=60, help="entity seeds (0..N-1)")
    ap.add_argument("--simulation", type=int, default=10, help="simulation seeds")
    args = ap.parse_args()
    from formation_control.bench.machine import describe_machine

    print("# The paper's experiments over seeds, default controller\n")
    print(
        f"`make bench-paper` (`python benchmarks/paper_quality.py --entity {args.entity} "
        f"--simulation {args.simulation}`); {describe_machine()}.\n"
    )
    print(
        "| experiment | seeds | collision steps | min clearance robot-robot m | "
        "robot-obstacle m | worst steady error mm | worst recovery s | median wall |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---|")
    run("entity", args.entity)
    run("simulation", args.simulation)


if __name__ == "__main__":
    main()
