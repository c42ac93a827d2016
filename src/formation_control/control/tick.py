"""One control tick of one fleet in a single compiled call, its memory packed in a few arrays.

:func:`control_tick` runs :func:`~formation_control.control.step.plan`, eq. 9's fresh
disturbances and :func:`~formation_control.control.step.command`, and writes the new
memory and the tick's diagnostics into arrays the caller allocates (a numba call costs
about 3 us for every array it returns, 0.5 us for every array it takes). The memory
travels between ticks in the same packed layout (:data:`F1_ROWS` and so on), so the
arrays a tick writes are the ones the next tick reads.

Eq. 9's angles come from the caller's ``numpy.random.Generator``, passed into the
compiled call: a tick whose plan wants a fresh draw takes one angle a robot,
``rng.uniform(0, 2 pi, size=N)`` (numba draws exactly numpy's numbers and advances the
caller's Generator), and a tick where nobody draws takes none, so a seed gives the same
run whatever the fleet's size. The batched step
(:mod:`formation_control.control.batch`) passes each scene's Generator.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.control.step import command, plan

Array = NDArray[np.float64]

F1_ROWS = ("v", "omega", "left", "right", "hold", "backoff", "est_theta", "escape")
"""Rows of the packed (8, N) float memory: commands (m/s, rad/s), eq. 9 hold (s), the
knot back-off left (s), the heading estimate (rad) and the wall-pin escape left (s)."""
F2_MEMORY = ("rep_prev", "disturbance", "relax_offset", "est_xy")
"""The first rows of the packed (9, N, 2) array: memory (N, m, m), then :data:`F2_DIAG`."""
F2_DIAG = ("attraction", "neighbour", "obstacle", "feedback", "total")
"""Diagnostic force rows (N) of the packed (9, N, 2) array, after :data:`F2_MEMORY`."""
I8_ROWS = ("side", "relax_side")
"""Rows of the packed (2, N) int8 memory: escape side and relaxation side."""
B_ROWS = ("stuck", "new_deadlocks", "feedback_active", "governed")
"""Rows of the packed (4, N) bool array: the deadlock flag (memory), then diagnostics."""


@njit(cache=True, error_model="numpy")
def disturbance_forces(ang: Array, draw: NDArray[np.bool_], tau: float, out: Array) -> None:
    """Eq. 9: F^y_i = tau (cos a_i, sin a_i) (N) for the robots that draw (draw (N,)),
    from angles ang (N,) rad uniform on [0, 2 pi); writes rows of out (N, 2)."""
    for r in range(draw.shape[0]):
        if draw[r]:
            out[r, 0] = tau * np.cos(ang[r])
            out[r, 1] = tau * np.sin(ang[r])


@njit(cache=True, error_model="numpy")
def control_tick(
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
    mem1: Array,
    mem2: Array,
    mem_i8: NDArray[np.int8],
    mem_b: NDArray[np.bool_],
    assign_prev: NDArray[np.intp],
    history: Array,
    filled: int,
    head: int,
    est_started: bool,
    rng: np.random.Generator,
    pair_buf: NDArray[np.intp],
    pair_at: Array,
    out1: Array,
    out2: Array,
    out_i8: NDArray[np.int8],
    out_b: NDArray[np.bool_],
    out_assign: NDArray[np.intp],
) -> None:
    """One tick for N robots: plan, eq. 9's draws from ``rng``, command.

    Measured state xy_m (N, 2) m, theta_m (N,) rad, v_m (N,) m/s, omega_m (N,) rad/s; slots
    (N, 2) m, m/s, m/s^2 and headings (N,) rad; obstacles verts (K, V, 2) m, radius (K,) m,
    centroid (K, 2) m; the roadmap tables (see
    :func:`~formation_control.rules.detours.detour_targets`); offsets (N, 2) m; group (N,);
    keeps (N,) bool, the robots that keep their slot (robot leaders). Memory in the packed
    layout (mem1 (8, N), mem2 (>= 4, N, 2), mem_i8 (2, N), mem_b (>= 1, N), assign_prev
    (N,), history (W, N, 2) m with ``filled`` rows and ``head`` the next to write), and
    the neighbour list pair_buf, pair_at (:func:`~formation_control.control.pairs.
    listed_pairs`, updated in place; a buf of no column keeps none). Writes
    out1 (8, N), out2 (9, N, 2), out_i8 (2, N), out_b (4, N) and out_assign (N,); the caller
    writes the pose estimate out2[3] into history row ``head``.
    """
    s = cfg[0]
    (
        xy, theta, heading, vel, body, i, j, assign, slot_t, relax_side, relax_offset,
        bi, bj, bclear, bnormal, bpi, bpj, bexact, oc, on, opa,
        f_att, f_nb, f_contact, f_obs, f_bar, f_vortex, f_fb, f_pass, fb_active, side,
        f_rep, base, stuck, hold, draw, disturbance,
    ) = plan(
        cfg, xy_m, theta_m, v_m, omega_m, slot_xy, slot_vel, slot_acc, slot_heading,
        verts, radius, centroid, rm_origin, rm_index, rm_tiles, rm_nodes, rm_dist,
        rm_clearance, offsets, group, keeps, mem2[3], mem1[6], est_started, assign_prev,
        mem_i8[1], mem2[2], mem_i8[0], mem2[0], history, filled, head, mem1[4], mem2[1], pair_buf,
        pair_at,
    )  # fmt: skip
    n = xy.shape[0]
    if draw.any():
        ang = rng.uniform(0.0, 2.0 * np.pi, n)
        disturbance_forces(ang, draw, s.tau, disturbance)
        for r in range(n):
            if draw[r]:
                hold[r] = s.disturbance_hold
    total, left, right, v, omega, governed, left_b, left_e = command(
        cfg, xy, heading, vel, omega_m, body, i, j, slot_t, group,
        bi, bj, bclear, bnormal, bpi, bpj, bexact, verts, radius, oc, on, opa, base, disturbance,
        stuck, draw, mem1[0], mem1[1], mem1[2], mem1[3], mem1[5], mem1[7],
    )  # fmt: skip
    for r in range(n):
        out1[0, r], out1[1, r], out1[2, r], out1[3, r] = v[r], omega[r], left[r], right[r]
        out1[4, r], out1[5, r], out1[6, r] = hold[r], left_b[r], theta[r]
        out1[7, r] = left_e[r]
        out_i8[0, r], out_i8[1, r] = side[r], relax_side[r]
        out_b[0, r], out_b[1, r] = stuck[r], stuck[r] and not mem_b[0, r]
        out_b[2, r], out_b[3, r] = fb_active[r], governed[r]
        out_assign[r] = assign[r]
        for c in range(2):
            out2[0, r, c], out2[1, r, c] = f_rep[r, c], disturbance[r, c]
            out2[2, r, c], out2[3, r, c] = relax_offset[r, c], xy[r, c]
            out2[4, r, c] = f_att[r, c]
            out2[5, r, c] = f_nb[r, c] + f_contact[r, c] + f_pass[r, c]
            out2[6, r, c] = f_obs[r, c] + f_bar[r, c] + f_vortex[r, c]
            out2[7, r, c], out2[8, r, c] = f_fb[r, c], total[r, c]
