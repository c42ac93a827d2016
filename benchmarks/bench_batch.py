"""Throughput of the lockstep loop of many scenes, and the time of one run (not a test).

Run: ``make bench-batch``, or ``.venv/bin/python benchmarks/bench_batch.py [--trials 1000]
[--scenario entity] [--single entity,simulation] [--profile]``.

Prints, after a warm-up call (compilation excluded):

* for every scenario of ``--single``: the best of three ``fc.run(name, seed=0)`` wall
  times (simulation and scoring; no files written);
* one :func:`formation_control.sim.batch.simulate_batch` call of ``--trials`` seeds of
  ``--scenario``: wall time and robot-steps per second (robots x ticks x trials / s),
  then the time to score the runs (``metrics.summarize``);
* with ``--profile``: the compiled time per scene-tick of the controller alone
  (``control.tick.control_tick`` called in a compiled loop), which bounds the batch.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import formation_control as fc
from formation_control.api import load
from formation_control.bench.machine import describe_machine
from formation_control.sim import metrics
from formation_control.sim.batch import simulate_batch


def best_run(name: str, repeats: int = 3) -> tuple[float, float]:
    """Best wall and CPU (process) times of ``fc.run(name, seed=0)`` over ``repeats``
    calls, s (the CPU time is the one to read on a shared machine)."""
    fc.run(name, seed=0, duration=1.0)  # compile / load the caches
    walls, cpus = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fc.run(name, seed=0)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return min(walls), min(cpus)


def batch(name: str, trials: int) -> None:
    _, setup, params, _ = load(name)
    simulate_batch([setup] * 2, params, [0, 1])  # warm-up
    seeds = list(range(trials))
    t0, c0 = time.perf_counter(), time.process_time()
    runs = simulate_batch([setup] * trials, params, seeds)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    ticks = runs[0].t.shape[0] - 1
    steps = setup.n * ticks * trials
    print(
        f"simulate_batch {name}: {trials} trials x {setup.n} robots x {ticks} ticks: wall "
        f"{wall:.2f} s = {steps / wall / 1e6:.3f} M robot-steps/s; CPU {cpu:.2f} s = "
        f"{steps / cpu / 1e6:.3f} M robot-steps/s ({cpu / ticks / trials * 1e6:.1f} us CPU "
        "a scene-tick)"
    )
    t0 = time.perf_counter()
    for seed, run in zip(seeds, runs, strict=True):
        metrics.summarize(run, setup, setup.name, "default", seed)
    print(f"  scoring the {trials} runs: {time.perf_counter() - t0:.2f} s")


def profile_tick(name: str, repeats: int = 2000) -> None:
    """Compiled time of one controller tick of one scene (no dispatch), us."""
    from numba import njit

    from formation_control.control import tick
    from formation_control.control.memory import packed

    sim = fc.Simulation(name)
    sim.reset(0)
    for _ in range(100):
        sim.step()
    c, st, mem = sim.controller, sim.measured, sim.memory
    sl, ob = sim.setup.slots(sim.t), sim._seen
    n = st.n
    road = c.road_tables(ob)
    args = (
        c._settings, st.xy, st.theta, st.v, st.omega, sl.xy, sl.vel, sl.acc, sl.heading,
        np.ascontiguousarray(ob.vertices), ob.radius, ob.centroid, *road, c.offsets,
        c._group, c.keeps_mask, *packed(mem), mem.history, mem.filled, mem.head, True,
        np.random.default_rng(0), np.zeros((2, 0), np.intp), np.zeros((0, 2)),  # no pair list
        np.empty((8, n)), np.empty((9, n, 2)), np.empty((2, n), np.int8),
        np.empty((4, n), np.bool_), np.empty(n, np.intp),
    )  # fmt: skip

    @njit
    def loop(k: int, a: tuple) -> None:  # type: ignore[type-arg]
        for _ in range(k):
            tick.control_tick(*a)

    loop(1, args)
    t0 = time.perf_counter()
    loop(repeats, args)
    per = (time.perf_counter() - t0) / repeats * 1e6
    print(f"control_tick {name} ({n} robots), compiled, no dispatch: {per:.1f} us a scene-tick")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=1000)
    ap.add_argument("--scenario", default="entity")
    ap.add_argument("--single", default="entity,simulation")
    ap.add_argument("--profile", action="store_true")
    a = ap.parse_args()
    print(describe_machine())
    for name in filter(None, a.single.split(",")):
        wall, cpu = best_run(name)
        print(f"fc.run({name!r}, seed=0): wall {wall:.3f} s, CPU {cpu:.3f} s (best of 3)")
    if a.trials > 0:
        batch(a.scenario, a.trials)
    if a.profile:
        profile_tick(a.scenario)


if __name__ == "__main__":
    main()
