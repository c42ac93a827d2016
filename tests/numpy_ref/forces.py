"""The virtual forces of eqs. 1-4, vectorised over robots.

Every function is pure: arrays and scalars in, ``(N, 2)`` forces (newtons on the
virtual mass of eqs. 5-6) out. Masks replace per-robot branches; coincident
points never produce NaN (the unit vector falls back to a fixed direction, or
the term vanishes where it has no direction).

The paper gives each force as a magnitude; the direction is implied:
eq. 1 along the unit vector from robot i to its virtual robot, eq. 2 along the
line from i to neighbour j (positive = attractive), eq. 3 away from the nearest
obstacle point. Velocity terms are projections on those unit vectors.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Index = NDArray[np.intp]

_EPS = 1e-12


def unit(vec: Array, fallback: Array | None = None) -> tuple[Array, Array]:
    """Unit vectors and norms of ``vec`` (K, 2).

    Where the norm is below 1e-12 the unit vector is ``fallback`` (K, 2) if given,
    else zero. Returns ``(u (K, 2), norm (K,))``; never NaN.
    """
    norm = np.sqrt(np.einsum("ij,ij->i", vec, vec))
    ok = norm > _EPS
    u = np.where(ok[:, None], vec / np.where(ok, norm, 1.0)[:, None], 0.0)
    if fallback is not None:
        u = np.where(ok[:, None], u, fallback)
    return u, norm


def attraction_paper(
    xy: Array, vel: Array, slot_xy: Array, slot_vel: Array, I1: float, mu: float
) -> Array:
    """Eq. 1 as printed: F_ir = I1 ||d_ir|| + mu (v_r - v_ir), along u = d_ir / ||d_ir||.

    Parameters
    ----------
    xy, vel : (N, 2) robot positions (m) and velocities (m/s).
    slot_xy, slot_vel : (N, 2) virtual-robot (slot) positions and velocities.
    I1 : distance gain, N/m.  mu : velocity weight, N s/m.

    v_r = slot_vel . u is the desired speed component towards the virtual robot and
    v_ir = vel . u the actual one. Returns (N, 2) force, N; zero where the robot sits
    exactly on its slot (the direction is undefined there).
    """
    u, dist = unit(slot_xy - xy)
    v_r = np.einsum("ij,ij->i", slot_vel, u)
    v_ir = np.einsum("ij,ij->i", vel, u)
    mag = I1 * dist + mu * (v_r - v_ir)
    return np.asarray(mag[:, None] * u, dtype=np.float64)


def attraction_pd(
    xy: Array,
    vel: Array,
    slot_xy: Array,
    slot_vel: Array,
    slot_acc: Array,
    I1: float,
    mu: float,
    mass: float,
    limit: float = 0.0,
) -> Array:
    """Eq. 1, default variant: a full 2-D spring-damper plus acceleration feed-forward.

    F = sat(I1 (p* - p)) + mu (v* - v) + M a*, all (N, 2), where sat scales the spring
    term down to magnitude ``limit`` (N) when it is larger (no saturation when 0). The
    distance term equals eq. 1's; the damping acts on the whole velocity error (eq. 1
    damps only its projection on the line to the slot, leaving sideways motion
    undamped); M a* lets the robot follow a turning slot without a lag.
    Units: m, m/s, m/s^2 in; N out.
    """
    spring = I1 * (slot_xy - xy)
    if limit > 0:
        mag = np.linalg.norm(spring, axis=1)
        spring = spring * np.minimum(1.0, limit / np.maximum(mag, 1e-12))[:, None]
    return np.asarray(spring + mu * (slot_vel - vel) + mass * slot_acc, dtype=np.float64)


def pair_directions(xy: Array, i: Index, j: Index) -> tuple[Array, Array]:
    """Unit vectors from robot i to robot j and centre distances for K pairs.

    Coincident robots get the direction (1, 0) (so that i and j still separate,
    symmetrically). Returns ``(u (K, 2), d (K,))``.
    """
    fallback = np.tile(np.array([1.0, 0.0]), (len(i), 1))
    return unit(xy[j] - xy[i], fallback)


def neighbour_force(
    xy: Array,
    vel: Array,
    i: Index,
    j: Index,
    rest: Array,
    I2: float,
    rho: float,
    repulsive_only: bool = False,
    part: str = "all",
) -> Array:
    """Eq. 2: the signed spring-damper between each robot and its neighbours.

    F_ij = I2 (d_ij - L_ij) - rho (v_ij - v_ji), along u_ij (from i to j).

    ``(i, j)`` (K,) lists each neighbour pair once (d_ij < P, see
    :mod:`formation_control.neighbours`); ``rest`` (K,) is L for every pair in the
    paper, or each pair's slot distance in the default controller. The paper prints
    ``I2 ||d_ij - L||``, whose norm would never repel; its text says the force attracts
    for d_ij > L and repels for d_ij < L, so the signed ``d_ij - L`` is used.
    v_ij - v_ji is the closing speed (v_i - v_j) . u_ij, both measured along the
    positive direction u_ij, so the term damps approach. Robot j receives the opposite
    force (Newton's third law holds exactly). With ``repulsive_only`` the spring term is
    clipped at zero from above (only d < rest pushes) and the damper acts only while
    closing. ``part="repulsive"`` keeps only the pairs whose force pushes (the F^ip of
    eq. 10). Returns (N, 2) forces, N.
    """
    n = xy.shape[0]
    out = np.zeros((n, 2))
    if len(i) == 0:
        return out
    u, d = pair_directions(xy, i, j)
    closing = np.einsum("ij,ij->i", vel[i] - vel[j], u)
    spring = I2 * (d - rest)
    damper = -rho * closing
    if repulsive_only:
        spring = np.minimum(spring, 0.0)
        damper = np.where(closing > 0.0, damper, 0.0)
        damper = np.where(spring < 0.0, damper, 0.0)
    mag = spring + damper
    if part == "repulsive":
        mag = np.minimum(mag, 0.0)
    f = mag[:, None] * u
    return scatter_pairs(f, i, j, n)


def scatter_pairs(f: Array, i: Index, j: Index, n: int) -> Array:
    """Sum pair forces (K, 2) acting on i (+f) and j (-f) into (N, 2)."""
    out = np.empty((n, 2))
    for axis in range(2):
        out[:, axis] = np.bincount(i, f[:, axis], minlength=n) - np.bincount(
            j, f[:, axis], minlength=n
        )
    return out


def contact_force(
    clearance: Array, normal: Array, i: Index, j: Index, gain: float, distance: float, n: int
) -> Array:
    """Near-contact barrier between robot bodies (default controller only).

    For a pair with body clearance c < ``distance`` (m), each robot is pushed away
    from the other along the footprint normal with magnitude
    gain * (1/max(c, 1 mm) - 1/distance), N (gain in N m). ``normal`` (K, 2) points
    from j's body towards i's. Zero beyond ``distance``; equal and opposite on i and j.
    Returns (N, 2).
    """
    if len(i) == 0 or gain == 0.0:
        return np.zeros((n, 2))
    c = np.maximum(clearance, 1e-3)
    mag = np.where(clearance < distance, gain * (1.0 / c - 1.0 / distance), 0.0)
    # scatter_pairs adds +f to i and -f to j; i must move along +normal.
    return scatter_pairs(mag[:, None] * normal, i, j, n)


def obstacle_force(
    clearance: Array,
    normal: Array,
    vel: Array,
    I3: float,
    sigma: float,
    influence: float,
) -> Array:
    """Eq. 3: repulsion of each robot from each obstacle within the influence distance.

    F_ik = I3 (d0 - c_ik) + sigma v_ik, directed away from the obstacle.

    Parameters
    ----------
    clearance : (N, K) distance from robot i's body (rotated footprint) to obstacle k's
        surface, m (<= 0 when they touch).
    normal : (N, K, 2) unit vectors from obstacle k's nearest point towards robot i.
    vel : (N, 2) robot velocities, m/s.
    I3 : N/m; sigma : N s/m; influence : d0, m.

    The paper prints ``I3 ||L - d_ik||``; read literally, every obstacle would repel
    everywhere, so d0 is an explicit influence distance beyond which the force is zero.
    v_ik = -vel . normal is the speed towards the obstacle (positive when approaching).
    The magnitude is clipped at zero: a repulsion never attracts. In eq. 4 the paper
    subtracts F_ik written towards the obstacle; here it is returned already pointing
    away, so eq. 4 adds it. Returns the (N, 2) sum over obstacles, N.
    """
    if clearance.shape[1] == 0:
        return np.zeros((clearance.shape[0], 2))
    v_ik = -np.einsum("nkd,nd->nk", normal, vel)
    inside = clearance < influence
    mag = np.where(inside, np.maximum(I3 * (influence - clearance) + sigma * v_ik, 0.0), 0.0)
    return np.asarray(np.einsum("nk,nkd->nd", mag, normal), dtype=np.float64)


def obstacle_barrier(clearance: Array, normal: Array, gain: float, distance: float) -> Array:
    """Near-contact barrier from obstacles (default controller): like
    :func:`contact_force`, gain * (1/max(c, 1 mm) - 1/distance) along ``normal`` for
    clearance c < distance. clearance (N, K), normal (N, K, 2); returns (N, 2)."""
    if clearance.shape[1] == 0 or gain == 0.0:
        return np.zeros((clearance.shape[0], 2))
    c = np.maximum(clearance, 1e-3)
    mag = np.where(clearance < distance, gain * (1.0 / c - 1.0 / distance), 0.0)
    return np.asarray(np.einsum("nk,nkd->nd", mag, normal), dtype=np.float64)


def vortex_force(
    clearance: Array,
    normal: Array,
    attraction: Array,
    side: Array,
    gain: float,
    influence: float,
) -> Array:
    """Tangential escape around obstacles that block the way to the slot (default).

    For robot i and obstacle k within the influence distance whose normal opposes
    the attraction (attraction . normal < 0, i.e. the slot lies beyond the obstacle),
    add gain * |F_att . n| * w(c) along the tangent t = side_i * J n, where J turns by
    +90 degrees and w(c) = 1 - c / influence fades the term out at the edge of the
    influence zone. ``side`` (N,) is +-1, chosen by :func:`formation_control.conflict.choose_side`
    and kept while the obstacle is near, so robots circulate consistently and never
    dither between sides. Shapes: clearance (N, K), normal (N, K, 2), attraction (N, 2).
    Returns (N, 2), N.
    """
    if clearance.shape[1] == 0 or gain == 0.0:
        return np.zeros((clearance.shape[0], 2))
    push = np.einsum("nkd,nd->nk", normal, attraction)  # < 0: pulled into the obstacle
    w = np.clip(1.0 - clearance / influence, 0.0, 1.0)
    mag = gain * np.maximum(-push, 0.0) * w
    tangent = np.stack([-normal[..., 1], normal[..., 0]], axis=-1) * side[:, None, None]
    return np.asarray(np.einsum("nk,nkd->nd", mag, tangent), dtype=np.float64)


def passing_force(
    xy: Array,
    attraction: Array,
    i: Index,
    j: Index,
    gain: float,
    distance: float,
    target: Array | None = None,
    lane: float = 0.0,
) -> Array:
    """Keep-right rule between robots on a collision course (default).

    For a pair (i, j) closer than ``distance`` (m), e_ij the unit vector from i to j,
    robot i gets gain * max(F_att,i . e_ij, 0) * (1 - d_ij / distance) along its right of
    e_ij, (e_y, -e_x): the part of its attraction F_att,i (N, 2) that drives it into j,
    turned to the right. The same for j with e_ji = -e_ij. Both step to their own
    right, so head-on swaps and crowds crossing at one point circulate one way instead
    of meeting in a symmetric deadlock. With ``lane`` > 0 (m), robot i's side acts only
    when j's centre lies on i's way to its target (N, 2) m: within ``lane`` of the line
    from i to its target, ahead of i and at most ``lane`` past the target (and the same
    for j). Pairs i, j (K,); xy (N, 2) m. Returns (N, 2), N.
    """
    out = np.zeros_like(xy)
    if len(i) == 0 or gain == 0.0:
        return out
    d_vec = xy[j] - xy[i]
    d = np.linalg.norm(d_vec, axis=1)
    near = (d < distance) & (d > 1e-9)
    e = d_vec[near] / d[near][:, None]
    ii, jj, dn = i[near], j[near], d[near]
    w = 1.0 - dn / distance
    right = np.stack([e[:, 1], -e[:, 0]], axis=1)
    for who, other, sign in ((ii, jj, 1.0), (jj, ii, -1.0)):
        towards = np.maximum(np.einsum("kd,kd->k", attraction[who], sign * e), 0.0)
        if lane > 0.0 and target is not None:
            towards = np.where(_on_way(xy[who], target[who], xy[other], lane), towards, 0.0)
        np.add.at(out, who, sign * (gain * towards * w)[:, None] * right)
    return out


def _on_way(p: Array, s: Array, q: Array, lane: float) -> NDArray[np.bool_]:
    """(K,) whether centres q (K, 2) lie on the way from p (K, 2) to targets s (K, 2): within
    ``lane`` of the line, ahead of p and at most ``lane`` past s (m)."""
    a = s - p
    span = np.sqrt(a[:, 0] * a[:, 0] + a[:, 1] * a[:, 1])
    unit = a / np.where(span > 1e-9, span, 1.0)[:, None]
    dq = q - p
    along = dq[:, 0] * unit[:, 0] + dq[:, 1] * unit[:, 1]
    across = np.abs(dq[:, 0] * unit[:, 1] - dq[:, 1] * unit[:, 0])
    return (span > 1e-9) & (along > 0.0) & (along < span + lane) & (across < lane)


def resultant(*parts: Array) -> Array:
    """Eq. 4: F_i = F_iR + sum_j F_ij - sum_k F_ik (+ eq. 9/10 terms), (N, 2).

    All parts are passed already signed (obstacle repulsion pointing away from the
    obstacle), so the resultant is their plain sum. Non-finite entries are zeroed so
    that no NaN can reach a wheel command.
    """
    total = np.zeros_like(parts[0])
    for p in parts:
        total = total + p
    return np.asarray(np.nan_to_num(total, nan=0.0, posinf=0.0, neginf=0.0), dtype=np.float64)
