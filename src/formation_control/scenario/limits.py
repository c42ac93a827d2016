"""Resource limits of a scenario: what a run may allocate, checked at validation.

A scenario that passes ``formation validate`` runs without exhausting the machine: the
simple bounds are declared on the fields themselves (``robots.count <= MAX_ROBOTS``,
coordinates within ``MAX_COORD``, ``noise.latency_ticks``, the sonar count, the
controller's ``dt``, ...: ``formation schema`` shows them); the products that only the
whole scenario knows are checked here, each refusal naming the key to change and the
limit:

==========================  ==============================================================
limit                       what it bounds
==========================  ==============================================================
:data:`MAX_TICKS`           control ticks, duration / dt (the loop and every record)
:data:`MAX_RECORD_BYTES`    the recorded arrays: robots x samples x bytes per sample
:data:`MAX_OBSTACLE_SAMPLES` the summary's robot-obstacle clearances: robots x obstacles x
                            samples
:data:`MAX_WINDOW_CELLS`    the deadlock window's history: robots x window / dt
:data:`MAX_SONAR_TESTS`     a tick's sonar tracing: robots x sonars x rays x obstacles
:data:`MAX_FIELD_CELLS`     the detour field's work: cells measured, summed over obstacles
:data:`MAX_ROADMAP_NODES`   detour path nodes
:data:`MAX_ROADMAP_SAMPLES` the detour roadmap's segment tests: node pairs x samples
:data:`MAX_ASSIGNED`        robots of one formation with ``assignment: nearest``
==========================  ==============================================================
"""

from __future__ import annotations

import numpy as np

from formation_control import geometry
from formation_control.model import ControllerParams, RobotParams
from formation_control.scenario.errors import Path_, Problem
from formation_control.sim.sensors import RAYS_PER_CONE, SensorSuite

MAX_ROBOTS = 10_000
MAX_OBSTACLES = 1_000
MAX_COORD = 1.0e5  # m, largest |x| or |y| of any point, and largest obstacle size
MAX_SPEED = 10.0  # m/s, fastest leader
MAX_ACCEL = 100.0  # m/s^2, largest leader acceleration
MAX_TIME = 1.0e7  # s, latest time a scenario names (a leader's start, a duration)
MAX_TICKS = 1_000_000
MAX_RECORD_BYTES = 2 << 30
MAX_OBSTACLE_SAMPLES = 100_000_000
MAX_WINDOW_CELLS = 10_000_000
MAX_SONAR_TESTS = 4_000_000
MAX_FIELD_CELLS = 4_000_000
MAX_ROADMAP_NODES = 2_000
MAX_ROADMAP_SAMPLES = 50_000_000
MAX_ASSIGNED = 2_000
MAX_TRIES = 10_000  # attempts per robot of a random start

RECORDED_FLOATS = 24
"""float64 values recorded per robot per sample: xy, theta, v, omega, left, right,
slot_xy, six forces (x, y), measured_xy and measured_theta; plus one per sonar."""
RECORDED_FLAGS = 4
"""bool flags recorded per robot per sample (deadlocked, new_deadlocks, feedback_active,
governed)."""


def _gib(n: float) -> str:
    return f"{n / (1 << 30):.3g} GiB"


def ticks(duration: float, dt: float) -> float:
    """duration / dt as a float (inf when it overflows)."""
    with np.errstate(over="ignore"):
        return float(np.float64(duration) / np.float64(dt))


def assignment(count: int) -> str | None:
    """Message when a formation of ``count`` robots is too large for ``nearest``."""
    if count <= MAX_ASSIGNED:
        return None
    return (
        f"expected assignment nearest for at most {MAX_ASSIGNED:,} robots (a cost matrix of "
        f"robots squared), got {count:,}; use assignment: fixed"
    )


