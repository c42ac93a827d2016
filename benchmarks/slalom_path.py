"""How far a trail strays from the path its leader drove, over trials of a trap scenario.

    python benchmarks/slalom_path.py [--scenario slalom_4] [--trials 0:10]

Prints, per trial, the scoring of :func:`~formation_control.scenario.trap_families.evaluate`
and the largest distance (m) of any robot, at any sample, from the leader's driven path
(the rounded polyline, extended straight back from its start), then the maximum.
"""

from __future__ import annotations

import argparse

import numpy as np

from formation_control.scenario.trap_families import evaluate, trial_setup
from formation_control.sim.batch import simulate_batch
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import SimResult

BACK = 5.0  # m of the straight extension behind the start
STEP = 0.005  # m between the points sampling the path


def driven_path(setup: Setup, g: int = 0) -> np.ndarray:
    """(P, 2) points every STEP along leader g's driven path, extension included."""
    leader = setup.leaders[g]
    start = leader.sample(0.0)
    h = float(start.heading[0])
    back = start.xy[0] - np.arange(BACK, 0.0, -STEP)[:, None] * [np.cos(h), np.sin(h)]
    t = np.linspace(0.0, leader.duration, int(leader.length / STEP) + 2)
    return np.vstack([back, leader.sample(t).xy])


def deviation(setup: Setup, result: SimResult) -> float:
    """The largest distance of any robot from the driven path over the run, m."""
    from scipy.spatial import cKDTree

    tree = cKDTree(driven_path(setup))
    d, _ = tree.query(result.xy.reshape(-1, 2))
    return float(d.max())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="slalom_4")
    ap.add_argument("--trials", default="0:10", help="first:stop")
    args = ap.parse_args()
    a, b = (int(x) for x in args.trials.split(":"))
    pairs = [trial_setup(args.scenario, k) for k in range(a, b)]
    setups = [s for s, _ in pairs]
    results = simulate_batch(setups, pairs[0][1], list(range(a, b)))
    worst = 0.0
    for k, s, r in zip(range(a, b), setups, results, strict=True):
        out = evaluate(s, r)
        dev = deviation(s, r)
        worst = max(worst, dev)
        print(
            f"trial {k}: success {out.success} collision {out.collision} "
            f"deadlock {out.deadlock} time {out.time_s} min clearance "
            f"{out.min_clearance_m:.3f} m, path deviation {dev:.3f} m"
        )
    print(f"max path deviation over trials {a}-{b - 1}: {worst:.3f} m")


if __name__ == "__main__":
    main()
