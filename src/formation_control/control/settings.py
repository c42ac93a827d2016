"""Everything the compiled step reads, as one numpy record numba takes as an argument.

:func:`settings` turns a :class:`~formation_control.model.ControllerParams` and a
:class:`~formation_control.model.RobotParams` into the fields of :class:`StepSettings`
(the gains and switches, the robot's footprint and limits, the rules' reaches and
counts) held in a structured array of one element (:func:`as_record`): the step reads
``cfg[0].I1`` and so on. A record is typed by its dtype alone (a 76-field tuple costs
numba 45 us a call to type, the record 2.5 us), and new values never recompile the
step. Units are those of the parameter declarations (m, s, N, kg).
"""

from __future__ import annotations

from typing import NamedTuple, get_type_hints

import numpy as np

from formation_control.model import ControllerParams, RobotParams
from formation_control.rules import openings, roadmap
from formation_control.rules.estimator import RESET
from formation_control.rules.relaxation import STILL_SPEED


class StepSettings(NamedTuple):
    """The compiled step's parameters (see the module docstring); field names are the
    former flat :class:`ControllerParams` names and constants (``params.MOVED``; the
    values come from the parameter groups, :func:`settings`) and :class:`RobotParams`'."""

    # eqs. 1-10
    I1: float
    I2: float
    I3: float
    mu: float
    rho: float
    sigma: float
    L: float
    P: float
    dt: float
    mass: float
    lever_arm: float
    inertia: float
    influence: float
    tau: float
    kp: float
    window_steps: int
    deadlock_progress: float
    deadlock_force: float
    deadlock_away: float
    disturbance_hold: float
    vector_pd: bool
    accel_feedforward: bool
    exact_linearisation: bool
    formation_rest_lengths: bool
    neighbour_repulsive_only: bool
    damping: float
    attraction_limit: float
    # the default's rules
    contact_gain: float
    contact_distance: float
    vortex_gain: float
    navigate: bool
    crowd_speed: float
    pass_gain: float
    pass_distance: float
    pass_lane: float
    reassign_slots: bool
    backoff_speed: float
    backoff_hold: float
    pin_speed: float
    pin_back: float
    pin_turn: float
    pin_turn_rate: float
    pin_reach: float
    pin_angle: float
    pin_heading: float
    pin_floor: float
    reciprocal_horizon: float
    governor: bool
    governor_margin: float
    governor_margin_obstacle: float
    separation_depth: float
    separation_rate: float
    estimate_gain: float
    estimate_reset: float
    relax_slots: bool
    relax_margin: float
    relax_rest_slack: float
    relax_spacing: float
    relax_rate: float
    relax_lookahead: float
    relax_still: float
    # the robot
    length: float
    width: float
    radius: float
    half_diagonal: float
    half_width: float
    wheel_base: float
    axle_offset: float
    speed_max: float
    accel_max: float
    wheel_speed_max: float
    # reaches and counts of the rules
    body_reach: float
    corner_reach: float
    crowd_reach: float
    crowd_count: int
    crowd_turn: float
    pinned_speed: float
    pinned_turn: float
    knot_touch: float
    reassign_gain: float
    reciprocal_neighbours: int
    reciprocal_astray: float
    reciprocal_margin: float
    max_rows: int
    max_soft: int
    soft_turn_max: float
    cell: float
    detour_tol: float
    detour_capture: float
    openings: int
    opening_ratio: float