def check_run(
    *,
    n: int,
    duration: float,
    duration_given: bool,
    params: ControllerParams,
    robot: RobotParams,
    obstacles: geometry.Shapes,
    sensors: SensorSuite,
) -> list[Problem]:
    """Every limit of the module table a run of ``n`` robots for ``duration`` s would
    pass, as problems (empty: within every limit). ``duration_given``: the file sets
    ``duration`` (else it is the leaders' time plus 10 s)."""
    out: list[Problem] = []

    def bad(path: Path_, message: str) -> None:
        out.append(Problem(path, message))

    q = ticks(duration, params.dt)
    if not q <= MAX_TICKS:
        where = "" if duration_given else ", the leaders' time plus 10 s"
        bad(
            ("duration",),
            f"expected at most {MAX_TICKS:,} control periods (duration / dt), got {q:.3g} "
            f"({duration:.3g} s{where}, at dt {params.dt:g} s)",
        )
        return out  # the products below would only repeat it
    samples = round(q) + 1
    k = len(obstacles)
    sonars = sensors.sonar.count if sensors.sonar is not None else 0
    per_sample = 8 * (RECORDED_FLOATS + sonars) + RECORDED_FLAGS
    record = float(samples) * n * per_sample
    if record > MAX_RECORD_BYTES:
        bad(
            ("robots",),
            f"expected a run recording at most {_gib(MAX_RECORD_BYTES)}, got {_gib(record)} "
            f"({n:,} robots x {samples:,} samples x {per_sample} bytes; fewer robots or a "
            "shorter duration)",
        )
    near = float(samples) * n * k
    if near > MAX_OBSTACLE_SAMPLES:
        bad(
            ("obstacles",),
            f"expected at most {MAX_OBSTACLE_SAMPLES:,} robot-obstacle samples for the "
            f"summary's clearances, got {near:.3g} ({n:,} robots x {k:,} obstacles x "
            f"{samples:,} samples)",
        )
    window = params.window_steps * n
    if window > MAX_WINDOW_CELLS:
        bad(
            ("controller", "conflict", "window"),
            f"expected a deadlock window of at most {MAX_WINDOW_CELLS:,} robot-ticks "
            f"(window / dt x robots), got {window:,} ({params.window_steps:,} ticks x "
            f"{n:,} robots)",
        )
    tests = n * sonars * RAYS_PER_CONE * max(k, 1)
    if tests > MAX_SONAR_TESTS:
        bad(
            ("sensors", "count"),
            f"expected at most {MAX_SONAR_TESTS:,} sonar ray tests a tick (robots x sonars x "
            f"{RAYS_PER_CONE} rays x obstacles), got {tests:,}",
        )
    if params.detours.enabled and k and sensors.kind == "ground_truth":
        out += _roadmap(params, robot, obstacles)
    return out


def _roadmap(
    params: ControllerParams, robot: RobotParams, obstacles: geometry.Shapes
) -> list[Problem]:
    """The detour roadmap's grid, field, nodes and segment tests within their limits."""
    from formation_control.rules import roadmap  # its compiled kernels, only when detours run
    from formation_control.rules.detours import sample_count

    lo, hi = roadmap.grid_box(obstacles)
    clearance = robot.half_diagonal + params.detour_clearance
    win = roadmap.windows(obstacles, lo, hi, clearance + roadmap.FIELD_REACH)
    measured = int(np.sum((win[:, 1] - win[:, 0]) * (win[:, 3] - win[:, 2])))
    if measured > MAX_FIELD_CELLS:
        return [
            Problem(
                ("obstacles",),
                f"expected at most {MAX_FIELD_CELLS:,} detour-field cells measured (each "
                f"obstacle's box and {clearance + roadmap.FIELD_REACH:.2f} m round it, in "
                f"{roadmap.CELL:g} m cells), got {measured:,} (smaller obstacles, or set "
                "controller.detours.enabled: false)",
            )
        ]
    nodes = roadmap.path_nodes(obstacles, robot.half_diagonal + params.detours.node_clearance)
    v = len(nodes)
    if v > MAX_ROADMAP_NODES:
        return [
            Problem(
                ("obstacles",),
                f"expected at most {MAX_ROADMAP_NODES:,} detour nodes (3 a polygon corner, 8 "
                f"a disc or a wall end), got {v:,} (fewer obstacles, or set "
                "controller.detours.enabled: false)",
            )
        ]
    if v > 1:
        extent = float(np.linalg.norm(nodes.max(axis=0) - nodes.min(axis=0)))
        tests = v * (v - 1) // 2 * sample_count(extent, roadmap.CELL)
        if tests > MAX_ROADMAP_SAMPLES:
            return [
                Problem(
                    ("obstacles",),
                    f"expected at most {MAX_ROADMAP_SAMPLES:,} detour segment samples (node "
                    f"pairs x samples over {extent:.3g} m), got {tests:,} ({v:,} nodes; fewer "
                    "or closer obstacles, or set controller.detours.enabled: false)",
                )
            ]
    return []
