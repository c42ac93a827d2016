"""Parameters: frozen dataclasses whose fields carry unit, description and constraint.

Every tunable is declared once with :func:`param`; the declaration holds the
default, the unit, a one-line description and the bounds. ``__post_init__``
checks the bounds, and :func:`describe` turns a class into documentation rows
(the same metadata feeds the scenario schema and ``formation params``).

Parameter groups
----------------
The controller's parameters are grouped by the rule that reads them; each group is a
frozen dataclass and :class:`ControllerParams` holds one of each (``params.attraction.I1``,
``params.safety.obstacle_reserve``). The control period ``dt`` is shared by every rule
and stays at the top level (``params.dt``).

==============  =====================================================================
``attraction``  eq. 1: I1, mu, vector_pd, feedforward, limit
``neighbours``  eq. 2: I2, rho, L, P, rest_lengths, repulsive_only
``obstacles``   eq. 3: I3, sigma, influence
``dynamics``    eqs. 5-8: mass, lever_arm, exact_linearisation, damping (+ ``inertia``)
``conflict``    eqs. 9-10: tau, kp, window, progress, force, away, hold
``contact``     near-contact barrier: gain, distance
``escape``      tangential escape round obstacles: gain
``passing``     keep-right rule: gain, distance
``exchange``    slot exchange within a formation: enabled, min_gain
``knot``        knot back-off: speed, hold, touch, pinned_speed, pinned_turn
``pin``         wall-pin escape: speed, back, turn, turn_rate, angle, floor, reach,
                slack
``safety``      velocity safety filter: enabled, robot_reserve, obstacle_reserve,
                body_reach, corner_reach, max_rows
``crowd``       the safety filter's crowd caps: speed, reach, count, turn
``reciprocal``  ORCA rows between formations: horizon, neighbours, astray, margin,
                max_rows, turn_max
``relaxation``  slot relaxation round obstacles: enabled, margin, spacing, rate, lookahead
``detours``     shortest free paths round obstacles: enabled, clearance, node_clearance
``estimator``   pose estimator: gain
==============  =====================================================================

:data:`MOVED` maps every former flat field name (``mu``, ``governor_margin_obstacle``)
to its path; an old name is refused with a one-line error naming the new path, by
:meth:`ControllerParams.replace` and by the scenario loader.

Changing values: ``params.replace(**{"reciprocal.horizon": 3.0}, dt=0.04)`` takes
dotted paths (one field each) and top-level names; a group name may also take a
mapping of that group's fields, ``params.replace(conflict={"tau": 0.0, "kp": 0.0})``,
or a whole group instance. Every change is validated.

The safety filter's obstacle reserve (``safety.obstacle_reserve``, 0.06 m) is
declared once. The ``default`` preset's detour clearance (``detours.clearance``) and
slot-relaxation margin (``relaxation.margin``) are ``None``, "the obstacle reserve"
(for relaxation, the reserve plus ``pin.slack``), and read through
:attr:`ControllerParams.detour_clearance` and :attr:`ControllerParams.relaxation_margin`,
so changing the reserve moves all three.

Two named presets exist for the controller:

``paper``
    The equations as printed in He & Lou with the published gains
    (P = 2.1 m, I1 = I2 = I3 = 0.15, mu = rho = sigma = 0.05, L = 0.40 m,
    20 Hz, 0.5 m/s, 1.5 m/s^2). Only eq. 6 is corrected (sin instead of cos).
``default``
    Our best version; every deviation from the paper is a documented field
    (see :data:`DEFAULT_CHANGES`, keyed by path).

Values the paper does not give (why these numbers)
---------------------------------------------------
* ``dynamics.mass`` M = 0.025 kg is a *virtual* mass of the controller's eqs. 5-6,
  not the robot's weight. With the published I1 = 0.15 and mu = 0.05 the tracking
  loop is a spring-damper with natural frequency sqrt(I1/M) and damping ratio
  mu / (2 sqrt(I1 M)). M = 1 kg gives 0.39 rad/s and 0.065 (slow and barely
  damped); M = 0.025 gives 2.45 rad/s and 0.41, a usable loop with the paper's
  own gains.
* ``dynamics.lever_arm`` l = 0.10 m is the paper's "distance between the centre of
  the driving wheels and the centre of mass" in eq. 6. The paper puts the centre of
  mass at the geometric centre, so the wheel axle sits l behind the body centre
  (``RobotParams.axle_offset``, the same 0.10 m). Positions, footprints and the
  tracking error all refer to the body centre, where the force acts.
* ``dynamics.inertia`` I = M l^2 (derived): with it eqs. 5-6 move the point at
  distance l ahead of the axle exactly like a point mass M under the force, so the
  spring-damper analysis above holds for both directions.
* ``wheel_base`` D = 0.25 m for a 0.30 m wide robot; ``wheel_speed_max``
  0.6 m/s so that a robot at the 0.5 m/s body-speed limit can still steer.
"""

from formation_control.model.controller import MOVED, ControllerParams, summary
from formation_control.model.declare import (
    MAX_ROBOT_ACCEL,
    MAX_ROBOT_SPEED,
    MAX_ROWS,
    MAX_SIZE,
    MIN_DT,
    MIN_LIMIT,
    MIN_SIZE,
    Group,
    check_bounds,
    param,
)
from formation_control.model.paper_groups import (
    Attraction,
    Conflict,
    Dynamics,
    Neighbours,
    Obstacles,
)
from formation_control.model.presets import (
    DEFAULT,
    DEFAULT_CHANGES,
    PAPER,
    PRESETS,
    describe,
    preset,
)
from formation_control.model.robot import RobotParams
from formation_control.model.rule_groups import (
    GROUPS,
    Contact,
    Crowd,
    Detours,
    Escape,
    Estimator,
    Exchange,
    Knot,
    Passing,
    Reciprocal,
    Relaxation,
    Safety,
    WallPin,
)
from formation_control.model.state import FleetState, SlotTargets, WheelCommand

__all__ = [
    "DEFAULT",
    "DEFAULT_CHANGES",
    "GROUPS",
    "MAX_ROBOT_ACCEL",
    "MAX_ROBOT_SPEED",
    "MAX_ROWS",
    "MAX_SIZE",
    "MIN_DT",
    "MIN_LIMIT",
    "MIN_SIZE",
    "MOVED",
    "PAPER",
    "PRESETS",
    "Attraction",
    "Conflict",
    "Contact",
    "ControllerParams",
    "Crowd",
    "Detours",
    "Dynamics",
    "Escape",
    "Estimator",
    "Exchange",
    "FleetState",
    "Group",
    "Knot",
    "Neighbours",
    "Obstacles",
    "Passing",
    "Reciprocal",
    "Relaxation",
    "RobotParams",
    "Safety",
    "WallPin",
    "SlotTargets",
    "WheelCommand",
    "check_bounds",
    "describe",
    "param",
    "preset",
    "summary",
]
