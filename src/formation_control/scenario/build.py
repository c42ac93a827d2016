"""From a validated :class:`~formation_control.scenario.schema.Scenario` to what the
simulator runs: ``build(scenario, trial=None) -> (Setup, ControllerParams, seed)``.

Problems that only show once the sections meet (slot count, start overlaps, a leading
robot that does not exist, ...) are collected by :func:`assemble` and raised together
by :func:`build` as a :class:`~formation_control.scenario.errors.ScenarioError`.
"""

from __future__ import annotations

import math

import numpy as np

from formation_control import geometry
from formation_control.model import ControllerParams
from formation_control.model.state import FleetState
from formation_control.scenario import checks, limits
from formation_control.scenario.errors import Problem, ScenarioError
from formation_control.scenario.formations import nearest_assignment
from formation_control.scenario.jitter import apply_jitter
from formation_control.scenario.noise import noise_model
from formation_control.scenario.robots import Placement, PlacementError
from formation_control.scenario.schema import Scenario
from formation_control.sim.setup import Setup

DEFAULT_NAME = "scenario"
EXTRA_TIME = 10.0  # s simulated after the leader stops when no duration is given
TABLE_EVERY = 10.0  # s between Table 1 rows when no table times are given


def _overlap(clearance: float) -> str:
    """How a clearance <= 0 (m) reads in a message."""
    if clearance > -5e-4:
        return "them touching"
    return f"an overlap of {-clearance:.3f} m"


def _group_path(scenario: Scenario, g: int, *keys: str | int) -> tuple[str | int, ...]:
    """Key path of section ``keys`` of formation ``g``: ``formation`` / ``leader`` at the
    top for group 0, ``groups.<g - 1>.<key>`` for the others."""
    if g == 0:
        return tuple(keys)
    return ("groups", g - 1, *keys)


