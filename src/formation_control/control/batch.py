"""The fleet step for B independent scenes in one compiled call.

The robots of the scenes are concatenated scene after scene: arrays of shape (B, N, ...)
hold scene b's N robots in row b (robot r of scene b is robot b N + r of the
concatenation, scene index b). The compiled loop runs
:func:`~formation_control.control.tick.control_tick` on each scene's rows, so neighbour
pairs never cross scenes, each scene's sums run in the same order as when it runs
alone, and each scene's eq. 9 angles come from its own Generator (``ctrl_rngs[b]``),
drawn exactly as :meth:`~formation_control.control.fleet.FleetController.step` draws
them: N uniform angles on [0, 2 pi) whenever a robot of the scene draws. A batch
therefore gives each scene, bit for bit, what stepping it alone gives.

The memory of the scenes is packed as in :mod:`~formation_control.control.tick`, with a
leading scene axis; :func:`control_scenes` reads ``mem`` and writes ``out`` (two sets of
buffers the caller swaps between ticks) and writes each scene's history row in place.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from formation_control.control.tick import control_tick

Array = NDArray[np.float64]


@njit(cache=True, error_model="numpy")
def control_scenes(
    cfg: np.ndarray,
    xy_m: Array,
    theta_m: Array,
    v_m: Array,
    omega_m: Array,
    slot_xy: Array,
    slot_vel: Array,
    slot_acc: Array,
    slot_heading: Array,
    shapes,  # numba typed List of (verts (K, V, 2), radius (K,), centroid (K, 2)) per scene
    roads,  # numba typed List of the roadmap tables per scene (see FleetController)
    offsets: Array,
    group: NDArray[np.intp],
    keeps: NDArray[np.bool_],
    mem1: Array,
    mem2: Array,
    mem_i8: NDArray[np.int8],
    mem_b: NDArray[np.bool_],
    assign: NDArray[np.intp],
    history: Array,
    filled: int,
    head: int,
    est_started: bool,
    ctrl_rngs,  # numba typed List of numpy Generators, one per scene
    out1: Array,
    out2: Array,
    out_i8: NDArray[np.int8],
    out_b: NDArray[np.bool_],
    out_assign: NDArray[np.intp],
) -> None:
    """One control tick of B scenes of N robots each.

    Measured state xy_m (B, N, 2) m, theta_m, v_m, omega_m (B, N); the slots (N, 2) m, m/s,
    m/s^2 and headings (N,) rad, offsets (N, 2), group (N,) and keeps (N,) bool shared by
    the scenes; the memory mem1 (B, 8, N), mem2 (B, >= 4, N, 2), mem_i8 (B, 2, N), mem_b (B,
    >= 1, N), assign (B, N) and history (B, W, N, 2) m (``filled``, ``head`` and
    ``est_started`` shared: the scenes tick together). Writes out1 (B, 8, N), out2 (B, 9, N,
    2), out_i8 (B, 2, N), out_b (B, 4, N), out_assign (B, N) and history[b, head] (the pose
    estimates).
    """
    no_buf, no_at = np.zeros((2, 0), np.intp), np.zeros((0, 2))  # no neighbour list
    for b in range(xy_m.shape[0]):
        verts, radius, centroid = shapes[b]
        origin, index, tiles, nodes, dist, clearance = roads[b]
        control_tick(
            cfg, xy_m[b], theta_m[b], v_m[b], omega_m[b],
            slot_xy, slot_vel, slot_acc, slot_heading, verts, radius, centroid,
            origin, index, tiles, nodes, dist, clearance, offsets, group, keeps,
            mem1[b], mem2[b], mem_i8[b], mem_b[b], assign[b], history[b],
            filled, head, est_started, ctrl_rngs[b], no_buf, no_at,
            out1[b], out2[b], out_i8[b], out_b[b], out_assign[b],
        )  # fmt: skip
        history[b, head] = out2[b, 3]
