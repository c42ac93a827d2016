"""The compiled fleet step: every rule of the controller composed in two numba calls.

One tick for N robots, in the order of the rules' dependencies:

1. :func:`plan` — the pose estimate, footprints and neighbour pairs; slot exchange,
   slot relaxation and detours with the openings' choice (the targets); eq. 2 with
   formation rest lengths, the contact barrier, eq. 3 with the barrier, eq. 1, the
   tangential escape, keep-right, eq. 10 and eq. 4 (the force before eq. 9), then eq. 9's
   detection: who is stuck and who draws a fresh disturbance.
2. Eq. 9's fresh disturbances, from one angle per robot drawn from the caller's
   ``numpy.random.Generator`` when anyone draws (as
   ``numpy_ref.conflict.random_disturbance``), so a seed gives the same run whatever
   the fleet's size (:func:`formation_control.control.tick.control_tick` composes the
   three).
3. :func:`command` — eq. 4 with the disturbance, eqs. 5-6, the knot back-off, the
   wall-pin escape, eqs. 7-8 with the wheel limits, then the safety filter
   (:func:`~formation_control.control.safety_stage.safety_command`: contact and corner
   rows, crowd and turning caps, ORCA rows between formations, the wheel box, the exact
   QP / LP).

Each stage calls the pure functions of :mod:`formation_control.laws` and
:mod:`formation_control.rules`; no formula is written here. Settings travel as one
:func:`~formation_control.control.settings.as_record` record ``cfg`` (shape (1,)).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.control.pairs import SKIN, listed_pairs
from formation_control.control.safety_stage import safety_command
from formation_control.laws.attraction import attraction_paper, attraction_pd
from formation_control.laws.conflict import deadlock_mask, repulsion_feedback
from formation_control.laws.dynamics import force_to_velocity_along, wheel_command
from formation_control.laws.neighbours import neighbour_forces, rest_lengths
from formation_control.laws.obstacles import obstacle_barrier, obstacle_force
from formation_control.laws.resultant import resultant
from formation_control.rules.contact import contact_force
from formation_control.rules.contacts import (
    body_pairs_within,
    obstacle_clearance,
    rect_vertices_along,
)
from formation_control.rules.detours import detour_targets
from formation_control.rules.escape import escape
from formation_control.rules.estimator import blend_pose
from formation_control.rules.exchange import reassign
from formation_control.rules.knot import backoff
from formation_control.rules.openings import DETOUR, relax_openings, squeeze_rest, toward_sides
from formation_control.rules.orca import centre_velocity
from formation_control.rules.passing import passing
from formation_control.rules.relaxation import relax
from formation_control.rules.wall_pin import escape_command, escape_time

Array = NDArray[np.float64]


@njit(cache=True, error_model="numpy")
def _headings(theta: Array) -> Array:
    """(N, 2) unit headings (cos, sin) of headings theta (N,) rad."""
    n = theta.shape[0]
    out = np.empty((n, 2))
    for r in range(n):
        out[r, 0] = math.cos(theta[r])
        out[r, 1] = math.sin(theta[r])
    return out


@njit(cache=True, error_model="numpy")
def _body_velocity(heading: Array, v: Array, omega: Array, lever: float) -> Array:
    """(N, 2) velocity of the body centre, m/s (:func:`~formation_control.rules.orca.
    centre_velocity` of each robot's heading (N, 2), v (N,) m/s and omega (N,) rad/s)."""
    n = v.shape[0]
    out = np.empty((n, 2))
    for r in range(n):
        out[r, 0], out[r, 1] = centre_velocity(heading[r, 0], heading[r, 1], v[r], omega[r], lever)
    return out


@njit(cache=True, error_model="numpy")
def _distances(a: Array, b: Array) -> Array:
    """(N,) Euclidean distances between rows of a and b (N, 2), m."""
    n = a.shape[0]
    out = np.empty(n)
    for r in range(n):
        out[r] = np.sqrt((a[r, 0] - b[r, 0]) ** 2 + (a[r, 1] - b[r, 1]) ** 2)
    return out


@njit(cache=True, error_model="numpy")
def plan(
    cfg: np.ndarray,
    xy_m: Array,
    theta_m: Array,
    v_m: Array,
    omega_m: Array,
    slot_xy: Array,
    slot_vel: Array,
    slot_acc: Array,
    slot_heading: Array,
    verts: Array,
    radius: Array,
    centroid: Array,
    rm_origin: Array,
    rm_index: NDArray[np.int64],
    rm_tiles: Array,
    rm_nodes: Array,
    rm_dist: Array,
    rm_clearance: float,
    offsets: Array,
    group: NDArray[np.intp],
    keeps: NDArray[np.bool_],
    est_xy: Array,
    est_theta: Array,
    est_started: bool,
    assign_prev: NDArray[np.intp],
    relax_side_prev: NDArray[np.int8],
    relax_offset_prev: Array,
    side_prev: NDArray[np.int8],
    rep_prev: Array,
    history: Array,
    filled: int,
    head: int,
    hold_prev: Array,
    disturbance_prev: Array,
    pair_buf: NDArray[np.intp],
    pair_at: Array,
):
    """Stage 1 of a tick (see the module docstring): the forces before eq. 9's draw.

    Shapes: N robots, K obstacles of V vertices, W window rows; keeps (N,) bool the
    robots slot exchange leaves out (robot leaders); pair_buf, pair_at the neighbour list
    of :func:`~formation_control.control.pairs.listed_pairs` (updated in place; a buf of
    no column keeps none). Returns a tuple:
    xy, theta (the estimate), heading, vel (N, 2), body (N, 4, 2), pairs i, j, assign
    (N,), slot_xy (N, 2) targets after relaxation and detours, relax_side, relax_offset,
    body pairs (bi, bj, bclear, bnormal, bpi, bpj, bexact; ``body_pairs_within``), oc
    (N, K), on, opa (N, K, 2), the force parts f_att, f_nb, f_contact, f_obs, f_bar,
    f_vortex, f_fb, f_pass (N, 2),
    fb_active (N,), side (N,), f_rep, base (N, 2), stuck (N,), hold (N,), draw (N,),
    disturbance (N, 2) (the held part; fresh draws are the caller's).
    """
    s = cfg[0]
    n = xy_m.shape[0]
    # --- the pose the controller acts on -------------------------------------------
    if s.estimate_gain >= 1.0 or not est_started:
        xy, theta = xy_m.copy(), theta_m.copy()
    else:
        xy, theta = blend_pose(
            est_xy, est_theta, xy_m, theta_m, v_m, omega_m, s.dt, s.axle_offset, s.estimate_gain
        )
    heading = _headings(theta)
    vel = _body_velocity(heading, v_m, omega_m, s.lever_arm)
    body = rect_vertices_along(xy, heading, s.length, s.width)
    # --- targets: slot exchange, relaxation, detours --------------------------------
    i, j = listed_pairs(xy, s.P, SKIN, pair_buf, pair_at)
    assign = assign_prev.copy()
    if s.reassign_slots and i.shape[0] > 0:
        assign = reassign(xy, slot_xy, i, j, assign_prev, group, keeps, s.reassign_gain)
    if s.reassign_slots:
        slot_xy, slot_vel = slot_xy[assign], slot_vel[assign]
        slot_acc, slot_heading = slot_acc[assign], slot_heading[assign]
    k_obs = verts.shape[0]
    inflate = s.half_width + s.relax_margin
    spacing = 2.0 * s.half_diagonal + s.relax_spacing
    if s.openings == DETOUR or not (s.relax_slots and s.navigate and k_obs > 0):
        slot_xy, slot_vel, relax_side, relax_offset = relax(
            slot_xy, slot_vel, slot_heading, verts, radius, centroid, inflate,
            s.relax_lookahead, relax_side_prev, spacing, relax_offset_prev, s.relax_rate,
            s.dt, s.relax_slots and k_obs > 0, s.relax_rest_slack,
        )  # fmt: skip
    else:  # the openings' choice (rules/openings.py)
        slot_xy, slot_vel, relax_side, relax_offset = relax_openings(
            s.openings, xy, slot_xy, slot_vel, slot_heading, verts, radius, centroid,
            inflate, s.relax_lookahead, relax_side_prev, spacing, relax_offset_prev,
            s.relax_rate, s.dt, toward_sides(offsets[assign]), rm_origin, rm_index,
            rm_tiles, rm_nodes, rm_dist, rm_clearance, s.cell, s.detour_tol,
            s.opening_ratio, s.relax_rest_slack,
        )  # fmt: skip
    slot_relaxed = slot_xy
    slot_xy, slot_vel, slot_acc = detour_targets(
        xy,
        slot_xy,
        slot_vel,
        slot_acc,
        rm_origin,
        rm_index,
        rm_tiles,
        rm_nodes,
        rm_dist,
        rm_clearance,
        s.cell,
        s.detour_tol,
        s.detour_capture,
        s.navigate and k_obs > 0,
    )
    # --- eq. 2 and the bodies --------------------------------------------------------
    rest = rest_lengths(i, j, group, offsets[assign], slot_xy, s.L, s.formation_rest_lengths)
    if s.openings != DETOUR and np.any(np.abs(relax_side) == 2):
        rest_relaxed = rest_lengths(
            i, j, group, offsets[assign], slot_relaxed, s.L, s.formation_rest_lengths
        )
        rest = squeeze_rest(rest, rest_relaxed, i, j, relax_side)
    f_nb, f_nb_rep = neighbour_forces(xy, vel, i, j, rest, s.I2, s.rho, s.neighbour_repulsive_only)
    # exact where rules other than the safety rows read them (the rest: refine_pairs):
    # the contact barrier, the knot and the separation depth; the crowd caps across
    # formations. Beyond the corner reach the discs' bound does.
    exact_reach = max(
        s.corner_reach, s.crowd_reach, s.contact_distance, s.knot_touch, s.separation_depth
    )
    value_reach = max(s.contact_distance, s.knot_touch, s.separation_depth)
    bi, bj, bclear, bnormal, bpi, bpj, bexact = body_pairs_within(
        xy, body, i, j, s.radius, s.half_diagonal, s.body_reach, s.contact_gain > 0 or s.governor,
        exact_reach, group, value_reach, s.crowd_reach,
    )  # fmt: skip
    f_contact = contact_force(bclear, bnormal, bi, bj, s.contact_gain, s.contact_distance, n)
    # --- eq. 3 ---------------------------------------------------------------------
    oc, on, opa = obstacle_clearance(body, verts, radius, s.radius)
    f_obs = obstacle_force(oc, on, vel, s.I3, s.sigma, s.influence)
    f_bar = obstacle_barrier(oc, on, s.contact_gain, s.contact_distance)
    # --- eq. 1, escape, keep-right ---------------------------------------------------
    if s.vector_pd:
        acc = slot_acc if s.accel_feedforward else np.zeros_like(slot_acc)
        f_att = attraction_pd(
            xy, vel, slot_xy, slot_vel, acc, s.I1, s.mu, s.mass, s.attraction_limit
        )
    else:
        f_att = attraction_paper(xy, vel, slot_xy, slot_vel, s.I1, s.mu)
    f_vortex, side = escape(
        xy, heading, slot_xy, centroid, oc, on, f_att, side_prev, s.vortex_gain, s.influence
    )
    f_pass = passing(xy, f_att, i, j, group, s.pass_gain, s.pass_distance, slot_xy, s.pass_lane)
    # --- eq. 10 ----------------------------------------------------------------------
    f_rep = f_obs + f_bar + f_contact + f_nb_rep
    f_fb, fb_active = repulsion_feedback(f_rep, rep_prev, s.kp)
    # --- eq. 4 before eq. 9, and eq. 9's detection ----------------------------------
    parts = np.empty((8, n, 2))
    parts[0], parts[1], parts[2], parts[3] = f_att, f_nb, f_contact, f_obs
    parts[4], parts[5], parts[6], parts[7] = f_bar, f_vortex, f_fb, f_pass
    base = resultant(parts)
    force_norm = _distances(base, np.zeros_like(base))
    error = _distances(slot_xy, xy)
    progress = _distances(xy, history[head])
    stuck = deadlock_mask(
        force_norm,
        error,
        progress,
        filled >= history.shape[0],
        s.deadlock_away,
        s.deadlock_force,
        s.deadlock_progress,
    )
    hold = np.maximum(hold_prev - s.dt, 0.0)
    draw = stuck & (hold <= 0.0)
    disturbance = np.zeros((n, 2))
    for r in range(n):
        if hold[r] > 0:
            disturbance[r] = disturbance_prev[r]
    return (
        xy,
        theta,
        heading,
        vel,
        body,
        i,
        j,
        assign,
        slot_xy,
        relax_side,
        relax_offset,
        bi,
        bj,
        bclear,
        bnormal,
        bpi,
        bpj,
        bexact,
        oc,
        on,
        opa,
        f_att,
        f_nb,
        f_contact,
        f_obs,
        f_bar,
        f_vortex,
        f_fb,
        f_pass,
        fb_active,
        side,
        f_rep,
        base,
        stuck,
        hold,
        draw,
        disturbance,
    )


@njit(cache=True, error_model="numpy")
def command(
    cfg: np.ndarray,
    xy: Array,
    heading: Array,
    vel: Array,
    omega_m: Array,
    body: Array,
    i: NDArray[np.intp],
    j: NDArray[np.intp],
    slot_xy: Array,
    group: NDArray[np.intp],
    bi: NDArray[np.intp],
    bj: NDArray[np.intp],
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
    base: Array,
    disturbance: Array,
    stuck: NDArray[np.bool_],
    draw: NDArray[np.bool_],
    mem_v: Array,
    mem_omega: Array,
    mem_left: Array,
    mem_right: Array,
    backoff_prev: Array,
    escape_prev: Array,
):
    """Stage 3 of a tick: eq. 4 with eq. 9's disturbance (N, 2) N, eqs. 5-8, the knot
    back-off, the wall-pin escape and the safety filter. Returns (total (N, 2), left,
    right, v, omega (N,) the wheel command, governed (N,) bool, backoff (N,) s left,
    escape (N,) s left)."""
    s = cfg[0]
    n = xy.shape[0]
    parts = np.empty((2, n, 2))
    parts[0], parts[1] = base, disturbance
    total = resultant(parts)
    v_new, w_new = force_to_velocity_along(
        total, heading, mem_v, mem_omega, s.mass, s.inertia, s.lever_arm, s.dt,
        s.exact_linearisation, s.damping,
    )  # fmt: skip
    left_b = np.zeros(n)
    if s.backoff_speed != 0.0:
        left_b = backoff(
            stuck, draw, mem_v, mem_omega, backoff_prev, bi, bj, bclear, group, s.dt,
            s.backoff_hold, s.pinned_speed, s.pinned_turn, s.knot_touch,
        )  # fmt: skip
        for r in range(n):
            if left_b[r] > 0.0:
                v_new[r] = -s.backoff_speed
                w_new[r] = 0.0
    left_e = np.zeros(n)
    if s.pin_speed != 0.0:
        left_e = escape_time(
            stuck, draw, mem_v, mem_omega, left_b, escape_prev, oc, heading, on, s.dt,
            s.governor_margin_obstacle, s.pin_reach, s.pin_back, s.pin_turn, s.pinned_speed,
            s.pinned_turn, s.pin_heading,
        )  # fmt: skip
        for r in range(n):
            if left_e[r] > 0.0 and left_b[r] <= 0.0:
                k = np.argmin(oc[r])
                v_new[r], w_new[r] = escape_command(
                    left_e[r], s.pin_turn, heading[r, 0], heading[r, 1], on[r, k, 0], on[r, k,
                    1], s.pin_speed, s.pin_turn_rate, s.pin_angle,
                )  # fmt: skip
    limits = (s.speed_max, s.wheel_speed_max, s.accel_max, s.wheel_base, s.dt)
    left, right, v, omega = wheel_command(v_new, w_new, mem_left, mem_right, *limits)
    governed = np.zeros(n, np.bool_)
    if s.governor:
        v_safe, w_safe, governed = safety_command(
            cfg, xy, heading, vel, omega_m, body, i, j, slot_xy, group, bi, bj, bclear,
            bnormal, bpi, bpj, bexact, verts, radius, oc, on, opa, left_e, v_new, w_new, v,
            omega, mem_left, mem_right,
        )  # fmt: skip
        if governed.any():
            left, right, v, omega = wheel_command(v_safe, w_safe, mem_left, mem_right, *limits)
    return total, left, right, v, omega, governed, left_b, left_e
