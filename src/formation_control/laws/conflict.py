"""Eqs. 9 and 10 compiled: deadlock detection, and the variable repulsive-force feedback.

Per element: :func:`deadlocked` (eq. 9's detection for one robot) and
:func:`repulsion_feedback_robot` (eq. 10's term for one robot). Fleet level:
:func:`deadlock_mask` and :func:`repulsion_feedback`, mirroring the functions of the same
names in ``numpy_ref.conflict`` (whose module docstring states both rules).

Eq. 9's random draw itself, F^y_i = tau g(i) with g(i) uniform on the unit circle
(``numpy_ref.conflict.random_disturbance``), is deliberately not compiled: the
angles come from the controller's ``numpy.random.Generator`` in Python, so that a compiled
run draws exactly the numbers, in exactly the order, that the numpy controller draws. The
compiled step flags the robots that draw; the caller draws their angles and passes them in.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[np.float64]
Bool = NDArray[np.bool_]


@njit(cache=True, error_model="numpy")
def deadlocked(
    force_norm: float,
    error: float,
    progress: float,
    window_full: bool,
    away: float,
    force_eps: float,
    progress_eps: float,
) -> bool:
    """Eq. 9 detection for one robot: at least ``away`` (m) from its slot (``error``, m)
    and either |F_i| (``force_norm``, N) below ``force_eps`` (N) or, once the window is
    full, ``progress`` (m moved over the window) below ``progress_eps`` (m)."""
    stuck = force_norm < force_eps
    if window_full:
        stuck = stuck or (progress < progress_eps)
    return (error >= away) and stuck


@njit(cache=True, error_model="numpy")
def repulsion_feedback_robot(
    rx: float, ry: float, px: float, py: float, kp: float
) -> tuple[float, float, bool]:
    """Eq. 10 for one robot: kp (F^ip_now - F^ip_prev) where |F^ip| grows.

    (rx, ry) the repulsive part of the resultant now, (px, py) at the previous tick (N);
    kp dimensionless. "Grows" means |F^ip_now|^2 > |F^ip_prev|^2 (1 + 1e-9) + 1e-24 (a
    saturated barrier that merely turns must not switch the feedback on by round-off),
    and kp > 0. Returns (term x, term y, active): the term in N, zero when inactive.
    """
    now2 = rx * rx + ry * ry
    prev2 = px * px + py * py
    if now2 > prev2 * (1.0 + 1e-9) + 1e-24 and kp > 0:
        return kp * (rx - px), kp * (ry - py), True
    return 0.0, 0.0, False


@njit(cache=True, error_model="numpy")
def deadlock_mask(
    force_norm: Array,
    error: Array,
    progress: Array,
    window_full: bool,
    away: float,
    force_eps: float,
    progress_eps: float,
) -> Bool:
    """Eq. 9 detection for the fleet (``numpy_ref.conflict.deadlock_mask``).

    force_norm (N,) N, error (N,) m, progress (N,) m (ignored until ``window_full``);
    away m, force_eps N, progress_eps m. Returns (N,) bool (:func:`deadlocked`).
    """
    n = force_norm.shape[0]
    out = np.empty(n, np.bool_)
    for r in range(n):
        out[r] = deadlocked(
            force_norm[r], error[r], progress[r], window_full, away, force_eps, progress_eps
        )
    return out


@njit(cache=True, error_model="numpy")
def repulsion_feedback(rep_now: Array, rep_prev: Array, kp: float) -> tuple[Array, Bool]:
    """Eq. 10 for the fleet (``numpy_ref.conflict.repulsion_feedback``).

    rep_now, rep_prev (N, 2): F^ip now and at the previous tick, N. Returns the (N, 2)
    term kp (F^ip_now - F^ip_prev) (zero where inactive) and the (N,) bool mask of robots
    where it is active (:func:`repulsion_feedback_robot`).
    """
    n = rep_now.shape[0]
    term = np.empty((n, 2))
    active = np.empty(n, np.bool_)
    for r in range(n):
        term[r, 0], term[r, 1], active[r] = repulsion_feedback_robot(
            rep_now[r, 0], rep_now[r, 1], rep_prev[r, 0], rep_prev[r, 1], kp
        )
    return term, active
