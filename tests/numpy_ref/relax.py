"""Slot relaxation (default controller): move a slot that lies inside an obstacle
sideways, across the formation's heading, until the robot fits beside the obstacle.

A slot "inside" means inside the obstacle grown by ``inflate`` (half the robot
width plus a margin), now or ``lookahead`` seconds ahead along the slot's
velocity, so the robot starts moving aside before it reaches the obstacle. The
slot moves along the leader's left axis a, by the smallest shift s that clears
the grown obstacle, to the side the slot already leans to (the sign of
(slot - centroid) . a); a dead-centre slot takes +a. The side, once chosen, is
kept while the slot stays inside, so targets never flip between sides. A slot at
rest (its leader has arrived) moves instead straight out of the grown obstacle, to its
nearest point outside: a goal beside a long wall is then kept a few centimetres off,
not carried sideways along the wall to its end. The tracking error is still measured
from the true slot.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from formation_control import geometry
from numpy_ref.neighbours import neighbour_pairs

Array = NDArray[np.float64]

STILL_SPEED = 0.005
"""m/s: a slot slower than this is at rest (its leader has arrived)."""


def _point_clear(pts: Array, obstacles: geometry.Shapes, grow: float) -> Array:
    """(N, K) clearance of points (N, 2) from obstacles grown by ``grow``, m."""
    n, k = pts.shape[0], len(obstacles)
    ii = np.repeat(np.arange(n), k)
    kk = np.tile(np.arange(k), n)
    c, _, _, _ = geometry.clearance(
        pts[ii][:, None, :], np.zeros(n * k), obstacles.vertices[kk], obstacles.radius[kk] + grow
    )
    return c.reshape(n, k)


def _exit_shift(
    start: Array, axis: Array, obstacles: geometry.Shapes, k: NDArray[np.intp], grow: float
) -> Array:
    """Smallest s >= 0 with start + s axis outside grown obstacle k, per row (R,).

    The set of s inside a convex shape is an interval containing 0, so the exit is
    bracketed by a coarse grid of 48 samples and refined by a second grid of 48
    (resolution about span / 2300, sub-millimetre here), two vectorised calls.
    """
    rad = obstacles.radius[k] + grow
    b = obstacles.bounds()[k]
    span = np.hypot(b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]) + 2.0 * grow + 1e-3
    lo = np.zeros(len(k))
    step = span
    for _ in range(2):
        m = 48
        frac = np.arange(1, m + 1) / m
        s = lo[:, None] + step[:, None] * frac[None, :]  # (R, m)
        pts = start[:, None, :] + s[..., None] * axis[:, None, :]
        r = len(k)
        c, _, _, _ = geometry.clearance(
            pts.reshape(-1, 1, 2),
            np.zeros(r * m),
            np.repeat(obstacles.vertices[k], m, axis=0),
            np.repeat(rad, m),
        )
        outside = c.reshape(r, m) >= 0
        first = np.where(outside.any(axis=1), np.argmax(outside, axis=1), m - 1)
        step = step / m
        lo = lo + first * step
    return lo + step


def _push_out(pts: Array, obstacles: geometry.Shapes, k: NDArray[np.intp], grow: float) -> Array:
    """Points (R, 2) moved to the nearest point outside grown obstacle k (R,), along its
    outward normal (points outside stay)."""
    c, normal, _, _ = geometry.clearance(
        pts[:, None, :], np.zeros(len(k)), obstacles.vertices[k], obstacles.radius[k] + grow
    )
    return pts - np.minimum(c, 0.0)[:, None] * normal


def relax_slots(
    slot_xy: Array,
    slot_vel: Array,
    heading: Array,
    obstacles: geometry.Shapes,
    inflate: float,
    lookahead: float,
    side: NDArray[np.int8],
    spacing: float = 0.0,
    rest_slack: float = 0.0,
) -> tuple[Array, NDArray[np.int8]]:
    """Relaxed slots (N, 2) and the kept sides (N,) int8 (0 where no relaxation).

    slot_xy, slot_vel (N, 2); heading (N,) formation heading, rad; inflate (m) and
    lookahead (s) as in the module docstring; side (N,) the sides kept from last tick;
    spacing (m): relaxed slots are then kept this far apart (see :func:`space_out`);
    rest_slack (m): a slot at rest (slower than STILL_SPEED) grows the obstacles by
    inflate + rest_slack instead.
    """
    n = slot_xy.shape[0]
    if len(obstacles) == 0 or n == 0:
        return slot_xy, np.zeros(n, dtype=np.int8)
    lat = np.stack([-np.sin(heading), np.cos(heading)], axis=1)
    ahead = slot_xy + lookahead * slot_vel
    at_rest = np.linalg.norm(slot_vel, axis=1) < STILL_SPEED
    both = _point_clear(np.concatenate([slot_xy, ahead]), obstacles, inflate)
    if rest_slack and np.any(at_rest):
        rest_both = _point_clear(np.concatenate([slot_xy, ahead]), obstacles, inflate + rest_slack)
        both = np.where(np.concatenate([at_rest, at_rest])[:, None], rest_both, both)
    c_now, c_ahead = both[:n], both[n:]
    depth = np.minimum(c_now, c_ahead)
    k = np.argmin(depth, axis=1)
    rows = np.arange(n)
    inside = depth[rows, k] < 0
    if not np.any(inside):
        return slot_xy, np.zeros(n, dtype=np.int8)
    lean = np.einsum("ij,ij->i", slot_xy - obstacles.centroid[k], lat)
    fresh = np.where(np.abs(lean) < 0.02, 1, np.sign(lean)).astype(np.int8)
    new_side = np.where(side != 0, side, fresh).astype(np.int8)
    new_side = np.where(inside, new_side, 0).astype(np.int8)
    idx = np.flatnonzero(inside)
    axis = lat[idx] * new_side[idx, None].astype(np.float64)
    kk = k[idx]
    shift = np.zeros(len(idx))
    for pts, clear in ((slot_xy[idx], c_now[idx, kk]), (ahead[idx], c_ahead[idx, kk])):
        s = np.where(clear < 0, _exit_shift(pts, axis, obstacles, kk, inflate), 0.0)
        shift = np.maximum(shift, s)  # only moving slots take it: their grow is inflate
    out = slot_xy.copy()
    out[idx] += shift[:, None] * axis
    still = at_rest[idx]
    if np.any(still):
        rest = idx[still]
        out[rest] = _push_out(slot_xy[rest], obstacles, kk[still], inflate + rest_slack)
    return space_out(out, heading, inside, spacing), new_side


def space_out(
    slot_xy: Array, heading: Array, moved: NDArray[np.bool_], spacing: float, passes: int = 2
) -> Array:
    """Keep relaxed slots at least ``spacing`` (m) apart: the rear slot of a close pair
    (rear along its own heading) slides back along the heading; the front one keeps
    its place. Only pairs with at least one relaxed slot (``moved`` (N,)) are touched,
    so an unrelaxed formation is never reshaped. slot_xy (N, 2), heading (N,)."""
    out = slot_xy.copy()
    if spacing <= 0:
        return out
    h = np.stack([np.cos(heading), np.sin(heading)], axis=1)
    for _ in range(passes):
        i, j = neighbour_pairs(out, spacing)
        keep = moved[i] | moved[j]
        i, j = i[keep], j[keep]
        if len(i) == 0:
            break
        ahead = np.einsum("ij,ij->i", out[i] - out[j], h[i]) >= 0  # i in front of j
        front = np.where(ahead, i, j)
        rear = np.where(ahead, j, i)
        w = out[rear] - out[front]
        hr = h[rear]
        wh = np.einsum("ij,ij->i", w, hr)
        ww = np.einsum("ij,ij->i", w, w)
        s = wh + np.sqrt(np.maximum(wh**2 + spacing**2 - ww, 0.0))
        shift = np.zeros(out.shape[0])
        np.maximum.at(shift, rear, np.maximum(s, 0.0))
        out -= shift[:, None] * h
    return out


def approach_offset(prev: Array, want: Array, rate: float, dt: float) -> tuple[Array, Array]:
    """Move relaxation offsets (N, 2) from ``prev`` towards ``want`` by at most rate * dt
    (rate m/s); returns the new offsets and their velocity (N, 2), m/s, which the
    attraction feeds forward with the slot's own."""
    delta = want - prev
    dn = np.linalg.norm(delta, axis=1)
    delta = delta * np.minimum(1.0, rate * dt / np.maximum(dn, 1e-12))[:, None]
    return prev + delta, delta / dt
