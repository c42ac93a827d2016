"""The safety filter's stage of the fleet step, compiled: :func:`safety_command`.

The safety rows (contacts of the body pairs and their corners, obstacles, crowd caps,
separation) and the ORCA rows of every robot, and the filter's decision
(``rules.safety_filter.filter_command``). The filter reads only the rows of governed
robots, so it decides as with all rows when it gets theirs alone (``row_sets.rows_of``).
So the stage first measures corners only for the pairs whose rows can govern
(``rules.corner_contacts.quiet_pairs``), tests the ORCA rows without storing them
(``rules.orca_governing``), and makes the governed robots' rows once they are known; in
a crowd, where most robots have a pair that can govern, and in a small fleet it makes
every row at once.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.rules.contacts import refine_pairs
from formation_control.rules.corner_contacts import (
    axle_reach,
    obstacle_corners,
    pair_corners,
    quiet_pairs,
    touches_most,
)
from formation_control.rules.orca import reciprocal
from formation_control.rules.orca_governing import reciprocal_governing
from formation_control.rules.row_sets import join_rows, mark_governed, rows_of
from formation_control.rules.safety_filter import filter_command
from formation_control.rules.safety_rows import constraints, crowd_rows, wheel_box
from formation_control.rules.separation import separation_rows
from formation_control.rules.wall_pin import filter_clearance

Array = NDArray[np.float64]
Index = NDArray[np.intp]

LAZY_FLEET = 64
"""Fleets of fewer robots make every row at once, as the filter orders them: for them the
bounds and the second pass cost more than the rows they spare. Either way the filter
decides the same, bit for bit."""


@njit(cache=True, error_model="numpy")
def safety_command(
    cfg: np.ndarray,
    xy: Array,
    heading: Array,
    vel: Array,
    omega_m: Array,
    body: Array,
    i: Index,
    j: Index,
    slot_xy: Array,
    group: Index,
    bi: Index,
    bj: Index,
    bclear: Array,
    bnormal: Array,
    bpi: Array,
    bpj: Array,
    bexact: NDArray[np.bool_],
    verts: Array,
    radius: Array,
    oc: Array,
    on: Array,
    opa: Array,
    left_e: Array,
    v_new: Array,
    w_new: Array,
    v: Array,
    omega: Array,
    mem_left: Array,
    mem_right: Array,
) -> tuple[Array, Array, NDArray[np.bool_]]:
    """The safety filter's command for N robots (see the module docstring).

    The arguments are :func:`~formation_control.control.step.command`'s (the body pairs
    of ``contacts.body_pairs_within``, refined in place), left_e (N,) the wall-pin escape
    left (s), the request v_new, w_new and its wheel-limited v, omega (N,) m/s, rad/s,
    and the last wheel commands mem_left, mem_right (N,) m/s. Returns (v, omega,
    governed) of ``filter_command``."""
    s = cfg[0]
    n = xy.shape[0]
    limits = (s.speed_max, s.wheel_speed_max, s.accel_max, s.wheel_base, s.dt)
    accel = 0.5 * s.accel_max
    obstacle_rows = (accel, s.governor_margin, s.governor_margin_obstacle, s.dt, s.lever_arm)
    box_a, box_b = wheel_box(mem_left, mem_right, *limits)
    caps = (s.half_diagonal, s.max_rows, s.max_soft, s.soft_turn_max)
    small = n < LAZY_FLEET  # every row at once, in the filter's order
    governed = np.zeros(n, np.bool_)
    loud = np.ones(bi.shape[0], np.bool_)
    eager = small
    if not small:
        reach = axle_reach(xy, heading, body, s.radius, s.lever_arm)
        loud = ~quiet_pairs(
            bi, bj, bclear, vel, omega_m, v, omega, reach, accel, s.governor_margin, s.dt,
            s.separation_depth,
        )  # fmt: skip
        eager = touches_most(bi, bj, loud, n)  # a crowd: most rows are read anyway
        if eager:  # every pair measured and cornered at once, no second pass
            loud[:] = True
    refine_pairs(body, bi, bj, s.radius, loud, bexact, bclear, bnormal, bpi, bpj)
    ni, nj, nclear, nnormal, npi, npj = pair_corners(
        body, bi, bj, bclear, bnormal, bpi, bpj, s.radius, s.corner_reach, bexact.copy(),
        loud,
    )  # fmt: skip
    ewho, eclear, enormal, epoint = obstacle_corners(
        body, verts, radius, oc, s.radius, s.corner_reach
    )
    oc_f = oc
    if s.pin_speed != 0.0:
        oc_f, eclear = filter_clearance(
            oc, ewho, eclear, left_e, s.governor_margin_obstacle, s.pin_floor
        )
    who, rows, bounds = constraints(
        xy, heading, vel, omega_m, ni, nj, nclear, nnormal, npi, npj, oc_f, on, opa,
        *obstacle_rows, 0.5, 0.5, ewho, eclear, enormal, epoint,
    )  # fmt: skip
    if small:  # the rows as the filter orders them, none tested twice
        if s.crowd_speed > 0:
            who, rows, bounds = crowd_rows(
                bi, bj, bclear, group, n, who, rows, bounds, s.crowd_reach, s.crowd_count,
                s.crowd_turn, s.crowd_speed, s.half_diagonal, s.lever_arm,
            )  # fmt: skip
        soft_who, soft_a, soft_b = reciprocal(
            xy, vel, heading, i, j, slot_xy, group, s.reciprocal_horizon, s.lever_arm,
            s.half_diagonal, s.reciprocal_astray, s.reciprocal_neighbours, s.reciprocal_margin,
        )  # fmt: skip
        if s.separation_depth > 0.0:
            soft_who, soft_a, soft_b = separation_rows(
                xy, heading, ni, nj, nclear, nnormal, npi, npj, s.lever_arm,
                s.separation_depth, s.separation_rate, soft_who, soft_a, soft_b,
            )  # fmt: skip
        return filter_command(
            v_new, w_new, v, omega, who, rows, bounds, box_a, box_b, caps[0], soft_who,
            soft_a, soft_b, caps[1], caps[2], caps[3],
        )  # fmt: skip
    mark_governed(who, rows, bounds, v, omega, governed)
    c_who, c_a, c_b = np.zeros(0, np.intp), np.zeros((0, 2)), np.zeros(0)
    if s.crowd_speed > 0:
        c_who, c_a, c_b = crowd_rows(
            bi, bj, bclear, group, n, c_who, c_a, c_b, s.crowd_reach, s.crowd_count,
            s.crowd_turn, s.crowd_speed, s.half_diagonal, s.lever_arm,
        )  # fmt: skip
        mark_governed(c_who, c_a, c_b, v, omega, governed)
    sep_who, sep_a, sep_b = np.zeros(0, np.intp), np.zeros((0, 2)), np.zeros(0)
    if s.separation_depth > 0.0:  # quiet pairs have no corner closer than the depth
        sep_who, sep_a, sep_b = separation_rows(
            xy, heading, ni, nj, nclear, nnormal, npi, npj, s.lever_arm,
            s.separation_depth, s.separation_rate, sep_who, sep_a, sep_b,
        )  # fmt: skip
        mark_governed(sep_who, sep_a, sep_b, v, omega, governed)
    soft_who, soft_a, soft_b = reciprocal_governing(
        xy, vel, heading, i, j, slot_xy, group, s.reciprocal_horizon, s.lever_arm,
        s.half_diagonal, s.reciprocal_astray, s.reciprocal_neighbours, s.reciprocal_margin,
        v, omega, governed,
    )  # fmt: skip
    soft_who, soft_a, soft_b = join_rows(soft_who, soft_a, soft_b, sep_who, sep_a, sep_b)
    if not eager:  # the governed robots' pairs, all their corners
        near = governed[bi] | governed[bj]
        refine_pairs(body, bi, bj, s.radius, near, bexact, bclear, bnormal, bpi, bpj)
        ni, nj, nclear, nnormal, npi, npj = pair_corners(
            body, bi, bj, bclear, bnormal, bpi, bpj, s.radius, s.corner_reach, near, near
        )
        who, rows, bounds = constraints(
            xy, heading, vel, omega_m, ni, nj, nclear, nnormal, npi, npj, oc_f, on, opa,
            *obstacle_rows, 0.5, 0.5, ewho, eclear, enormal, epoint,
        )  # fmt: skip
    who, rows, bounds = join_rows(
        *rows_of(who, rows, bounds, governed), *rows_of(c_who, c_a, c_b, governed)
    )
    return filter_command(
        v_new, w_new, v, omega, who, rows, bounds, box_a, box_b, caps[0], soft_who,
        soft_a, soft_b, caps[1], caps[2], caps[3],
    )  # fmt: skip
