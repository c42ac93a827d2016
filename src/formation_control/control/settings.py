"""Everything the compiled step reads, as one numpy record numba takes as an argument.

:func:`settings` turns a :class:`~formation_control.params.ControllerParams` and a
:class:`~formation_control.params.RobotParams` into the fields of :class:`StepSettings`
(the gains and switches, the robot's footprint and limits, the rules' reach and count
constants) held in a structured array of one element (:func:`as_record`): the step reads
``cfg[0].I1`` and so on. A record is typed by its dtype alone (a 76-field tuple costs
numba 45 us a call to type, the record 2.5 us), and new values never recompile the
step. Units are those of the parameter declarations (m, s, N, kg).
"""

from __future__ import annotations

from typing import NamedTuple, get_type_hints

import numpy as np

from formation_control import navigate
from formation_control.params import ControllerParams, RobotParams
from formation_control.rules.estimator import RESET
from formation_control.rules.knot import KNOT_TOUCH
from formation_control.rules.relaxation import STILL_SPEED
from formation_control.rules.safety_filter import MAX_ROWS, MAX_SOFT, SOFT_TURN_MAX

BODY_REACH = 0.5
"""Footprint clearances (contact barrier, safety filter) are computed for robot pairs
whose bodies may be closer than this, m: beyond it neither acts (the safety filter's
stopping distance at 0.5 m/s is 0.17 m)."""

CORNER_REACH = 0.30
"""Corners closer than this to another body (m) give the safety filter a row of their own
(a corner turning at the top rate sweeps 0.05 m a tick)."""

CROWD_REACH = 0.15
"""Bodies closer than this (m) count towards a crowd."""
CROWD_COUNT = 2
"""A robot with this many bodies that close is in a crowd."""
CROWD_TURN = 0.30
"""m/s: the corners' turning speed (|omega| x (half diagonal + lever arm)) of a robot
with one body of another formation within CROWD_REACH: 0.96 rad/s, about the soft rows'
turn cap. A robot spinning at 2-3.5 rad/s beside another swept a corner 1-13 mm into it
in 2 of 100 antipodal_32 trials with the knot back-off (the filter's rows follow the
nearest points to first order); at 0.15 m/s the two front robots of head_on_3 could not
turn out of each other's way in 3 of 50 trials."""
PINNED_SPEED = 0.01
"""m/s: a stuck robot commanded slower than this (and PINNED_TURN) is pinned."""
PINNED_TURN = 0.05
"""rad/s: see PINNED_SPEED."""

REASSIGN_GAIN = 0.05
"""m^2: two members exchange slots when that shortens their summed squared distances to
their slots by more than this (hysteresis: members in formation lose 2 spacing^2)."""

RECIPROCAL_NEIGHBOURS = 10
"""Robots of other formations (the nearest) whose ORCA rows a robot meets, as RVO2's
maxNeighbors in the ORCA reference of the trap benchmark."""
RECIPROCAL_ASTRAY = 0.25
"""m: a robot this far from its slot is out of formation, and its own formation's members
are met by ORCA too (two members swapping places)."""
RECIPROCAL_MARGIN = 0.02
"""m added to the half diagonal for ORCA's disc (as the trap benchmark's ORCA)."""


class StepSettings(NamedTuple):
    """The compiled step's parameters (see the module docstring); field names follow
    :class:`ControllerParams` and :class:`RobotParams`."""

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
    reassign_slots: bool
    backoff_speed: float
    backoff_hold: float
    reciprocal_horizon: float
    governor: bool
    governor_margin: float
    governor_margin_obstacle: float
    estimate_gain: float
    estimate_reset: float
    relax_slots: bool
    relax_margin: float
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


def settings(params: ControllerParams, robot: RobotParams) -> StepSettings:
    """The :class:`StepSettings` of a controller preset and a robot."""
    p, rb = params, robot
    return StepSettings(
        I1=p.I1,
        I2=p.I2,
        I3=p.I3,
        mu=p.mu,
        rho=p.rho,
        sigma=p.sigma,
        L=p.L,
        P=p.P,
        dt=p.dt,
        mass=p.mass,
        lever_arm=p.lever_arm,
        inertia=p.inertia,
        influence=p.influence,
        tau=p.tau,
        kp=p.kp,
        window_steps=p.window_steps,
        deadlock_progress=p.deadlock_progress,
        deadlock_force=p.deadlock_force,
        deadlock_away=p.deadlock_away,
        disturbance_hold=p.disturbance_hold,
        vector_pd=p.vector_pd,
        accel_feedforward=p.accel_feedforward,
        exact_linearisation=p.exact_linearisation,
        formation_rest_lengths=p.formation_rest_lengths,
        neighbour_repulsive_only=p.neighbour_repulsive_only,
        damping=p.damping,
        attraction_limit=p.attraction_limit,
        contact_gain=p.contact_gain,
        contact_distance=p.contact_distance,
        vortex_gain=p.vortex_gain,
        navigate=p.navigate,
        crowd_speed=p.crowd_speed,
        pass_gain=p.pass_gain,
        pass_distance=p.pass_distance,
        reassign_slots=p.reassign_slots,
        backoff_speed=p.backoff_speed,
        backoff_hold=p.backoff_hold,
        reciprocal_horizon=p.reciprocal_horizon,
        governor=p.governor,
        governor_margin=p.governor_margin,
        governor_margin_obstacle=p.governor_margin_obstacle,
        estimate_gain=p.estimate_gain,
        estimate_reset=RESET,
        relax_slots=p.relax_slots,
        relax_margin=p.relax_margin,
        relax_spacing=p.relax_spacing,
        relax_rate=p.relax_rate,
        relax_lookahead=p.relax_lookahead,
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
        body_reach=BODY_REACH,
        corner_reach=CORNER_REACH,
        crowd_reach=CROWD_REACH,
        crowd_count=CROWD_COUNT,
        crowd_turn=CROWD_TURN,
        pinned_speed=PINNED_SPEED,
        pinned_turn=PINNED_TURN,
        knot_touch=KNOT_TOUCH,
        reassign_gain=REASSIGN_GAIN,
        reciprocal_neighbours=RECIPROCAL_NEIGHBOURS,
        reciprocal_astray=RECIPROCAL_ASTRAY,
        reciprocal_margin=RECIPROCAL_MARGIN,
        max_rows=MAX_ROWS,
        max_soft=MAX_SOFT,
        soft_turn_max=SOFT_TURN_MAX,
        cell=navigate.CELL,
        detour_tol=navigate.TOL,
    )


def record_dtype() -> np.dtype:
    """The structured dtype of :class:`StepSettings` (float64, int64, bool fields)."""
    kinds = {float: np.float64, int: np.int64, bool: np.bool_}
    hints = get_type_hints(StepSettings)
    return np.dtype([(name, kinds[hints[name]]) for name in StepSettings._fields])


def as_record(values: StepSettings) -> np.ndarray:
    """The settings as a structured array of shape (1,) (see the module docstring)."""
    return np.array([tuple(values)], dtype=record_dtype())
