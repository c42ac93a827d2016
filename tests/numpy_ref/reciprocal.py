"""Reciprocal velocity rule between formations (default): ORCA half-planes as soft rows.

Between robots of different formations the force rules of eqs. 2 and 10 push each
robot back along the line of centres, so a crowd crossing at one point packs into a
ring that nobody can leave (the antipodal swap) and two formations meeting head-on
stall. ORCA (van den Berg et al., "Reciprocal n-body collision avoidance", 2011) gives
each robot of a pair a half-plane of body-centre velocities that, if both keep to
their own, keeps the pair's discs apart for ``horizon`` seconds, each taking half of
the avoidance. Those half-planes become linear rows on the command (v, omega)
(:func:`velocity_rows`) that the safety filter meets when it can and drops when they
conflict with its hard rows (:func:`formation_control.safety.filter_command`).

Conventions follow RVO2: a pair's relative position is p = x_j - x_i, relative velocity
v_i - v_j, combined radius R; the permitted side of line (point, normal) is
normal . (v - point) >= 0.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Index = NDArray[np.intp]


def orca_half_planes(
    rel_pos: Array, rel_vel: Array, vel: Array, radius: float, horizon: float
) -> tuple[Array, Array]:
    """ORCA half-plane of robot i against robot j (RVO2's computeNewVelocity).

    rel_pos (K, 2) = x_j - x_i, m; rel_vel (K, 2) = v_i - v_j, m/s; vel (K, 2) = v_i,
    m/s; radius: combined disc radius R, m; horizon tau, s. Pairs must be apart
    (|rel_pos| > R; overlapping discs are left to the safety rows). The velocity
    obstacle is the truncated cone of relative velocities that bring the discs within R
    before tau; u is the smallest change of relative velocity that leaves it, and robot
    i takes half: its permitted velocities are ``normal . (v - point) >= 0`` with
    ``point = v_i + u / 2`` and ``normal = u / |u|`` (pointing out of the cone).
    Returns (point (K, 2) m/s, normal (K, 2) unit).
    """
    inv_t = 1.0 / horizon
    dist_sq = np.einsum("kd,kd->k", rel_pos, rel_pos)
    r_sq = radius * radius
    w = rel_vel - inv_t * rel_pos  # from the cut-off circle's centre
    w_sq = np.einsum("kd,kd->k", w, w)
    dot1 = np.einsum("kd,kd->k", w, rel_pos)
    on_circle = (dot1 < 0.0) & (dot1 * dot1 > r_sq * w_sq)
    # cut-off circle: u points along w out to radius R / tau
    w_len = np.sqrt(np.maximum(w_sq, 1e-24))
    unit_w = w / w_len[:, None]
    u_circle = (radius * inv_t - w_len)[:, None] * unit_w
    # legs: project the relative velocity on the nearer leg of the cone
    leg = np.sqrt(np.maximum(dist_sq - r_sq, 0.0))
    px, py = rel_pos[:, 0], rel_pos[:, 1]
    left = (px * w[:, 1] - py * w[:, 0]) > 0.0
    d_left = np.stack([px * leg - py * radius, px * radius + py * leg], axis=1)
    d_right = -np.stack([px * leg + py * radius, -px * radius + py * leg], axis=1)
    direction = np.where(left[:, None], d_left, d_right) / np.maximum(dist_sq, 1e-24)[:, None]
    dot2 = np.einsum("kd,kd->k", rel_vel, direction)
    u_leg = dot2[:, None] * direction - rel_vel
    u = np.where(on_circle[:, None], u_circle, u_leg)
    # permitted side: left of the line's direction (RVO2), for the circle that is w
    n_leg = np.stack([-direction[:, 1], direction[:, 0]], axis=1)
    normal = np.where(on_circle[:, None], unit_w, n_leg)
    return vel + 0.5 * u, normal


def velocity_rows(point: Array, normal: Array, heading: Array, lever: float) -> tuple[Array, Array]:
    """A half-plane on body-centre velocities as a row a . (v, omega) <= b.

    The body centre, ``lever`` (m) ahead of the axle, moves at v h + lever omega J h for
    heading h (K, 2), so normal . (V - point) >= 0 reads
    -(n . h) v - lever (n . J h) omega <= -n . point. Returns a (K, 2), b (K,).
    """
    jh = np.stack([-heading[:, 1], heading[:, 0]], axis=1)
    a = np.stack(
        [-np.einsum("kd,kd->k", normal, heading), -lever * np.einsum("kd,kd->k", normal, jh)],
        axis=1,
    )
    return a, -np.einsum("kd,kd->k", normal, point)


def reciprocal_rows(
    xy: Array,
    vel: Array,
    heading: Array,
    i: Index,
    j: Index,
    radius: float,
    horizon: float,
    lever: float,
) -> tuple[Index, Array, Array]:
    """Soft rows of every pair (i, j) (K,) for both of its robots: who (R,), a (R, 2),
    b (R,). xy, vel, heading (N, 2): body centres (m), their velocities (m/s), unit
    headings; ``radius`` the combined disc radius (m). Pairs whose discs overlap give
    no row."""
    rel = xy[j] - xy[i]
    apart = np.einsum("kd,kd->k", rel, rel) > radius * radius
    i, j, rel = i[apart], j[apart], rel[apart]
    whos, rows_a, rows_b = [], [], []
    for me, other, r in ((i, j, rel), (j, i, -rel)):
        point, normal = orca_half_planes(r, vel[me] - vel[other], vel[me], radius, horizon)
        a, b = velocity_rows(point, normal, heading[me], lever)
        whos.append(me)
        rows_a.append(a)
        rows_b.append(b)
    return np.concatenate(whos).astype(np.intp), np.concatenate(rows_a), np.concatenate(rows_b)
