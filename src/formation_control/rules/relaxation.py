"""Slot relaxation, compiled: slots inside an obstacle move aside (in motion) or out (at
rest), relaxed slots keep apart, and the offsets approach their targets at a bounded rate.

Mirrors ``numpy_ref.relax`` (``relax_slots``, ``space_out``,
``approach_offset`` and the private ``_point_clear``, ``_exit_shift``, ``_push_out``) and
the composition ``FleetController._relax``; see ``numpy_ref.relax`` for the
rule. Point-to-obstacle clearances run the compiled distance of
:mod:`formation_control.geometry.kernels` (its row kernel ``clearance_row``), as
``geometry.clearance`` does for numpy, so both agree to the last bit. Obstacles arrive as
``verts (K, V, 2)``, ``radius (K,)`` and ``centroid (K, 2)`` (``geometry.Shapes``
fields); lengths m, speeds m/s, angles rad.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.geometry.kernels import clearance_row
from formation_control.rules.contacts import enclosing_disc

Array = NDArray[np.float64]
Int8 = NDArray[np.int8]

__all__ = [
    "approach_offset",
    "exit_shift",
    "point_clear",
    "relax",
    "relax_slots",
    "space_out",
]

STILL_SPEED = 0.005
"""relax.STILL_SPEED: m/s, a slot slower than this is at rest (its leader has arrived)."""

EXIT_SAMPLES = 48
"""Samples per grid of the exit search (relax._exit_shift: two grids of 48)."""


@njit(cache=True, error_model="numpy", inline="always")
def point_clear(
    pt: Array, x: float, y: float, verts: Array, radius: float, grow: float
) -> tuple[float, float, float]:
    """Clearance (m) of the point (x, y) from one obstacle (core ``verts`` (V, 2), radius
    m) grown by ``grow`` m, and the unit normal from the obstacle towards the point, as
    one entry of relax._point_clear. ``pt`` (1, 2) is scratch space (overwritten)."""
    pt[0, 0] = x
    pt[0, 1] = y
    c, nx, ny, _, _, _, _ = clearance_row(pt, 0.0, verts, radius + grow)
    return c, nx, ny


@njit(cache=True, error_model="numpy")
def exit_shift(
    pt: Array,
    sx: float,
    sy: float,
    ax: float,
    ay: float,
    verts: Array,
    radius: float,
    grow: float,
) -> float:
    """Smallest s >= 0 (m) with (sx, sy) + s (ax, ay) outside one obstacle grown by
    ``grow`` (relax._exit_shift): the interval of s inside a convex shape contains 0, so
    the exit is bracketed on a grid of EXIT_SAMPLES over the obstacle's bounding-box
    diagonal (+ 2 grow + 1 mm) and refined on a second grid; returns the upper end of the
    bracketing sample interval (the last sample when none is outside). ``pt`` (1, 2)
    scratch space."""
    nv = verts.shape[0]
    xlo = verts[0, 0]
    ylo = verts[0, 1]
    xhi = xlo
    yhi = ylo
    for v in range(1, nv):
        xlo = min(xlo, verts[v, 0])
        ylo = min(ylo, verts[v, 1])
        xhi = max(xhi, verts[v, 0])
        yhi = max(yhi, verts[v, 1])
    span = (
        math.hypot((xhi + radius) - (xlo - radius), (yhi + radius) - (ylo - radius))
        + 2.0 * grow
        + 1e-3
    )
    m = EXIT_SAMPLES
    lo = 0.0
    step = span
    for _ in range(2):
        first = m - 1
        for q in range(m):
            s = lo + step * ((q + 1) / m)
            c, _, _ = point_clear(pt, sx + s * ax, sy + s * ay, verts, radius, grow)
            if c >= 0:
                first = q
                break
        step = step / m
        lo = lo + first * step
    return lo + step


@njit(cache=True, error_model="numpy")
def space_out(
    slot_xy: Array, heading: Array, moved: NDArray[np.bool_], spacing: float, passes: int
) -> Array:
    """Relaxed slots kept at least ``spacing`` m apart (relax.space_out): of each pair
    (i < j) closer than spacing with a relaxed slot (``moved`` (N,)), the rear one (along
    i's heading; i is in front when (x_i - x_j) . h_i >= 0) slides back along its heading
    by the largest shift any pair asks of it; ``passes`` rounds (stop early when no pair
    remains). slot_xy (N, 2), heading (N,) rad. Returns a new (N, 2) array.

    Pairs are found through a sort on x (a superset: |dx| <= 1.001 spacing + 1e-9), then
    the exact test of relax.space_out's neighbour search, d^2 < spacing^2.
    """
    out = slot_xy.copy()
    n = out.shape[0]
    if spacing <= 0:
        return out
    hx = np.empty(n)
    hy = np.empty(n)
    for r in range(n):
        hx[r] = math.cos(heading[r])
        hy[r] = math.sin(heading[r])
    s2 = spacing * spacing
    window = 1.001 * spacing + 1e-9
    shift = np.empty(n)
    for _ in range(passes):
        order = np.argsort(out[:, 0])
        xs = out[order, 0]
        shift[:] = 0.0
        found = False
        for a in range(n):
            if not moved[a]:
                continue
            start = np.searchsorted(xs, out[a, 0] - window, side="left")
            stop = np.searchsorted(xs, out[a, 0] + window, side="right")
            for t in range(start, stop):
                b = order[t]
                if b == a or (moved[b] and b < a):
                    continue  # itself, or a pair visited from b
                i = min(a, b)
                j = max(a, b)
                dx = out[i, 0] - out[j, 0]
                dy = out[i, 1] - out[j, 1]
                if not dx * dx + dy * dy < s2:
                    continue
                found = True
                if dx * hx[i] + dy * hy[i] >= 0:  # i in front of j
                    front, rear = i, j
                else:
                    front, rear = j, i
                wx = out[rear, 0] - out[front, 0]
                wy = out[rear, 1] - out[front, 1]
                wh = wx * hx[rear] + wy * hy[rear]
                ww = wx * wx + wy * wy
                s = wh + math.sqrt(max(wh**2 + spacing**2 - ww, 0.0))
                shift[rear] = max(shift[rear], max(s, 0.0))
        if not found:
            break
        for r in range(n):
            out[r, 0] -= shift[r] * hx[r]
            out[r, 1] -= shift[r] * hy[r]
    return out


@njit(cache=True, error_model="numpy")
def relax_slots(
    slot_xy: Array,
    slot_vel: Array,
    heading: Array,
    verts: Array,
    radius: Array,
    centroid: Array,
    inflate: float,
    lookahead: float,
    side: Int8,
    spacing: float,
    rest_slack: float,
) -> tuple[Array, Int8]:
    """Relaxed slots (N, 2) m and the kept sides (N,) int8 (0: not relaxed), as
    relax.relax_slots.

    slot_xy, slot_vel (N, 2) slots and their velocities; heading (N,) the formation's
    heading, rad; verts (K, V, 2), radius (K,), centroid (K, 2) the obstacles; inflate m
    (obstacles grow by it); lookahead s (slots are also tested at slot + lookahead vel);
    side (N,) the sides kept from last tick; spacing m (see :func:`space_out`);
    rest_slack m: a slot at rest grows the obstacles by inflate + rest_slack instead.

    A slot is inside when its depth min(clear now, clear ahead) to its deepest obstacle k
    (first minimum) is < 0. It keeps its side, else takes the sign of
    (slot - centroid_k) . lat (+1 within 0.02 m), and moves along lat times its side by
    the larger exit shift (:func:`exit_shift`) of the two points that are inside; a slot at
    rest (|vel| < STILL_SPEED) moves instead straight out of grown obstacle k. No obstacle,
    no robot or nothing inside: the slots unchanged and zero sides. An obstacle whose
    enclosing disc (:func:`~formation_control.rules.contacts.enclosing_disc`, grown by
    its radius and the growth) holds neither point is not measured: its depth is
    positive, so it can be neither inside nor the deepest of those that are.
    """
    n = slot_xy.shape[0]
    k = verts.shape[0]
    new_side = np.zeros(n, dtype=np.int8)
    if k == 0 or n == 0:
        return slot_xy.copy(), new_side
    pt = np.empty((1, 2))
    out = slot_xy.copy()
    inside = np.zeros(n, dtype=np.bool_)
    disc = np.empty((k, 3))
    for o in range(k):
        disc[o, 0], disc[o, 1], disc[o, 2] = enclosing_disc(verts[o])
    for r in range(n):
        x, y = slot_xy[r, 0], slot_xy[r, 1]
        vx, vy = slot_vel[r, 0], slot_vel[r, 1]
        still = math.sqrt(vx * vx + vy * vy) < STILL_SPEED
        grow = inflate + rest_slack if still else inflate
        fx = x + lookahead * vx
        fy = y + lookahead * vy
        kk = 0
        best = np.inf
        c_now = 0.0
        c_ahead = 0.0
        for o in range(k):
            reach = disc[o, 2] + radius[o] + grow
            far = (x - disc[o, 0]) ** 2 + (y - disc[o, 1]) ** 2 > reach * reach
            if far and (fx - disc[o, 0]) ** 2 + (fy - disc[o, 1]) ** 2 > reach * reach:
                continue
            cn, _, _ = point_clear(pt, x, y, verts[o], radius[o], grow)
            ca, _, _ = point_clear(pt, fx, fy, verts[o], radius[o], grow)
            depth = min(cn, ca)
            if o == 0 or depth < best:
                best = depth
                kk = o
                c_now = cn
                c_ahead = ca
        if not best < 0:
            continue
        inside[r] = True
        lx = -math.sin(heading[r])
        ly = math.cos(heading[r])
        lean = (x - centroid[kk, 0]) * lx + (y - centroid[kk, 1]) * ly
        if side[r] != 0:
            sd = side[r]
        elif abs(lean) < 0.02:
            sd = np.int8(1)
        else:
            sd = np.int8(1) if lean > 0 else np.int8(-1)
        new_side[r] = sd
        ax = lx * float(sd)
        ay = ly * float(sd)
        shift = 0.0
        if c_now < 0:
            shift = max(shift, exit_shift(pt, x, y, ax, ay, verts[kk], radius[kk], grow))
        if c_ahead < 0:
            shift = max(shift, exit_shift(pt, fx, fy, ax, ay, verts[kk], radius[kk], grow))
        if still:  # at rest: straight out
            c, nx, ny = point_clear(pt, x, y, verts[kk], radius[kk], grow)
            c = min(c, 0.0)
            out[r, 0] = x - c * nx
            out[r, 1] = y - c * ny
        else:
            out[r, 0] = x + shift * ax
            out[r, 1] = y + shift * ay
    if not np.any(inside):
        return slot_xy.copy(), new_side
    return space_out(out, heading, inside, spacing, 2), new_side


@njit(cache=True, error_model="numpy")
def approach_offset(prev: Array, want: Array, rate: float, dt: float) -> tuple[Array, Array]:
    """Relaxation offsets (N, 2) m moved from ``prev`` towards ``want`` by at most
    rate dt (rate m/s, dt s), and their velocity (N, 2) m/s (relax.approach_offset). A
    vanishing step (|want - prev| < 1e-12 m) is taken whole."""
    n = prev.shape[0]
    new = np.empty((n, 2))
    vel = np.empty((n, 2))
    for r in range(n):
        dx = want[r, 0] - prev[r, 0]
        dy = want[r, 1] - prev[r, 1]
        dn = math.sqrt(dx * dx + dy * dy)
        f = min(1.0, rate * dt / max(dn, 1e-12))
        dx = dx * f
        dy = dy * f
        new[r, 0] = prev[r, 0] + dx
        new[r, 1] = prev[r, 1] + dy
        vel[r, 0] = dx / dt
        vel[r, 1] = dy / dt
    return new, vel


@njit(cache=True, error_model="numpy")
def relax(
    slot_xy: Array,
    slot_vel: Array,
    heading: Array,
    verts: Array,
    radius: Array,
    centroid: Array,
    inflate: float,
    lookahead: float,
    side: Int8,
    spacing: float,
    offset: Array,
    rate: float,
    dt: float,
    enabled: bool,
    rest_slack: float,
) -> tuple[Array, Array, Int8, Array]:
    """The slots moved aside round obstacles, as FleetController._relax: relaxed slots
    (:func:`relax_slots`), approached by the offset at ``rate`` (:func:`approach_offset`).

    Arguments as :func:`relax_slots` (inflate = half width + relax_margin, spacing =
    2 half diagonal + relax_spacing, rest_slack), plus offset (N, 2) m the previous tick's offsets
    (memory.relax_offset), rate m/s, dt s and ``enabled`` (relax_slots on; with no
    obstacle nothing changes either). Returns slot xy + offset (N, 2), slot vel + offset
    rate (N, 2), the new sides (N,) int8 and offsets (N, 2); disabled: copies of the slots,
    sides and offsets given.
    """
    if not (enabled and verts.shape[0] > 0):
        return slot_xy.copy(), slot_vel.copy(), side.copy(), offset.copy()
    relaxed, new_side = relax_slots(
        slot_xy, slot_vel, heading, verts, radius, centroid, inflate, lookahead, side, spacing,
        rest_slack,
    )  # fmt: skip
    new, vel = approach_offset(offset, relaxed - slot_xy, rate, dt)
    return slot_xy + new, slot_vel + vel, new_side, new
