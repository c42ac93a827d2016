"""RVO2 (ORCA, C++) through pyrvo on the common workload.

Run with the peers' venv:
``/tmp/venv-peers/bin/python benchmarks/peers/run_pyrvo.py --n 1000,10000 --out pyrvo.csv``.

One ``RVOSimulator(dt, 2.1 m, 10 neighbours, 5 s, 5 s, 0.212 m, 0.5 m/s)``; each agent
is an ORCA disc (holonomic, no wheel model). One step is what a user of the binding
does each tick: set every agent's preferred velocity towards its goal (top speed,
slowing to arrive), ``do_step()``, read every position back. Two rows per size:
``pyrvo`` times that whole step, ``pyrvo do_step`` only the C++ ``doStep`` (k-d tree,
ORCA linear programs, integration), so the gap is the cost of the per-agent Python
calls. pyrvo's wheel is built without OpenMP (``ldd`` shows no libgomp), so both are
single-threaded. Both rows carry the run's safety figures (``crowd_safety.py``): the
positions the tick reads back, copied after every step outside the timed region.
"""

from __future__ import annotations

import os

# one thread everywhere, set before numpy or a simulator loads its thread pool
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import importlib.metadata
import time

import crowd_safety as cs
import numpy as np
import workload as wl


def main() -> None:
    args = wl.parse_args(__doc__)
    try:
        import pyrvo
    except ImportError as exc:
        print(f"pyrvo: not installed here ({exc}); skipped, no row written")
        wl.write_rows(args.out, [])
        return
    version = importlib.metadata.version("pyrvo")
    rows = []
    for n in args.sizes:
        w = wl.make_workload(n, args.seed)
        t0 = time.perf_counter()
        sim = pyrvo.RVOSimulator(
            w.dt,
            wl.NEIGHBOUR_DIST,
            wl.MAX_NEIGHBOURS,
            wl.TIME_HORIZON,
            wl.TIME_HORIZON,
            w.radius,
            w.max_speed,
        )
        for p in w.xy.tolist():
            sim.add_agent(p)
        xy = w.xy.copy()
        wl.report(f"pyrvo {version}: n={n} built in {time.perf_counter() - t0:.2f} s")
        core: list[float] = []
        run = wl.run_length(args)
        rec = cs.Recorder(n, run)

        def step(sim=sim, w=w, xy=xy, core=core, n=n) -> None:
            for i, v in enumerate(w.preferred_velocity(xy).tolist()):
                sim.set_agent_pref_velocity(i, v)
            t = time.perf_counter()
            sim.do_step()
            core.append(time.perf_counter() - t)
            for i in range(n):
                xy[i] = sim.get_agent_position(i).to_tuple()

        cpu: list[float] = []
        record = lambda rec=rec, xy=xy: rec(xy)  # noqa: E731
        times = wl.time_steps(step, args.steps, args.warmup, record, run, cpu)
        safety = cs.disc_safety(rec.positions, w.radius)
        safety.update(cs.progress(rec.positions, w.goals, wl.GOAL_TOLERANCE))
        moved = float(np.median(np.linalg.norm(xy - w.xy, axis=1)))
        overlaps = len(cs.close_pairs(xy, 2 * w.radius))
        wl.report(
            f"pyrvo: n={n} median distance moved {moved:.2f} m in {run} steps, "
            f"{overlaps} overlapping pairs at the last step; over the run {safety}"
        )
        timed = core[args.warmup : args.warmup + args.steps]
        rows.append(dict(wl.row("pyrvo", version, n, times, cpu), **safety))
        rows.append(dict(wl.row("pyrvo do_step", version, n, timed), **safety))
    wl.write_rows(args.out, rows)
    wl.print_rows(rows)


if __name__ == "__main__":
    main()