def settings(params: ControllerParams, robot: RobotParams) -> StepSettings:
    """The :class:`StepSettings` of a controller preset and a robot.

    The one place the compiled step reads parameters: each field comes from its path in
    the parameter groups (the record keeps the former flat names, ``governor`` is
    ``safety.enabled``; see ``params.MOVED``), the rules' reaches and counts included
    (``safety.body_reach`` ... ``reciprocal.turn_max``). Only the estimator's reset
    distance, the relaxation's still speed, the detour grid and the openings' ratio are
    module constants."""
    p, rb = params, robot
    att, nb, obs, dyn, con = p.attraction, p.neighbours, p.obstacles, p.dynamics, p.conflict
    knot, safety, crowd, orca = p.knot, p.safety, p.crowd, p.reciprocal
    relax, detours = p.relaxation, p.detours
    return StepSettings(
        I1=att.I1,
        I2=nb.I2,
        I3=obs.I3,
        mu=att.mu,
        rho=nb.rho,
        sigma=obs.sigma,
        L=nb.L,
        P=nb.P,
        dt=p.dt,
        mass=dyn.mass,
        lever_arm=dyn.lever_arm,
        inertia=dyn.inertia,
        influence=obs.influence,
        tau=con.tau,
        kp=con.kp,
        window_steps=p.window_steps,
        deadlock_progress=con.progress,
        deadlock_force=con.force,
        deadlock_away=con.away,
        disturbance_hold=con.hold,
        vector_pd=att.vector_pd,
        accel_feedforward=att.feedforward,
        exact_linearisation=dyn.exact_linearisation,
        formation_rest_lengths=nb.rest_lengths,
        neighbour_repulsive_only=nb.repulsive_only,
        damping=dyn.damping,
        attraction_limit=att.limit,
        contact_gain=p.contact.gain,
        contact_distance=p.contact.distance,
        vortex_gain=p.escape.gain,
        navigate=detours.enabled,
        crowd_speed=crowd.speed,
        pass_gain=p.passing.gain,
        pass_distance=p.passing.distance,
        pass_lane=2.0 * (rb.half_diagonal + p.passing.margin) if p.passing.on_way else 0.0,
        reassign_slots=p.exchange.enabled,
        backoff_speed=knot.speed,
        backoff_hold=knot.hold,
        pin_speed=p.pin.speed,
        pin_back=p.pin.back,
        pin_turn=p.pin.turn,
        pin_turn_rate=p.pin.turn_rate,
        pin_reach=p.pin.reach,
        pin_angle=p.pin.angle,
        pin_heading=p.pin.heading,
        pin_floor=p.pin.floor,
        reciprocal_horizon=orca.horizon,
        governor=safety.enabled,
        governor_margin=safety.robot_reserve,
        governor_margin_obstacle=safety.obstacle_reserve,
        separation_depth=safety.separation_depth,
        separation_rate=safety.separation_rate,
        estimate_gain=p.estimator.gain,
        estimate_reset=RESET,
        relax_slots=relax.enabled,
        relax_margin=p.relaxation_margin,
        relax_rest_slack=p.pin.rest_slack,
        relax_spacing=relax.spacing,
        relax_rate=relax.rate,
        relax_lookahead=relax.lookahead,
        relax_still=STILL_SPEED,
        length=rb.length,
        width=rb.width,
        radius=rb.radius,
        half_diagonal=rb.half_diagonal,
        half_width=rb.half_width,
        wheel_base=rb.wheel_base,
        axle_offset=rb.axle_offset,
        speed_max=rb.speed_max,
        accel_max=rb.accel_max,
        wheel_speed_max=rb.wheel_speed_max,
        body_reach=safety.body_reach,
        corner_reach=safety.corner_reach,
        crowd_reach=crowd.reach,
        crowd_count=crowd.count,
        crowd_turn=crowd.turn,
        pinned_speed=knot.pinned_speed,
        pinned_turn=knot.pinned_turn,
        knot_touch=knot.touch,
        reassign_gain=p.exchange.min_gain,
        reciprocal_neighbours=orca.neighbours,
        reciprocal_astray=orca.astray,
        reciprocal_margin=orca.margin,
        max_rows=safety.max_rows,
        max_soft=orca.max_rows,
        soft_turn_max=orca.turn_max,
        cell=roadmap.CELL,
        detour_tol=roadmap.TOL,
        detour_capture=detours.capture,
        openings=openings.CODES[detours.openings],
        opening_ratio=openings.RATIO,
    )


def record_dtype() -> np.dtype:
    """The structured dtype of :class:`StepSettings` (float64, int64, bool fields)."""
    kinds = {float: np.float64, int: np.int64, bool: np.bool_}
    hints = get_type_hints(StepSettings)
    return np.dtype([(name, kinds[hints[name]]) for name in StepSettings._fields])


def as_record(values: StepSettings) -> np.ndarray:
    """The settings as a structured array of shape (1,) (see the module docstring)."""
    return np.array([tuple(values)], dtype=record_dtype())
