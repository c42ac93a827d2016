"""Corner contacts of the safety filter, compiled, and the body pairs whose corners cannot
govern.

``FleetController._corner_contacts`` (tests/reference_controller.py) is
:func:`pair_corners` of every pair (the body pairs, then one contact for every corner
within ``safety.corner_reach`` of another body) and :func:`obstacle_corners` (the
robots' corners near obstacles).

A corner contact only ever adds a safety row (``rules.safety_rows.robot_contact_row``),
and the filter reads the rows of governed robots only. :func:`quiet_pairs` marks the
pairs whose corner rows provably hold at both robots' commands (a bound on each row from
the pair's body clearance and the robots' speeds); the step measures their corners only
for the pairs that end up with a governed robot (:func:`pair_corners` with ``listed`` and
``cornered`` masks), so in a calm crowd most corners are never measured.

Lengths in m, speeds in m/s, times in s.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.rules.contacts import BOUND_TOL, corner_row, enclosing_disc, point_polygon
from formation_control.rules.row_sets import QUIET_TOL
from formation_control.rules.safety_rows import cap_speed

Array = NDArray[np.float64]
Index = NDArray[np.intp]
Mask = NDArray[np.bool_]


@njit(cache=True, error_model="numpy")
def pair_corners(
    body: Array,
    bi: Index,
    bj: Index,
    bclear: Array,
    bnormal: Array,
    bpoint_i: Array,
    bpoint_j: Array,
    body_radius: float,
    corner_reach: float,
    listed: Mask,
    cornered: Mask,
) -> tuple[Index, Index, Array, Array, Array, Array]:
    """The listed body pairs plus the corner contacts of the listed and cornered ones.

    body (N, 4, 2) footprint cores rounded by ``body_radius``; bi .. bpoint_j the body
    pairs (M,) / (M, 2) of ``contacts.body_pairs``; listed, cornered (M,) bool. Returns
    (i, j, clear, normal, point_i, point_j): the pairs with listed[r] in order, then for
    each of them (in order) with cornered[r] and clear < corner_reach its corner contacts
    (the 8 corners of ``corners.pair_corner_contacts`` closer than corner_reach, in that
    order; a corner farther than the reach from the other body's
    ``contacts.enclosing_disc`` grown by the radius is not measured). All True masks
    give ``FleetController._corner_contacts``' robot part. The rows are written in the
    loop: an inlined helper taking arrays would cost a reference count of each a pair."""
    m = bi.shape[0]
    n_list = 0
    cap = 8
    for r in range(m):  # room for 4 contacts a close pair (3.5 in a dense crowd)
        if listed[r]:
            n_list += 1
            cap += 4 if cornered[r] and bclear[r] < corner_reach else 0
    buf = np.empty((cap, 7))  # the corner contacts kept, in order, and their pair
    pair = np.empty(cap, np.intp)
    extra = 0
    for r in range(m):
        if not (listed[r] and cornered[r] and bclear[r] < corner_reach):
            continue
        if extra + 8 > cap:
            cap = 2 * (extra + 8)
            buf2 = np.empty((cap, 7))
            pair2 = np.empty(cap, np.intp)
            buf2[:extra] = buf[:extra]
            pair2[:extra] = pair[:extra]
            buf, pair = buf2, pair2
        # i's corners against j's body, then j's against i's; a corner farther than the
        # reach from the other's enclosing disc grown by the radius is not measured
        for side in range(2):
            mine, other = (body[bi[r]], body[bj[r]]) if side == 0 else (body[bj[r]], body[bi[r]])
            ox, oy, orad = enclosing_disc(other)
            far = corner_reach + orad + body_radius
            for q in range(4):
                cx, cy = mine[q, 0], mine[q, 1]
                if (cx - ox) ** 2 + (cy - oy) ** 2 > far * far:
                    continue
                got = corner_row(cx, cy, other, body_radius, side == 0)
                if got[0] < corner_reach:
                    for k in range(7):
                        buf[extra, k] = got[k]
                    pair[extra] = r
                    extra += 1
    tot = n_list + extra
    ci = np.empty(tot, dtype=np.intp)
    cj = np.empty(tot, dtype=np.intp)
    clear = np.empty(tot)
    normal = np.empty((tot, 2))
    pi = np.empty((tot, 2))
    pj = np.empty((tot, 2))
    w = 0
    for r in range(m):
        if listed[r]:
            ci[w], cj[w], clear[w] = bi[r], bj[r], bclear[r]
            normal[w, 0], normal[w, 1] = bnormal[r, 0], bnormal[r, 1]
            pi[w, 0], pi[w, 1] = bpoint_i[r, 0], bpoint_i[r, 1]
            pj[w, 0], pj[w, 1] = bpoint_j[r, 0], bpoint_j[r, 1]
            w += 1
    for c in range(extra):
        w, r = n_list + c, pair[c]
        ci[w], cj[w], clear[w] = bi[r], bj[r], buf[c, 0]
        normal[w, 0], normal[w, 1] = buf[c, 1], buf[c, 2]
        pi[w, 0], pi[w, 1] = buf[c, 3], buf[c, 4]
        pj[w, 0], pj[w, 1] = buf[c, 5], buf[c, 6]
    return ci, cj, clear, normal, pi, pj


@njit(cache=True, error_model="numpy")
def obstacle_corners(
    body: Array, verts: Array, radius: Array, oc: Array, body_radius: float, corner_reach: float
) -> tuple[Index, Array, Array, Array]:
    """The obstacle corner contacts (``FleetController._corner_contacts``' obstacle part):
    for each (robot, obstacle) with oc < corner_reach (oc (N, K) body clearances, m) in
    row-major order, the robot's 4 corners (body (N, 4, 2)) against the obstacle (verts
    (K, V, 2), radius (K,)) grown by ``body_radius``, kept where closer than
    corner_reach. Returns (who (C,), clear (C,), normal (C, 2) from the obstacle, point
    (C, 2) on the robot's rounded surface)."""
    n, k = oc.shape[0], oc.shape[1]
    cnt = 0
    for a in range(n):
        for o in range(k):
            if oc[a, o] < corner_reach:
                cnt += 1
    owho = np.empty(cnt * 4, dtype=np.intp)
    obuf = np.empty((cnt * 4, 5))
    keep = 0
    for a in range(n):
        for o in range(k):
            if not oc[a, o] < corner_reach:
                continue
            grown = radius[o] + body_radius
            for q in range(4):
                cx = body[a, q, 0]
                cy = body[a, q, 1]
                d, nx, ny, _, _ = point_polygon(cx, cy, verts[o], grown)
                if d < corner_reach:
                    owho[keep] = a
                    obuf[keep, 0] = d
                    obuf[keep, 1] = nx
                    obuf[keep, 2] = ny
                    obuf[keep, 3] = cx - body_radius * nx  # on the robot's rounded surface
                    obuf[keep, 4] = cy - body_radius * ny
                    keep += 1
    return (
        owho[:keep].copy(),
        obuf[:keep, 0].copy(),
        obuf[:keep, 1:3].copy(),
        obuf[:keep, 3:5].copy(),
    )


@njit(cache=True, error_model="numpy")
def axle_reach(xy: Array, heading: Array, body: Array, body_radius: float, lever: float) -> Array:
    """(N,) m: how far each robot's rounded body reaches from its axle centre (``lever``
    behind the body centre xy (N, 2) along the unit heading (N, 2)): the farthest core
    vertex of body (N, V, 2), plus body_radius and BOUND_TOL (1 + |x| + |y|) of
    round-off. No contact point of the robot lies farther from its axle."""
    n, nv = body.shape[0], body.shape[1]
    out = np.empty(n)
    for r in range(n):
        ax = xy[r, 0] - lever * heading[r, 0]
        ay = xy[r, 1] - lever * heading[r, 1]
        far2 = 0.0
        for q in range(nv):
            far2 = max(far2, (body[r, q, 0] - ax) ** 2 + (body[r, q, 1] - ay) ** 2)
        out[r] = math.sqrt(far2) + body_radius + BOUND_TOL * (1.0 + abs(ax) + abs(ay))
    return out


@njit(cache=True, error_model="numpy")
def quiet_pairs(
    bi: Index,
    bj: Index,
    bclear: Array,
    vel: Array,
    omega_m: Array,
    v: Array,
    omega: Array,
    reach: Array,
    accel: float,
    margin: float,
    dt: float,
    floor: float,
) -> Mask:
    """(M,) bool: the body pairs (bi, bj, bclear (M,)) none of whose corner contacts can
    govern either robot, nor lie closer than ``floor`` (m; the separation rows' depth).

    A corner contact's row for robot ``me`` against ``other``
    (``safety_rows.robot_contact_row``) is a . (v, omega) <= b with |a0| <= 1 and
    |a1| <= reach[me] (its contact point's distance from the axle, reach (N,) of
    :func:`axle_reach`), and b = cap_speed(clear, margin, accel / 2, 2 dt closing) with
    the corner's clear >= the bodies' bclear and closing = (vel_other - vel_me) . n +
    omega_m,other (J r_other) . n (vel (N, 2) body-centre velocities m/s, omega_m (N,)
    rad/s, as the rows read them), so closing <= |vel_other| + |vel_me| + spin and
    closing <= |vel_other - vel_me| + spin, spin = |omega_m,other| reach[other]. So the
    row holds at the command (v, omega) (N,) when |v_me| + reach[me] |omega_me| +
    QUIET_TOL <= cap_speed(bclear - QUIET_TOL, margin, accel / 2, 2 dt closing bound) -
    QUIET_TOL, the bound either of the two (the second, for robots moving together,
    taken where the first fails; QUIET_TOL (|vel_other| + spin + |vel_me|) added for the
    round-off of the row's closing); a pair is quiet when that holds for both robots and
    bclear >= floor + QUIET_TOL (every corner contact at or beyond floor).
    ``accel`` m/s^2 and ``margin`` m are those the safety rows take."""
    n = v.shape[0]
    own = np.empty(n)  # |vel|: how fast a robot's contact point closes, at most
    theirs = np.empty(n)  # ... and how fast another's, spin included
    spin = np.empty(n)  # |omega_m| reach: the spin's share of another's
    demand = np.empty(n)  # the command's largest |a . (v, omega)|, plus the margin
    for r in range(n):
        own[r] = math.sqrt(vel[r, 0] ** 2 + vel[r, 1] ** 2) * (1.0 + QUIET_TOL)
        spin[r] = abs(omega_m[r]) * reach[r]
        theirs[r] = own[r] + spin[r]
        demand[r] = abs(v[r]) + reach[r] * abs(omega[r]) + 2.0 * QUIET_TOL
    m = bi.shape[0]
    quiet = np.empty(m, np.bool_)
    half = 0.5 * accel
    for k in range(m):
        c = bclear[k]
        a, b = bi[k], bj[k]
        if not c >= floor + QUIET_TOL:
            quiet[k] = False
            continue
        ok_a = demand[a] <= cap_speed(c - QUIET_TOL, margin, half, 2.0 * dt * (theirs[b] + own[a]))
        ok_b = demand[b] <= cap_speed(c - QUIET_TOL, margin, half, 2.0 * dt * (theirs[a] + own[b]))
        if not (ok_a and ok_b):  # the relative velocity's bound
            rx = vel[a, 0] - vel[b, 0]
            ry = vel[a, 1] - vel[b, 1]
            rel = math.sqrt(rx * rx + ry * ry)
            if not ok_a:
                close = rel + spin[b] + QUIET_TOL * (theirs[b] + own[a])
                ok_a = demand[a] <= cap_speed(c - QUIET_TOL, margin, half, 2.0 * dt * close)
            if ok_a and not ok_b:
                close = rel + spin[a] + QUIET_TOL * (theirs[a] + own[b])
                ok_b = demand[b] <= cap_speed(c - QUIET_TOL, margin, half, 2.0 * dt * close)
        quiet[k] = ok_a and ok_b
    return quiet


@njit(cache=True, error_model="numpy")
def touches_most(bi: Index, bj: Index, mask: Mask, n: int) -> bool:
    """Whether more than half of the n robots are an end of a pair (bi, bj) (M,) with
    mask[k] (M,) bool: in such a crowd the filter reads most rows anyway."""
    hit = np.zeros(n, np.bool_)
    count = 0
    for k in range(bi.shape[0]):
        if mask[k]:
            for r in (bi[k], bj[k]):
                if not hit[r]:
                    hit[r] = True
                    count += 1
    return 2 * count > n
