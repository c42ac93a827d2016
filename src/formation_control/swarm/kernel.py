"""The fused compiled step: eqs. 1-10 and 5-8 for every robot in one numba call.

``forces_and_commands`` bins the robots (:mod:`.cells`), walks every neighbour pair once
(eq. 2, Newton's third law), then for each robot computes eq. 1, eq. 10, eq. 4, eq. 9's
detection, eqs. 5-6 and eqs. 7-8 with the wheel limits, and writes the deadlock window
(a ring buffer, in place). Robots that draw a fresh eq. 9 disturbance this tick are
flagged; the caller draws their angles from its numpy Generator exactly as
:class:`formation_control.control.fleet.FleetController` does, and ``redo_drawn`` recomputes
those robots' total force and commands. Every formula is the one of
``numpy_ref.forces``, ``numpy_ref.conflict`` and
``numpy_ref.dynamics``, written per robot (one function per equation) in
:mod:`formation_control.laws` and imported from there.

Parameters travel as one float64 vector (indices below) and one int64 flag vector.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.laws.attraction import attraction_paper_robot, attraction_pd_robot
from formation_control.laws.conflict import deadlocked, repulsion_feedback_robot
from formation_control.laws.dynamics import force_to_velocity_robot, wheel_command_robot
from formation_control.laws.neighbours import formation_rest_length, neighbour_magnitude
from formation_control.laws.resultant import finite_or_zero
from formation_control.swarm.cells import cell_sort, scene_grids
from formation_control.swarm.plant import arc_motion, drive
from formation_control.swarm.simd import LANES, SIMD_COMPACTION, compact_lanes

Array = NDArray[np.float64]
Index = NDArray[np.intp]

# indices into the parameter vector ``prm``
(
    K_I1,
    K_I2,
    K_MU,
    K_RHO,
    K_L,
    K_P,
    K_DT,
    K_MASS,
    K_LEVER,
    K_INERTIA,
    K_TAU,
    K_KP,
    K_AWAY,
    K_FORCE_EPS,
    K_PROGRESS_EPS,
    K_HOLD,
    K_DAMPING,
    K_ATT_LIMIT,
    K_WHEEL_BASE,
    K_SPEED_MAX,
    K_WHEEL_MAX,
    K_ACCEL_MAX,
    K_DIVISIONS,
    K_AXLE,
) = range(24)
N_PRM = 24
# indices into the flag vector ``flags``
F_PD, F_FEEDFORWARD, F_EXACT, F_REST, F_REP_ONLY = range(5)
N_FLAGS = 5

_EPS = 1e-12

WS_FLOAT = 14
"""Rows of the float workspace: x, y, cos, sin, velocity x, y (input order), then the
sorted copies x, y, vx, vy, offset x, y, slot x, y."""
WS_INT = 5
"""Rows of the integer workspace: sorted group, perm, rank, key, hit (N + 1 each)."""
PAIR_ROWS = 7
"""Rows of the pair scratch of one robot's candidates: d_ab x, y, (v_a - v_b) . d_ab,
magnitude, force x, y, rest length (N + 1 each)."""


def workspace(n: int) -> tuple[Array, Index, Array, Array, Array]:
    """Scratch arrays of :func:`forces_and_commands` for n robots (allocated once and
    reused, so a large fleet does not page-fault fresh temporaries every tick), and the
    heading memo (3, N): the headings the plant returned last (NaN where none) with
    their cosines and sines."""
    return (
        np.zeros((WS_FLOAT, n)),
        np.zeros((WS_INT, n + 1), np.intp),
        np.zeros((n, 4)),
        np.zeros((PAIR_ROWS, n + 1)),
        np.full((3, n), np.nan),
    )


# --- the laws' per-robot functions with their parameters read from ``prm`` -------------
@njit(cache=True, error_model="numpy", inline="always")
def _velocity(
    fx: float, fy: float, c: float, s: float, v: float, w: float, prm: Array, exact: bool
) -> tuple[float, float]:
    """Eqs. 5-6 for one robot (:func:`formation_control.laws.dynamics.force_to_velocity_robot`)."""
    return force_to_velocity_robot(
        fx,
        fy,
        c,
        s,
        v,
        w,
        prm[K_MASS],
        prm[K_INERTIA],
        prm[K_LEVER],
        prm[K_DT],
        exact,
        prm[K_DAMPING],
    )


@njit(cache=True, error_model="numpy", inline="always")
def _command(
    v: float, w: float, prev_left: float, prev_right: float, prm: Array
) -> tuple[float, float, float, float]:
    """Eqs. 7-8 and the limits for one robot
    (:func:`formation_control.laws.dynamics.wheel_command_robot`): (left, right, v, omega)."""
    return wheel_command_robot(
        v,
        w,
        prev_left,
        prev_right,
        prm[K_SPEED_MAX],
        prm[K_WHEEL_MAX],
        prm[K_ACCEL_MAX],
        prm[K_WHEEL_BASE],
        prm[K_DT],
    )


# --- the fused step ---------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def _pair_forces(
    sx: Array,
    sy: Array,
    svx: Array,
    svy: Array,
    sgrp: Index,
    sox: Array,
    soy: Array,
    sslx: Array,
    ssly: Array,
    sid: Index,
    start: Index,
    nx: Index,
    ny: Index,
    reach: Index,
    base: Index,
    prm: Array,
    flags: NDArray[np.int64],
    hit: Index,
    buf: Array,
    f: Array,
) -> None:
    """Eq. 2 over every pair closer than P, each once, in sorted order (robots of one
    grid row are contiguous, :mod:`formation_control.swarm.cells`). Adds the force on a
    (+f) and b (-f) into f[:, 0:2] (N, 4) and its pushing part (eq. 10's F^ip) into
    f[:, 2:4].

    Per robot a, in three passes over scratch rows of ``buf`` (PAIR_ROWS, N + 1) and
    ``hit`` (N + 1,): (1) its candidates (contiguous sorted ranges: the rest of its row
    up to ``reach`` cells to the right, then ``reach`` rows above) are compacted without
    a branch into those closer than P, with d_ab and (v_a - v_b) . d_ab; (2) the pair
    magnitudes over that contiguous list (a loop LLVM vectorises: square roots and
    divisions several pairs at a time); (3) the forces are added to both robots. The unit
    vector is d_ab * (1 / |d_ab|) and the closing speed ((v_a - v_b) . d_ab) / |d_ab|:
    both differ from numpy's d_ab / |d_ab| and (v_a - v_b) . u by an ulp or so."""
    p2 = prm[K_P] * prm[K_P]
    I2, rho, L = prm[K_I2], prm[K_RHO], prm[K_L]
    rest_by_slot = flags[F_REST] != 0
    rep_only = flags[F_REP_ONLY] != 0
    bdx, bdy, bdv, bmag, bfx, bfy, brest = (
        buf[0],
        buf[1],
        buf[2],
        buf[3],
        buf[4],
        buf[5],
        buf[6],
    )
    # unsigned indices: numba then emits no negative-index wraparound
    hitu = hit.view(np.uint64)
    fx_out, fy_out, rx_out, ry_out = f[:, 0], f[:, 1], f[:, 2], f[:, 3]
    one, zero = np.uint64(1), np.uint64(0)
    for s in range(nx.shape[0]):
        w, h, r = nx[s], ny[s], reach[s]
        for cy in range(h):
            rows = min(r, h - 1 - cy)  # grid rows above within reach
            for cx in range(w):
                row0 = base[s] + cy * w  # first cell of this grid row
                c = row0 + cx
                lo_x, hi_x = max(cx - r, 0), min(cx + r, w - 1)
                for a in range(start[c], start[c + 1]):
                    xa, ya, vxa, vya = sx[a], sy[a], svx[a], svy[a]
                    # (1) candidates closer than P, compacted without a branch
                    k = zero
                    ks = 0
                    for t in range(rows + 1):
                        if t == 0:  # own row: after a, up to r cells to the right
                            lo, hi = a + 1, start[row0 + hi_x + 1]
                        else:  # row t above, r cells either side
                            lo, hi = start[row0 + t * w + lo_x], start[row0 + t * w + hi_x + 1]
                        if SIMD_COMPACTION:  # LANES at a time (same values, same order)
                            for j in range(lo, hi, LANES):
                                ks += compact_lanes(  # type: ignore[call-arg]
                                    sx, sy, svx, svy, j, hi - j, xa, ya, vxa, vya, p2,
                                    bdx, bdy, bdv, hit, ks,
                                )  # fmt: skip
                            continue
                        xs, ys, vxs, vys = sx[lo:hi], sy[lo:hi], svx[lo:hi], svy[lo:hi]
                        for j in range(hi - lo):
                            dx = xs[j] - xa
                            dy = ys[j] - ya
                            hitu[k] = lo + j
                            bdx[k] = dx
                            bdy[k] = dy
                            bdv[k] = (vxa - vxs[j]) * dx + (vya - vys[j]) * dy
                            k += one if dx * dx + dy * dy < p2 else zero
                    m = ks if SIMD_COMPACTION else int(k)
                    if rest_by_slot:
                        for q in range(m):
                            b = hitu[q]
                            brest[q] = formation_rest_length(
                                sgrp[a] == sgrp[b],
                                sox[a] - sox[b],
                                soy[a] - soy[b],
                                sslx[a] - sslx[b],
                                ssly[a] - ssly[b],
                                L,
                            )
                    else:
                        brest[:m] = L
                    # (2) magnitudes, over contiguous rows (vectorised)
                    coincident = 0
                    for q in range(m):
                        dx, dy = bdx[q], bdy[q]
                        d = math.sqrt(dx * dx + dy * dy)
                        inv = 1.0 / d
                        mag = neighbour_magnitude(d, bdv[q] * inv, brest[q], I2, rho, rep_only)
                        coincident += not d > _EPS
                        bmag[q] = mag
                        bfx[q] = mag * (dx * inv)
                        bfy[q] = mag * (dy * inv)
                    if coincident:  # (1, 0) from the lower robot index
                        ida = sid[a]
                        for q in range(m):
                            dx, dy = bdx[q], bdy[q]
                            d = math.sqrt(dx * dx + dy * dy)
                            if not d > _EPS:
                                b = hitu[q]
                                ux = 1.0 if ida < sid[b] else -1.0
                                closing = (vxa - svx[b]) * ux
                                mag = neighbour_magnitude(d, closing, brest[q], I2, rho, rep_only)
                                bmag[q] = mag
                                bfx[q] = mag * ux
                                bfy[q] = 0.0
                    # (3) both ends; a's sums in two chains (even and odd pairs)
                    fax = fay = gax = gay = rax = ray = 0.0
                    for p in range(m // 2):
                        q = 2 * p
                        b, b1 = hitu[q], hitu[q + 1]
                        fx, fy, gx, gy = bfx[q], bfy[q], bfx[q + 1], bfy[q + 1]
                        fax += fx
                        fay += fy
                        gax += gx
                        gay += gy
                        fx_out[b] -= fx
                        fy_out[b] -= fy
                        fx_out[b1] -= gx
                        fy_out[b1] -= gy
                        if bmag[q] < 0.0:
                            rax += fx
                            ray += fy
                            rx_out[b] -= fx
                            ry_out[b] -= fy
                        if bmag[q + 1] < 0.0:
                            rax += gx
                            ray += gy
                            rx_out[b1] -= gx
                            ry_out[b1] -= gy
                    if m & 1:
                        q = m - 1
                        b = hitu[q]
                        fx, fy = bfx[q], bfy[q]
                        fax += fx
                        fay += fy
                        fx_out[b] -= fx
                        fy_out[b] -= fy
                        if bmag[q] < 0.0:
                            rax += fx
                            ray += fy
                            rx_out[b] -= fx
                            ry_out[b] -= fy
                    fx_out[a] += fax + gax
                    fy_out[a] += fay + gay
                    rx_out[a] += rax
                    ry_out[a] += ray


@njit(cache=True, error_model="numpy")
def forces_and_commands(
    xy: Array,
    theta: Array,
    v: Array,
    omega: Array,
    slot_xy: Array,
    slot_vel: Array,
    slot_acc: Array,
    offsets: Array,
    group: Index,
    scene: Index,
    n_scene: int,
    f_obs: Array,
    mem_v: Array,
    mem_omega: Array,
    mem_left: Array,
    mem_right: Array,
    rep_prev: Array,
    history: Array,
    head: int,
    window_full: bool,
    dist_prev: Array,
    hold_prev: Array,
    stuck_prev: NDArray[np.bool_],
    prm: Array,
    flags: NDArray[np.int64],
    wsf: Array,
    wsi: Index,
    wsp: Array,
    wsb: Array,
    memo: Array,
    exec_left: Array,
    exec_right: Array,
) -> tuple[int, Array, Array, NDArray[np.bool_], Array, Array]:
    """One control tick for N robots (see the module docstring).

    Inputs: measured pose xy (N, 2), theta (N,), v, omega (N,); slots xy / vel / acc
    (N, 2); offsets (N, 2) and group (N,) (rest lengths); scene (N,) in [0, n_scene);
    f_obs (N, 2) eq. 3 force computed outside (zeros without obstacles); the memory
    arrays of :class:`formation_control.control.memory.ControllerMemory`; history (W, N, 2)
    is read at ``head`` and overwritten there with xy (the ring buffer). Workspace
    (reused from tick to tick, see :func:`workspace`): wsf (WS_FLOAT, N), wsi
    (WS_INT, N + 1), wsp (N, 4), wsb (PAIR_ROWS, N + 1); memo (3, N) the heading memo
    (a heading equal to one the plant returned takes its cosine and sine from there,
    bit for bit those of ``math.cos`` / ``math.sin``; the plant refreshes it). With
    exec_left / exec_right
    (N,) (the wheel speeds the drivers executed last tick) the ideal plant is stepped
    too, each robot right after its command (measured pose = true pose); with (0,)
    arrays it is not.

    Returns (draws, forces, commands, flags, plant_xy, plant): draws = robots drawing a
    fresh eq. 9 disturbance (-1 if a position is not finite); forces (7, N, 2) =
    attraction, neighbour, F^ip (the new rep_prev), feedback, base resultant (before
    eq. 9), disturbance, total; commands (5, N) = hold, left, right, v, omega; flags
    (4, N) = stuck, new deadlock, feedback active, draws; plant_xy (N, 2) the new
    positions and plant (5, N) = theta, v, omega, executed left, right (both with 0 rows
    of robots without the plant). Blocks, so that few arrays cross into Python.
    """
    n = xy.shape[0]
    forces = np.empty((7, n, 2))
    commands = np.empty((5, n))
    masks = np.empty((4, n), np.bool_)
    att, nb, rep, fb, bs, dist, total = (
        forces[0],
        forces[1],
        forces[2],
        forces[3],
        forces[4],
        forces[5],
        forces[6],
    )
    hold_out, left_out, right_out, v_out, w_out = (
        commands[0],
        commands[1],
        commands[2],
        commands[3],
        commands[4],
    )
    stuck_out, new_out, active_out, draw_out = masks[0], masks[1], masks[2], masks[3]
    m = n if exec_left.shape[0] == n else 0
    plant_xy = np.empty((m, 2))
    plant = np.empty((5, m))

    x, y, cos_t, sin_t, vel_x, vel_y = wsf[0], wsf[1], wsf[2], wsf[3], wsf[4], wsf[5]
    sx, sy, svx, svy, sox, soy, sslx, ssly = (
        wsf[6],
        wsf[7],
        wsf[8],
        wsf[9],
        wsf[10],
        wsf[11],
        wsf[12],
        wsf[13],
    )
    sgrp, perm, rank, key, hit = wsi[0], wsi[1], wsi[2], wsi[3], wsi[4]
    for i in range(n):
        x[i], y[i] = xy[i, 0], xy[i, 1]
    divisions = int(prm[K_DIVISIONS])
    x0, y0, cell, nx, ny, reach, base, finite = scene_grids(
        x, y, scene, n_scene, prm[K_P], divisions
    )
    if not finite:
        return -1, forces, commands, masks, plant_xy, plant
    start = cell_sort(x, y, scene, x0, y0, cell, nx, ny, base, key, perm, rank)
    lever = prm[K_LEVER]
    # robot velocities (body centre) in input order, and the sorted copies
    memo_th, memo_c, memo_s = memo[0], memo[1], memo[2]
    for i in range(n):
        th = theta[i]
        if th == memo_th[i]:
            c, s = memo_c[i], memo_s[i]
        else:
            c, s = math.cos(th), math.sin(th)
        cos_t[i], sin_t[i] = c, s
        lw = lever * omega[i]
        vel_x[i] = v[i] * c + lw * -s
        vel_y[i] = v[i] * s + lw * c
    rest_by_slot = flags[F_REST] != 0
    for k in range(n):
        i = perm[k]
        sx[k], sy[k] = x[i], y[i]
        svx[k], svy[k] = vel_x[i], vel_y[i]
        if rest_by_slot:  # only the formation rest lengths read these
            sgrp[k] = group[i]
            sox[k], soy[k] = offsets[i, 0], offsets[i, 1]
            sslx[k], ssly[k] = slot_xy[i, 0], slot_xy[i, 1]
    wsp[:] = 0.0
    _pair_forces(
        sx,
        sy,
        svx,
        svy,
        sgrp,
        sox,
        soy,
        sslx,
        ssly,
        perm,
        start,
        nx,
        ny,
        reach,
        base,
        prm,
        flags,
        hit,
        wsb,
        wsp,
    )

    I1, mu, mass, dt = prm[K_I1], prm[K_MU], prm[K_MASS], prm[K_DT]
    pd = flags[F_PD] != 0
    ff = flags[F_FEEDFORWARD] != 0
    exact = flags[F_EXACT] != 0
    draws = 0
    for i in range(n):
        r = rank[i]
        xi, yi = x[i], y[i]
        dx, dy = slot_xy[i, 0] - xi, slot_xy[i, 1] - yi
        if pd:
            ax, ay = (slot_acc[i, 0], slot_acc[i, 1]) if ff else (0.0, 0.0)
            fax, fay = attraction_pd_robot(
                dx,
                dy,
                vel_x[i],
                vel_y[i],
                slot_vel[i, 0],
                slot_vel[i, 1],
                ax,
                ay,
                I1,
                mu,
                mass,
                prm[K_ATT_LIMIT],
            )
        else:
            fax, fay = attraction_paper_robot(
                dx, dy, vel_x[i], vel_y[i], slot_vel[i, 0], slot_vel[i, 1], I1, mu
            )
        nbx, nby = wsp[r, 0], wsp[r, 1]
        rpx = f_obs[i, 0] + wsp[r, 2]
        rpy = f_obs[i, 1] + wsp[r, 3]
        fbx, fby, active = repulsion_feedback_robot(
            rpx, rpy, rep_prev[i, 0], rep_prev[i, 1], prm[K_KP]
        )
        bx = finite_or_zero(fax + nbx + f_obs[i, 0] + fbx)
        by = finite_or_zero(fay + nby + f_obs[i, 1] + fby)
        # eq. 9: progress over the window, then the window row is replaced by xy
        hx, hy = xi - history[head, i, 0], yi - history[head, i, 1]
        history[head, i, 0], history[head, i, 1] = xi, yi
        stuck = deadlocked(
            math.sqrt(bx * bx + by * by),
            math.sqrt(dx * dx + dy * dy),
            math.sqrt(hx * hx + hy * hy),
            window_full,
            prm[K_AWAY],
            prm[K_FORCE_EPS],
            prm[K_PROGRESS_EPS],
        )
        hold = max(hold_prev[i] - dt, 0.0)
        draw = stuck and hold <= 0.0
        if hold > 0:
            ddx, ddy = dist_prev[i, 0], dist_prev[i, 1]
        else:
            ddx, ddy = 0.0, 0.0
        draws += draw
        tx = finite_or_zero(bx + ddx)
        ty = finite_or_zero(by + ddy)
        vn, wn = _velocity(tx, ty, cos_t[i], sin_t[i], mem_v[i], mem_omega[i], prm, exact)
        left, right, vc, wc = _command(vn, wn, mem_left[i], mem_right[i], prm)
        att[i, 0], att[i, 1] = fax, fay
        nb[i, 0], nb[i, 1] = nbx, nby
        rep[i, 0], rep[i, 1] = rpx, rpy
        fb[i, 0], fb[i, 1] = fbx, fby
        bs[i, 0], bs[i, 1] = bx, by
        dist[i, 0], dist[i, 1] = ddx, ddy
        total[i, 0], total[i, 1] = tx, ty
        hold_out[i] = hold
        left_out[i], right_out[i], v_out[i], w_out[i] = left, right, vc, wc
        stuck_out[i] = stuck
        new_out[i] = stuck and not stuck_prev[i]
        active_out[i] = active
        draw_out[i] = draw
        if m:
            _drive_and_move(
                i,
                left,
                right,
                x,
                y,
                cos_t[i],
                sin_t[i],
                theta,
                exec_left,
                exec_right,
                prm,
                plant_xy,
                plant,
                memo,
            )
    return draws, forces, commands, masks, plant_xy, plant


@njit(cache=True, error_model="numpy")
def redo_drawn(
    who: Index,
    angle: Array,
    theta: Array,
    mem_v: Array,
    mem_omega: Array,
    mem_left: Array,
    mem_right: Array,
    prm: Array,
    flags: NDArray[np.int64],
    base: Array,
    dist: Array,
    total: Array,
    commands: Array,
    xy: Array,
    exec_left: Array,
    exec_right: Array,
    plant_xy: Array,
    plant: Array,
    memo: Array,
) -> None:
    """Eq. 9 for the robots ``who`` (M,) that drew: disturbance tau (cos a, sin a) with
    a = angle[i] (rad, indexed by robot), held for ``conflict.hold``; their
    disturbance, total force and commands (eqs. 4-8) are rewritten in place in the
    outputs of :func:`forces_and_commands` (base, dist, total (N, 2); commands), and so
    is their plant step when ``plant`` is not empty (xy (N, 2) the pose before it; memo
    the heading memo of :func:`forces_and_commands`)."""
    tau = prm[K_TAU]
    exact = flags[F_EXACT] != 0
    hold_out, left_out, right_out, v_out, w_out = (
        commands[0],
        commands[1],
        commands[2],
        commands[3],
        commands[4],
    )
    for k in range(who.shape[0]):
        i = who[k]
        ddx, ddy = tau * math.cos(angle[i]), tau * math.sin(angle[i])
        tx = finite_or_zero(base[i, 0] + ddx)
        ty = finite_or_zero(base[i, 1] + ddy)
        c, s = math.cos(theta[i]), math.sin(theta[i])
        vn, wn = _velocity(tx, ty, c, s, mem_v[i], mem_omega[i], prm, exact)
        left, right, vc, wc = _command(vn, wn, mem_left[i], mem_right[i], prm)
        dist[i, 0], dist[i, 1] = ddx, ddy
        total[i, 0], total[i, 1] = tx, ty
        hold_out[i] = prm[K_HOLD]
        left_out[i], right_out[i], v_out[i], w_out[i] = left, right, vc, wc
        if plant_xy.shape[0]:
            _drive_and_move(
                i,
                left,
                right,
                xy[:, 0],
                xy[:, 1],
                c,
                s,
                theta,
                exec_left,
                exec_right,
                prm,
                plant_xy,
                plant,
                memo,
            )


@njit(cache=True, error_model="numpy", inline="always")
def _drive_and_move(
    i: int,
    left_cmd: float,
    right_cmd: float,
    x: Array,
    y: Array,
    c0: float,
    s0: float,
    theta: Array,
    exec_left: Array,
    exec_right: Array,
    prm: Array,
    plant_xy: Array,
    plant: Array,
    memo: Array,
) -> None:
    """The ideal plant for robot i (:func:`formation_control.swarm.plant.plant_step`):
    drivers, eqs. 7-8, exact arc; writes row i of ``plant`` and of the heading memo
    (NaN where the new heading was wrapped, so its cosine is not the one computed)."""
    dt = prm[K_DT]
    left, right, v, w = drive(
        left_cmd,
        right_cmd,
        exec_left[i],
        exec_right[i],
        prm[K_ACCEL_MAX] * dt,
        prm[K_WHEEL_MAX],
        prm[K_WHEEL_BASE],
    )
    x1, y1, th1, c1, s1 = arc_motion(x[i], y[i], c0, s0, theta[i], v, w, dt, prm[K_AXLE])
    memo[0, i] = th1 if th1 == theta[i] + w * dt else np.nan
    memo[1, i], memo[2, i] = c1, s1
    plant_xy[i, 0], plant_xy[i, 1] = x1, y1
    plant[0, i], plant[1, i], plant[2, i], plant[3, i], plant[4, i] = th1, v, w, left, right
