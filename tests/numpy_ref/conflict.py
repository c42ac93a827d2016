"""Eqs. 9 and 10: deadlock escape by random disturbance, and the variable
repulsive-force feedback for decision conflicts. Plus the side choice used by
the default controller's tangential escape.

Deadlock rule (eq. 9), stated: robot i is deadlocked at a tick when it is at
least ``conflict.away`` from its slot AND either its resultant is below
``conflict.force`` ("F_i stays at zero") or it moved less than
``conflict.progress`` over the last ``conflict.window`` seconds (the
``ControllerParams.conflict`` group). A deadlocked robot without an active
disturbance draws one: F^y_i = tau * g(i) with g(i) a unit vector of uniformly random
direction from the controller's explicit ``numpy.random.Generator``; the draw is held
for ``conflict.hold`` seconds.

Feedback rule (eq. 10), stated: let F^ip be the repulsive part of the resultant
(obstacles, plus neighbour terms that push) and F^id the attractive part. If
|F^ip_{t+1}| > |F^ip_t| the repulsion is still growing after the cooperative
control, and F_i = F^ip_{t+1} + F^id_{t+1} + kp (F^ip_{t+1} - F^ip_t).
Sign convention: F^ip points away from what repels, so the added term points
the same way as the *growth* of the repulsion and opposes the approach that
caused it (negative feedback on the shrinking clearance).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Bool = NDArray[np.bool_]


def deadlock_mask(
    force_norm: Array,
    error: Array,
    progress: Array,
    window_full: bool,
    away: float,
    force_eps: float,
    progress_eps: float,
) -> Bool:
    """Eq. 9 detection: (N,) bool, see the module docstring for the rule.

    force_norm (N,) N; error (N,) distance to the slot, m; progress (N,) distance moved
    over the window, m (ignored until ``window_full``).
    """
    stuck = force_norm < force_eps
    if window_full:
        stuck = stuck | (progress < progress_eps)
    return np.asarray((error >= away) & stuck, dtype=np.bool_)


def random_disturbance(n: int, tau: float, rng: np.random.Generator) -> Array:
    """Eq. 9: F^y_i = tau * g(i), g(i) uniform on the unit circle; (n, 2), N."""
    ang = rng.uniform(0.0, 2.0 * np.pi, size=n)
    return tau * np.stack([np.cos(ang), np.sin(ang)], axis=1)


def repulsion_feedback(rep_now: Array, rep_prev: Array, kp: float) -> tuple[Array, Bool]:
    """Eq. 10 feedback term kp (F^ip_{t+1} - F^ip_t) where the repulsion grows.

    rep_now, rep_prev (N, 2), N. Returns the (N, 2) term (zero where |F^ip| did not
    grow by more than a relative 1e-9) and the (N,) mask of robots where it is active.
    """
    now2 = np.einsum("ij,ij->i", rep_now, rep_now)
    prev2 = np.einsum("ij,ij->i", rep_prev, rep_prev)
    # "grows" beyond round-off: a relative 1e-9 on the squared magnitude (a saturated
    # barrier that merely turns must not switch the feedback on by 1e-18 of noise)
    grow = (now2 > prev2 * (1.0 + 1e-9) + 1e-24) & (kp > 0)
    term = np.where(grow[:, None], kp * (rep_now - rep_prev), 0.0)
    return term, grow


def choose_side(
    xy: Array,
    goal_dir: Array,
    centroid: Array,
    normal: Array,
    near: Bool,
    prev: NDArray[np.int8],
    tie: float = 0.02,
) -> NDArray[np.int8]:
    """Side (+1/-1) each robot circulates around its nearest obstacle (default).

    Robot i lies ``lateral = goal_dir x (xy - centroid)`` to the left (> 0) of the line
    through the obstacle's centroid along its way to the slot; it keeps to that side:
    the tangent side * J n (J = +90 degrees, n the obstacle normal) must point towards
    it. When |lateral| < ``tie`` (m) the robot is dead centre and takes +1 (a fixed
    rule, like driving on one side of the road). A side, once chosen, is kept while
    the robot stays near (``near`` (N,)) and reset to 0 once it leaves.
    Shapes: xy, goal_dir, centroid, normal (N, 2); prev (N,) int8.
    """
    r = xy - centroid
    lateral = goal_dir[:, 0] * r[:, 1] - goal_dir[:, 1] * r[:, 0]
    jn = np.stack([-normal[:, 1], normal[:, 0]], axis=1)
    jg = np.stack([-goal_dir[:, 1], goal_dir[:, 0]], axis=1)
    want = np.sign(lateral)[:, None] * jg
    fresh = np.where(np.abs(lateral) < tie, 1, np.sign(np.einsum("ij,ij->i", jn, want)))
    fresh = np.where(fresh == 0, 1, fresh).astype(np.int8)
    side = np.where(prev != 0, prev, fresh)
    return np.where(near, side, 0).astype(np.int8)


def knot_yield(
    pinned: Bool, i: NDArray[np.intp], j: NDArray[np.intp], clear: Array, touch: float
) -> Bool:
    """Who backs off in a knot (default): (N,) bool.

    A knot is a set of pinned robots (``pinned`` (N,): stuck, and commanded still by
    the safety filter) whose bodies touch, pairs (i, j) (K,) at clearance ``clear`` (K,) m
    below ``touch`` m (``ControllerParams.knot.touch``). Every pinned robot blocks, and is
    blocked by, the next, so nobody can move towards its slot; the robot whose index is
    below those of all its touching pinned partners yields. Every knot has at least one
    such robot (its lowest index), and robots that wait keep their place, so the knot
    opens from one side instead of all of its members backing into each other.
    """
    n = pinned.shape[0]
    link = pinned[i] & pinned[j] & (clear < touch)
    lowest = np.full(n, n, dtype=np.intp)  # the lowest index among each robot's partners
    np.minimum.at(lowest, i[link], j[link])
    np.minimum.at(lowest, j[link], i[link])
    return np.asarray((lowest < n) & (np.arange(n) < lowest), dtype=np.bool_)
