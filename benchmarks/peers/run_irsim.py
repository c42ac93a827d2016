"""IR-SIM on the common workload (headless: no figure, no rendering).

Run with the peers' venv:
``/tmp/venv-peers/bin/python benchmarks/peers/run_irsim.py --n 1000,10000 --out irsim.csv``.

IR-SIM builds its scene from a YAML file, so this writes one to a temporary folder:
one robot group of N ``diff`` robots (circle of radius 0.212 m, ``vel_max`` =
[0.5 m/s, 4.8 rad/s], the turn rate of this project's robot with 0.6 m/s wheels on a
0.25 m base), ``distribution: manual`` with the workload's start poses and goals,
``goal_threshold`` 0.05 m, world ``step_time`` 0.05 s and the default
``collision_mode: stop``. ``irsim.make(..., display=False, headless=True)`` builds no
figure; ``env.render()`` is never called.

``--behavior`` picks what drives the robots:

* ``orca`` (default): IR-SIM's group behaviour ``orca``, which feeds every member to
  one pyrvo ``RVOSimulator`` each step (``neighborDist`` 2.1 m, ``maxNeighbors`` 10,
  ``timeHorizon`` = ``timeHorizonObst`` = 5 s) and maps the ORCA velocity to
  (v, omega). ``--safe-radius`` (default 0.05 m; IR-SIM's own default is 0.1 m) is
  added to the ORCA radius only: with 0, ORCA's float32 discs touch and IR-SIM's
  ``collision_mode: stop`` halts about half the robots within 55 steps (558 of 1000
  here), which makes the step cheaper than a running fleet's. Steps cost the same
  within 5 % either way at n = 1000;
* ``dash``: straight to the goal, no avoidance: the cost of IR-SIM's own step
  (per-object Python step, shapely geometry, STR-tree collision check);
* ``rvo``: IR-SIM's per-robot Python RVO, which looks at every other object
  (quadratic in N: use it only for small N).

IR-SIM logs every collision as a warning; the runner sets ``log_level="ERROR"`` so
that printing them is not part of the timed step.

One step is ``env.step()``. After every step, outside the timed region, the robots'
positions are copied for the safety figures (``crowd_safety.py``).
"""

from __future__ import annotations

import os

# one thread everywhere, set before numpy or a simulator loads its thread pool
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import contextlib
import importlib.metadata
import json
import sys
import tempfile
import time
from pathlib import Path

import crowd_safety as cs
import numpy as np
import workload as wl

OMEGA_MAX = 4.8
"""Turn-rate limit, rad/s: 2 * 0.6 m/s / 0.25 m, ``RobotParams().omega_max``."""
MARGIN = 2.0
"""Free border around starts and goals, m."""


def world_config(w: wl.Workload, behavior: str, safe_radius: float = 0.05) -> dict:
    """The IR-SIM scene (the YAML file's content) for the workload."""
    pts = np.concatenate([w.xy, w.goals])
    low = pts.min(axis=0) - MARGIN
    size = pts.max(axis=0) + MARGIN - low
    robot: dict = {
        "number": w.n,
        "distribution": {"name": "manual"},
        "kinematics": {"name": "diff"},
        "shape": {"name": "circle", "radius": w.radius},
        "state": np.column_stack([w.xy, w.theta]).tolist(),
        "goal": np.column_stack([w.goals, w.theta]).tolist(),
        "vel_max": [w.max_speed, OMEGA_MAX],
        "vel_min": [-w.max_speed, -OMEGA_MAX],
        "goal_threshold": wl.GOAL_TOLERANCE,
        "plot": {"show_goal": False, "show_trajectory": False},
    }
    if behavior == "orca":
        robot["group_behavior"] = {
            "name": "orca",
            "neighborDist": wl.NEIGHBOUR_DIST,
            "maxNeighbors": wl.MAX_NEIGHBOURS,
            "timeHorizon": wl.TIME_HORIZON,
            "timeHorizonObst": wl.TIME_HORIZON,
            "safe_radius": safe_radius,
            "maxSpeed": w.max_speed,
        }
    elif behavior == "dash":
        robot["behavior"] = {"name": "dash"}
    else:
        robot["behavior"] = {
            "name": "rvo",
            "vxmax": w.max_speed,
            "vymax": w.max_speed,
            "neighbor_threshold": wl.NEIGHBOUR_DIST,
        }
    return {
        "world": {
            "width": float(size[0]),
            "height": float(size[1]),
            "offset": low.tolist(),
            "step_time": w.dt,
            "sample_time": w.dt,
        },
        "robot": [robot],
    }


def main() -> None:
    args = wl.parse_args(
        __doc__,
        extra=[
            ("--behavior", {"choices": ("orca", "dash", "rvo"), "default": "orca"}),
            ("--safe-radius", {"type": float, "default": 0.05, "help": "ORCA margin, m"}),
        ],
    )
    try:
        # IR-SIM prints its matplotlib backend attempts at import: keep stdout for the table
        with contextlib.redirect_stdout(sys.stderr):
            import irsim
    except ImportError as exc:
        print(f"ir-sim: not installed here ({exc}); skipped, no row written")
        wl.write_rows(args.out, [])
        return
    if args.behavior == "orca":
        try:
            import pyrvo  # noqa: F401
        except ImportError as exc:
            print(f"ir-sim: its orca behaviour needs pyrvo ({exc}); skipped, no row written")
            wl.write_rows(args.out, [])
            return
    version = importlib.metadata.version("ir-sim")
    rows = []
    with tempfile.TemporaryDirectory(prefix="irsim-peers-") as tmp:
        for n in args.sizes:
            w = wl.make_workload(n, args.seed)
            path = Path(tmp) / f"world_{n}.yaml"
            # JSON is YAML: the file loads with IR-SIM's own yaml.safe_load
            path.write_text(json.dumps(world_config(w, args.behavior, args.safe_radius)))
            t0 = time.perf_counter()
            env = irsim.make(str(path), display=False, headless=True, log_level="ERROR")
            wl.report(f"ir-sim {version}: n={n} built in {time.perf_counter() - t0:.2f} s")
            robots = list(env.robot_list)
            run = wl.run_length(args)
            rec = cs.Recorder(n, run)

            def record(robots=robots, rec=rec) -> None:
                rec(np.array([r.state[:2, 0] for r in robots], dtype=float))

            cpu: list[float] = []
            times = wl.time_steps(env.step, args.steps, args.warmup, record, run, cpu)
            safety = cs.disc_safety(rec.positions, w.radius)
            safety.update(cs.progress(rec.positions, w.goals, wl.GOAL_TOLERANCE))
            moved = float(np.median(np.linalg.norm(rec.positions[-1] - w.xy, axis=1)))
            stopped = sum(bool(r.collision_flag) for r in robots)
            wl.report(
                f"ir-sim: n={n} median distance moved {moved:.2f} m in {run} steps, "
                f"{stopped} robots stopped by a collision; over the run {safety}"
            )
            rows.append(dict(wl.row(f"IR-SIM {args.behavior}", version, n, times, cpu), **safety))
            env.end(0)
    wl.write_rows(args.out, rows)
    wl.print_rows(rows)


if __name__ == "__main__":
    main()
