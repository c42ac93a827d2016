"""navground (C++ ORCA behaviour, kinematic simulation) on the common workload.

Run with the peers' venv:
``/tmp/venv-peers/bin/python benchmarks/peers/run_navground.py --n 1000,10000 --out ng.csv``.

Each robot is a ``navground.sim.Agent`` of radius 0.212 m with

* ``ORCABehavior``: ``optimal_speed`` 0.5 m/s, ``horizon`` 2.1 m,
  ``max_number_of_neighbors`` 10, ``time_horizon`` = ``static_time_horizon`` = 5 s;
* kinematics ``OmnidirectionalKinematics(0.5 m/s)`` (``--kinematics omni``, the
  default, holonomic like RVO2) or ``TwoWheelsDifferentialDriveKinematics`` with this
  project's 0.25 m wheel base and 0.6 m/s wheels (``--kinematics 2wdiff``; ORCA then
  plans for the effective centre ahead of the axle);
* ``BoundedStateEstimation(range=2.1 m)``: the neighbours it sees;
* ``WaypointsTask([goal], tolerance=0.05 m)``.

One step is ``World.update(dt)``: navground's sequential update (state estimation,
task, behaviour, actuation, collision bookkeeping for every agent, in C++ on the
calling thread; only ``Experiment.run(number_of_threads>1)`` and ``run_mp`` use
more threads, and neither is used here). Nothing is rendered. After every step,
outside the timed region, the agents' positions are copied for the safety figures
(``crowd_safety.py``) with the agent pairs of ``World.collisions``: navground's
collision check at the end of ``update`` pushes every overlapping pair apart (1 mm past
contact), so its positions show no overlap; the pairs it found count as overlapping.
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

WHEEL_BASE = 0.25
"""Distance between the wheels, m (``RobotParams().wheel_base``)."""
WHEEL_SPEED_MAX = 0.6
"""Top wheel speed, m/s (``RobotParams().wheel_speed_max``)."""


def build_world(w: wl.Workload, kinematics: str):
    """A navground world with one ORCA agent per robot of the workload."""
    from navground import core, sim
    from navground.core.behaviors import ORCABehavior
    from navground.core.kinematics import (
        OmnidirectionalKinematics,
        TwoWheelsDifferentialDriveKinematics,
    )
    from navground.sim.state_estimations import BoundedStateEstimation
    from navground.sim.tasks import WaypointsTask

    world = sim.World()
    for (x, y), theta, goal in zip(w.xy.tolist(), w.theta.tolist(), w.goals.tolist(), strict=True):
        if kinematics == "omni":
            kin = OmnidirectionalKinematics(max_speed=w.max_speed, max_angular_speed=10.0)
        else:
            kin = TwoWheelsDifferentialDriveKinematics(
                max_speed=WHEEL_SPEED_MAX, wheel_axis=WHEEL_BASE
            )
        behavior = ORCABehavior()
        behavior.optimal_speed = w.max_speed
        behavior.horizon = wl.NEIGHBOUR_DIST
        behavior.max_number_of_neighbors = wl.MAX_NEIGHBOURS
        behavior.time_horizon = wl.TIME_HORIZON
        behavior.static_time_horizon = wl.TIME_HORIZON
        agent = sim.Agent(
            radius=w.radius,
            behavior=behavior,
            kinematics=kin,
            task=WaypointsTask(waypoints=[goal], loop=False, tolerance=wl.GOAL_TOLERANCE),
            state_estimations=[BoundedStateEstimation(range=wl.NEIGHBOUR_DIST)],
        )
        agent.pose = core.Pose2((x, y), theta)
        world.add_agent(agent)
    return world


def main() -> None:
    args = wl.parse_args(
        __doc__,
        extra=[("--kinematics", {"choices": ("omni", "2wdiff"), "default": "omni"})],
    )
    try:
        import navground.sim  # noqa: F401
    except ImportError as exc:
        print(f"navground: not installed here ({exc}); skipped, no row written")
        wl.write_rows(args.out, [])
        return
    version = importlib.metadata.version("navground")
    name = "navground ORCA" if args.kinematics == "omni" else "navground ORCA 2WDiff"
    rows = []
    for n in args.sizes:
        w = wl.make_workload(n, args.seed)
        t0 = time.perf_counter()
        world = build_world(w, args.kinematics)
        wl.report(f"navground {version}: n={n} built in {time.perf_counter() - t0:.2f} s")
        step = lambda world=world, dt=w.dt: world.update(dt)  # noqa: E731
        agents = world.agents
        index = {a._uid: i for i, a in enumerate(agents)}
        run = wl.run_length(args)
        rec = cs.Recorder(n, run)

        def record(world=world, agents=agents, index=index, rec=rec) -> None:
            rec(np.array([a.position for a in agents], dtype=float))
            hit = [(index[a._uid], index[b._uid]) for a, b in world.collisions]
            rec.add_pairs(np.array(hit, dtype=np.intp))

        cpu: list[float] = []
        times = wl.time_steps(step, args.steps, args.warmup, record, run, cpu)
        safety = cs.disc_safety(rec.positions, w.radius, rec.reported)
        safety.update(cs.progress(rec.positions, w.goals, wl.GOAL_TOLERANCE))
        moved = float(np.median(np.linalg.norm(rec.positions[-1] - w.xy, axis=1)))
        wl.report(
            f"navground: n={n} median distance moved {moved:.2f} m in {run} steps, "
            f"{len(world.collisions)} colliding pairs at the last step; over the run {safety}"
        )
        rows.append(dict(wl.row(name, version, n, times, cpu), **safety))
    wl.write_rows(args.out, rows)
    wl.print_rows(rows)


if __name__ == "__main__":
    main()