def assemble(
    scenario: Scenario, trial: int | None = None
) -> tuple[tuple[Setup, ControllerParams, int] | None, list[Problem]]:
    """Build the run, collecting every consistency problem instead of raising.

    ``trial``: apply the file's ``jitter:`` with the generator of that trial number (None:
    no jitter, the file as written).  Returns ``((setup, params, seed), [])`` or
    ``(None, problems)``.
    """
    problems: list[Problem] = []

    def bad(path: tuple[str | int, ...], message: str) -> None:
        problems.append(Problem(path, message))

    robots = scenario.robots
    n = robots.n
    try:
        robot = robots.robot_params()
    except ValueError as exc:
        bad(("robots",), str(exc))
        return None, problems
    groups = scenario.formation_groups()
    counts = [count for count, _, _ in groups]
    if counts[0] < 1:
        bad(
            ("groups",),
            f"expected the groups to leave formation (group 0) at least one of the {n} "
            f"robots, got {n - counts[0]} robots in groups",
        )
        return None, problems
    starts = np.concatenate([[0], np.cumsum(counts)]).astype(int)
    offsets_of: list[np.ndarray] = []
    lead_local: list[tuple[int, ...]] = []
    for g, (count, form, lead_spec) in enumerate(groups):
        offsets_g = form.slot_offsets(count)
        msg = checks.slot_count(count, offsets_g.shape[0], form.type)
        if msg:
            bad(_group_path(scenario, g, "formation"), msg)
        if form.assignment == "nearest" and (msg := limits.assignment(count)):
            bad(_group_path(scenario, g, "formation", "assignment"), msg)
        offsets_of.append(offsets_g)
        lead_local.append(lead_spec.leader_robots())
        for index in lead_local[-1]:
            msg = checks.leader_index(count, index)
            if msg:
                bad(_group_path(scenario, g, "leader", "robot"), msg)
    try:
        params = scenario.controller.params()
        if scenario.dt is not None:
            params = params.replace(dt=scenario.dt)
    except ValueError as exc:
        bad(("controller",), str(exc))
    if problems:
        return None, problems

    leaders = [lead_spec.polyline() for _, _, lead_spec in groups]
    group = np.repeat(np.arange(len(groups)), counts).astype(np.intp)
    if not scenario.groups:
        lead: tuple[int, ...] = lead_local[0]
    elif any(lead_local):
        lead = tuple(int(starts[g]) + loc[0] if loc else -1 for g, loc in enumerate(lead_local))
    else:
        lead = ()
    obstacles = geometry.concat(*(o.shapes() for o in scenario.obstacles))
    duration = scenario.duration
    if duration is None:
        longest = max(ld.duration for ld in leaders)
        duration = float(math.ceil(longest)) + EXTRA_TIME if math.isfinite(longest) else math.inf
    problems += limits.check_run(
        n=n,
        duration=duration,
        duration_given=scenario.duration is not None,
        params=params,
        robot=robot,
        obstacles=obstacles,
        sensors=scenario.sensors.suite(),
    )
    if problems:
        return None, problems

    # Start poses: the slots at t = 0 (as in experiments' on-slots start), or given, or drawn.
    slot_parts, psi_parts = [], []
    for g, leader in enumerate(leaders):
        start = leader.sample(0.0)
        psi = float(start.heading[0])
        rot = np.array([[math.cos(psi), -math.sin(psi)], [math.sin(psi), math.cos(psi)]])
        slot_parts.append(start.xy[0] + offsets_of[g] @ rot.T)
        psi_parts.append(np.full(counts[g], psi))
    slot_xy = np.concatenate(slot_parts)
    slot_psi = np.concatenate(psi_parts)
    rule = robots.initial_rule()
    listed = robots.listed_poses()
    if rule.type != "explicit":
        for i, pose in enumerate(listed):
            if pose is not None:
                bad(
                    ("robots", "list", i, "pose"),
                    f"expected no pose with initial type {rule.type} (poses are used by "
                    "initial type explicit), got one",
                )
    ctx = Placement(slot_xy, slot_psi, listed, robot, obstacles)
    try:
        xy, theta = rule.poses(ctx)
    except PlacementError as exc:
        bad(exc.path, exc.message)
        return None, problems

    def pose_path(i: int) -> tuple[str | int, ...]:
        return ("robots", "list", i, "pose") if rule.type == "explicit" else ("robots", "initial")

    shape_key = "groups" if scenario.groups else "formation"
    for i, j, c in checks.robot_overlaps(xy, theta, robot):
        where = (shape_key,) if rule.uses_slots else pose_path(j)
        bad(where, f"expected robots {i} and {j} apart at the start, got {_overlap(c)}")
    for i, k, c in checks.obstacle_overlaps(xy, theta, robot, obstacles):
        where = ("obstacles", k) if rule.uses_slots else pose_path(i)
        bad(
            where,
            f"expected robot {i} to start clear of obstacle {k}, got {_overlap(c)}",
        )
    if not problems and trial is not None and scenario.jitter is not None:
        xy, theta, obstacles = apply_jitter(scenario.jitter, trial, xy, theta, robot, obstacles)

    offsets_parts = []
    for g, (_, form, _) in enumerate(groups):
        offsets_g = offsets_of[g]
        if form.assignment == "nearest":
            members = slice(starts[g], starts[g + 1])
            offsets_g = offsets_g[nearest_assignment(xy[members], slot_xy[members])]
        offsets_parts.append(offsets_g)
    offsets = np.concatenate(offsets_parts)
    follow = np.repeat([form.follows_path() for _, form, _ in groups], counts).astype(np.bool_)

    if duration < params.dt:
        bad(
            ("duration",),
            f"expected at least one control period ({params.dt:g} s), got {duration:g} s",
        )
    if problems:
        return None, problems

    m = scenario.metrics
    times = m.table_times
    if times is None:
        times = [float(t) for t in np.arange(TABLE_EVERY, duration + 1e-9, TABLE_EVERY)]
    setup = Setup(
        name=scenario.name or DEFAULT_NAME,
        description=scenario.description,
        robot=robot,
        offsets=offsets,
        group=group,
        leaders=leaders,
        obstacles=obstacles,
        initial=FleetState.at_rest(xy, theta),
        duration=float(duration),
        noise=noise_model(scenario.noise),
        steady_windows=tuple((float(a), float(b)) for a, b in m.steady_windows),
        recovery_threshold=m.recovery_threshold,
        passing_radius=m.passing_radius,
        arrival_tolerance=m.arrival_tolerance,
        table_times=tuple(float(t) for t in times),
        paper_table={k: list(v) for k, v in m.paper_table.items()},
        leader_robots=lead,
        sensors=scenario.sensors.suite(),
        follow=follow if follow.any() else None,
        heading_filters=tuple(ld.heading_filter_core() for _, _, ld in groups) if lead else (),
    )
    return (setup, params, scenario.seed), []


def build(scenario: Scenario, trial: int | None = None) -> tuple[Setup, ControllerParams, int]:
    """``(Setup, ControllerParams, seed)`` of a scenario; raises
    :class:`~formation_control.scenario.errors.ScenarioError` listing every consistency
    problem (without file and line: :mod:`~formation_control.scenario.loader` adds them).

    ``trial``: a trial number (>= 0) applies the file's ``jitter:`` from the generator of
    that trial (:mod:`~formation_control.scenario.jitter`); None (the default) builds the
    file exactly as written.
    """
    built, problems = assemble(scenario, trial)
    if built is None:
        raise ScenarioError(problems)
    return built
