"""Many seeded runs of one scenario stepped together: :func:`simulate_batch`.

B set-ups that differ only in their start poses and obstacles (the trials of one
scenario file) run in lockstep, each with its own seed. Per tick there are two compiled
calls for all scenes, whatever B: the controller
(:func:`formation_control.control.batch.control_scenes`) and :func:`advance_scenes`
(latency, plant, sensing, recording). Every scene draws from its own three Generators
(controller, sensors, actuators: ``SeedSequence(seed).spawn(3)``) in the order that
:class:`~formation_control.sim.simulator.Simulation` draws them, and the compiled
formulas are the ones the one-run loop calls, so every run equals, bit for bit,
:func:`~formation_control.sim.simulator.simulate` of its set-up and seed.

Set-ups the batch does not model (:func:`batchable` says why) run one by one.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numba import njit
from numba.typed import List
from numpy.typing import NDArray

from formation_control.control.batch import control_scenes
from formation_control.control.fleet import FleetController
from formation_control.formation.leader import slot_arrays
from formation_control.model import ControllerParams
from formation_control.sim.plant import step_plant
from formation_control.sim.sensors import GROUND_TRUTH
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import _FLAGS, _FORCES, SimResult, simulate_loop, tick_count

Array = NDArray[np.float64]

_FORCE_ROWS = {"attraction": 4, "neighbour": 5, "obstacle": 6, "disturbance": 1}
_FORCE_ROWS |= {"feedback": 7, "total": 8}
"""Row of each recorded force (``f_<name>``) in the packed (9, N, 2) tick output."""
_FLAG_ROWS = {"deadlocked": 0, "new_deadlocks": 1, "feedback_active": 2, "governed": 3}
"""Row of each recorded flag in the packed (4, N) tick output."""


def batchable(setups: Sequence[Setup]) -> str:
    """Why these set-ups cannot run as one batch ('' when they can): they must share
    robots, formation, leaders, noise, duration and ground-truth sensing."""
    if not setups:
        return "no set-ups"
    a = setups[0]
    if a.sensors != GROUND_TRUTH:
        return "sonar or odometry sensing"
    if a.leader_robots:
        return "formations led by robots"
    for s in setups[1:]:
        same = (
            s.robot == a.robot
            and s.noise == a.noise
            and s.duration == a.duration
            and s.sensors == a.sensors
            and s.leader_robots == a.leader_robots
            and (s.leaders is a.leaders or _same_leaders(s, a))
        )
        same = same and np.array_equal(s.follow_mask, a.follow_mask)
        if not (same and np.array_equal(s.offsets, a.offsets) and np.array_equal(s.group, a.group)):
            return "set-ups that differ in more than start poses and obstacles"
    return ""


def _same_leaders(s: Setup, a: Setup) -> bool:
    x, y = s.leader_set, a.leader_set
    return all(
        np.array_equal(getattr(x, k), getattr(y, k))
        for k in ("_p0", "_h0", "_kappa", "_s0", "_prof", "_count")
    )


@njit(cache=True, error_model="numpy")
def sample_scenes(
    k: int,
    xy: Array,
    theta: Array,
    v: Array,
    omega: Array,
    slot_xy: Array,
    assign: NDArray[np.intp],
    position_sigma: float,
    heading_sigma: float,
    sense_rngs,  # numba typed List of numpy Generators, one per scene
    xy_m: Array,
    theta_m: Array,
    rec_xy: Array,
    rec_theta: Array,
    rec_v: Array,
    rec_omega: Array,
    rec_slot: Array,
    rec_mxy: Array,
    rec_mtheta: Array,
) -> None:
    """Sample k of B scenes (``Simulation._sample``): record the true state xy (B, N, 2)
    m, theta, v, omega (B, N) and the slots slot_xy (N, 2) m each robot tracks (assign
    (B, N)); measure: xy_m = xy + position_sigma z (z (N, 2) standard normals of the
    scene's sensor Generator, drawn when position_sigma > 0), then theta_m = theta +
    heading_sigma z' (N,) likewise. Writes xy_m, theta_m and row k of the rec_ arrays
    (B, T+1, N, ...)."""
    n = xy.shape[1]
    for b in range(xy.shape[0]):
        zx = sense_rngs[b].standard_normal(2 * n) if position_sigma > 0 else np.zeros(0)
        zt = sense_rngs[b].standard_normal(n) if heading_sigma > 0 else np.zeros(0)
        for r in range(n):
            for c in range(2):
                rec_xy[b, k, r, c] = xy[b, r, c]
                rec_slot[b, k, r, c] = slot_xy[assign[b, r], c]
                m = xy[b, r, c]
                if position_sigma > 0:
                    m = m + position_sigma * zx[2 * r + c]
                xy_m[b, r, c] = m
                rec_mxy[b, k, r, c] = m
            th = theta[b, r]
            if heading_sigma > 0:
                th = th + heading_sigma * zt[r]
            theta_m[b, r] = th
            rec_mtheta[b, k, r] = th
            rec_theta[b, k, r], rec_v[b, k, r], rec_omega[b, k, r] = (
                theta[b, r],
                v[b, r],
                omega[b, r],
            )


@njit(cache=True, error_model="numpy")
def advance_scenes(
    k: int,
    out1: Array,
    queue: Array,
    exec_lr: Array,
    xy: Array,
    theta: Array,
    v: Array,
    omega: Array,
    wheel_sigma: float,
    dt: float,
    accel_max: float,
    wheel_max: float,
    wheel_base: float,
    axle_offset: float,
    act_rngs,  # numba typed List of numpy Generators, one per scene
    rec_left: Array,
    rec_right: Array,
) -> None:
    """Tick k of B scenes after the controller: record the wheel commands (out1[:, 2]
    left and out1[:, 3] right, m/s, (B, N)), queue them (queue (B, L+1, 2, N): L ticks of
    latency), and drive the plant (:func:`formation_control.sim.plant.step_plant`) with
    the command of tick k - L and the drivers' previous executed commands exec_lr
    (B, 2, N), with N left then N right standard normals of the scene's actuator
    Generator when wheel_sigma > 0. Updates xy (B, N, 2), theta, v, omega (B, N) and
    exec_lr in place."""
    slots = queue.shape[1]
    put, take = k % slots, (k + 1) % slots  # take: the command of tick k - L (or zeros)
    n = xy.shape[1]
    no_noise = np.zeros(0)
    for b in range(xy.shape[0]):
        for r in range(n):
            rec_left[b, k, r], rec_right[b, k, r] = out1[b, 2, r], out1[b, 3, r]
            queue[b, put, 0, r], queue[b, put, 1, r] = out1[b, 2, r], out1[b, 3, r]
        nl, nr = no_noise, no_noise
        if wheel_sigma > 0:
            nl = act_rngs[b].standard_normal(n)
            nr = act_rngs[b].standard_normal(n)
        cmd = queue[b, take]
        step_plant(  # in place: it reads robot r's inputs before writing robot r's outputs
            xy[b], theta[b], cmd[0], cmd[1], exec_lr[b, 0], exec_lr[b, 1], nl, nr,
            wheel_sigma, dt, accel_max, wheel_max, wheel_base, axle_offset,
            xy[b], theta[b], v[b], omega[b], exec_lr[b, 0], exec_lr[b, 1],
        )  # fmt: skip


@njit(cache=True, error_model="numpy")
def record_scenes(
    k: int,
    out2: Array,
    out_b: NDArray[np.bool_],
    out_assign: NDArray[np.intp],
    slot_xy: Array,
    exchange: bool,
    force_rows: NDArray[np.intp],
    rec_force: Array,
    rec_flag: NDArray[np.bool_],
    rec_slot: Array,
) -> None:
    """Record tick k's diagnostics of B scenes: rec_force[b, q, k] (N, 2) N = out2[b,
    force_rows[q]] (out2 (B, 9, N, 2)), rec_flag[b, :, k] = out_b[b] (B, 4, N) and, with
    slot exchange, rec_slot[b, k] = slot_xy[out_assign[b]] (slot_xy (N, 2) m)."""
    for b in range(out2.shape[0]):
        for q in range(force_rows.shape[0]):
            rec_force[b, q, k] = out2[b, force_rows[q]]
        for q in range(out_b.shape[1]):
            rec_flag[b, q, k] = out_b[b, q]
        if exchange:
            for r in range(out_assign.shape[1]):
                rec_slot[b, k, r] = slot_xy[out_assign[b, r]]


@njit(cache=True, error_model="numpy")
def run_scenes(
    k0: int,
    k1: int,
    dt: float,
    cfg: np.ndarray,
    leaders: tuple[Array, Array, Array, Array, Array, NDArray[np.intp], NDArray[np.bool_]],
    offsets: Array,
    group: NDArray[np.intp],
    keeps: NDArray[np.bool_],
    state: tuple[Array, Array, Array, Array],
    measured: tuple[Array, Array],
    shapes,  # numba typed List of (verts, radius, centroid) per scene
    roads,  # numba typed List of roadmap tables per scene
    memory: tuple[Array, Array, NDArray[np.int8], NDArray[np.bool_], NDArray[np.intp]],
    history: Array,
    counters: NDArray[np.intp],
    switches: tuple[bool, bool],
    noise: tuple[float, float, float],
    robot: tuple[float, float, float, float],
    queue: Array,
    exec_lr: Array,
    rngs,  # (controller, sensors, actuators): numba typed Lists of Generators
    rec: tuple[Array, Array, Array, Array, Array, Array, Array, Array, Array],
    rec_force: Array,
    rec_flag: NDArray[np.bool_],
    force_rows: NDArray[np.intp],
) -> None:
    """Ticks k0 .. k1 - 1 of B scenes (the loop of ``Simulation.step``): the slots at t = k
    dt (:func:`~formation_control.formation.leader.slot_arrays` of the leader tables
    ``leaders`` = (p0, h0, kappa, s0, prof, count, follow)), :func:`control_scenes`,
    :func:`record_scenes`, :func:`advance_scenes`, then :func:`sample_scenes` at k + 1
    (and at 0 first when k0 is 0). state = (xy, theta, v, omega) (B, N, ...) and
    measured = (xy, theta) are updated in place; memory holds two buffer sets
    (leading axis 2, used alternately by tick parity); counters = [filled, head];
    switches = (slot exchange, estimator); noise = (position, heading, wheel sigma);
    robot = (accel_max, wheel_speed_max, wheel_base, axle_offset); rec = (xy, theta, v,
    omega, left, right, slot_xy, measured xy, measured theta) (B, T+1, N, ...)."""
    p0, h0, kappa, s0, prof, count, follow = leaders
    xy, theta, v, omega = state
    xy_m, th_m = measured
    m1, m2, i8, fl, asg = memory
    ctrl_rngs, sense_rngs, act_rngs = rngs
    r_xy, r_th, r_v, r_w, r_left, r_right, r_slot, r_mxy, r_mth = rec
    exchange, estimating = switches
    n = offsets.shape[0]
    sl_xy, sl_vel, sl_acc = np.empty((n, 2)), np.empty((n, 2)), np.empty((n, 2))
    sl_head, sl_rate = np.empty(n), np.empty(n)
    args_slots = (p0, h0, kappa, s0, prof, count, group, offsets, follow)
    if k0 == 0:
        slot_arrays(0.0, *args_slots, sl_xy, sl_vel, sl_acc, sl_head, sl_rate)
        sample_scenes(
            0, xy, theta, v, omega, sl_xy, asg[0], noise[0], noise[1], sense_rngs,
            xy_m, th_m, r_xy, r_th, r_v, r_w, r_slot, r_mxy, r_mth,
        )  # fmt: skip
    w = history.shape[1]
    for k in range(k0, k1):
        p, q = k % 2, (k + 1) % 2
        slot_arrays(k * dt, *args_slots, sl_xy, sl_vel, sl_acc, sl_head, sl_rate)
        control_scenes(
            cfg, xy_m, th_m, v, omega, sl_xy, sl_vel, sl_acc, sl_head, shapes, roads,
            offsets, group, keeps, m1[p], m2[p], i8[p], fl[p], asg[p], history,
            counters[0], counters[1], estimating and k > 0, ctrl_rngs,
            m1[q], m2[q], i8[q], fl[q], asg[q],
        )  # fmt: skip
        record_scenes(
            k, m2[q], fl[q], asg[q], sl_xy, exchange, force_rows, rec_force, rec_flag, r_slot
        )
        advance_scenes(
            k, m1[q], queue, exec_lr, xy, theta, v, omega, noise[2], dt,
            robot[0], robot[1], robot[2], robot[3], act_rngs, r_left, r_right,
        )  # fmt: skip
        counters[0], counters[1] = min(counters[0] + 1, w), (counters[1] + 1) % w
        slot_arrays((k + 1) * dt, *args_slots, sl_xy, sl_vel, sl_acc, sl_head, sl_rate)
        sample_scenes(
            k + 1, xy, theta, v, omega, sl_xy, asg[q], noise[0], noise[1], sense_rngs,
            xy_m, th_m, r_xy, r_th, r_v, r_w, r_slot, r_mxy, r_mth,
        )  # fmt: skip


def _rngs(seeds: Sequence[int]) -> tuple[List, List, List]:
    """Per scene the controller's, the sensors' and the actuators' Generators, as
    :meth:`Simulation.reset` makes them (``SeedSequence(seed).spawn(3)``)."""
    ctrl, sense, act = List(), List(), List()
    for seed in seeds:
        c, s, a = (np.random.default_rng(x) for x in np.random.SeedSequence(seed).spawn(3))
        ctrl.append(c)
        sense.append(s)
        act.append(a)
    return ctrl, sense, act


def _memory(nb: int, n: int, v: Array, omega: Array, wheel_base: float) -> tuple:
    """Two sets of packed controller memory of B scenes (leading axis 2; see
    :mod:`formation_control.control.batch`), set 0 as ``initial_memory`` makes it."""
    m1, m2 = np.zeros((2, nb, 8, n)), np.zeros((2, nb, 9, n, 2))
    i8, flags = np.zeros((2, nb, 2, n), np.int8), np.zeros((2, nb, 4, n), np.bool_)
    assign = np.tile(np.arange(n, dtype=np.intp), (2, nb, 1))
    m1[0, :, 0], m1[0, :, 1] = v, omega
    m1[0, :, 2] = v - 0.5 * wheel_base * omega
    m1[0, :, 3] = v + 0.5 * wheel_base * omega
    return m1, m2, i8, flags, assign


def simulate_batch(
    setups: Sequence[Setup],
    params: ControllerParams,
    seeds: Sequence[int],
    progress: Callable[[int, int], None] | None = None,
) -> list[SimResult]:
    """:func:`~formation_control.sim.simulator.simulate` of every (set-up, seed) pair,
    the pairs stepped together (see the module docstring); one run by one when
    :func:`batchable` says no. ``progress(k, steps)`` is called for every tick, a few
    ticks at a time."""
    if len(setups) != len(seeds):
        raise ValueError(f"simulate_batch: {len(setups)} set-ups but {len(seeds)} seeds")
    if batchable(setups):
        return [
            simulate_loop(s, params, int(x), progress) for s, x in zip(setups, seeds, strict=True)
        ]
    a = setups[0]
    ctrl = FleetController(params, a.robot, a.offsets, a.group)
    nb, n, dt = len(setups), a.n, params.dt
    steps, w = tick_count(a.duration, dt), params.window_steps
    rb, nz = a.robot, a.noise
    state = tuple(
        np.stack([getattr(s.initial, f) for s in setups]).astype(np.float64)
        for f in ("xy", "theta", "v", "omega")
    )
    memory = _memory(nb, n, state[2], state[3], rb.wheel_base)
    history = np.repeat(state[0][:, None], w, axis=1)
    shapes, roads = List(), List()
    for s in setups:
        obs = s.obstacles
        shapes.append(
            tuple(np.array(x, np.float64) for x in (obs.vertices, obs.radius, obs.centroid))
        )
        roads.append(ctrl.road_tables(obs))
    ls = a.leader_set
    leaders = (ls._p0, ls._h0, ls._kappa, ls._s0, ls._prof, ls._count, a.follow_mask)
    rec = tuple(np.empty((nb, steps + 1, n)) for _ in range(6))
    rec2 = tuple(np.empty((nb, steps + 1, n, 2)) for _ in range(3))
    r_th, r_v, r_w, r_left, r_right, r_mth = rec
    r_xy, r_slot, r_mxy = rec2
    rec_force = np.zeros((nb, len(_FORCES), steps + 1, n, 2))
    rec_flag = np.zeros((nb, len(_FLAGS), steps + 1, n), np.bool_)
    run_args: tuple[Any, ...] = (
        dt, ctrl.settings_record, leaders, ctrl.offsets, ctrl.group_index, ctrl.keeps_mask, state,
        (np.empty_like(state[0]), np.empty_like(state[1])), shapes, roads, memory, history,
        np.zeros(2, np.intp), (params.exchange.enabled, params.estimator.gain < 1.0),
        (nz.position_sigma, nz.heading_sigma, nz.wheel_sigma),
        (rb.accel_max, rb.wheel_speed_max, rb.wheel_base, rb.axle_offset),
        np.zeros((nb, nz.latency_ticks + 1, 2, n)), np.zeros((nb, 2, n)), _rngs(seeds),
        (r_xy, r_th, r_v, r_w, r_left, r_right, r_slot, r_mxy, r_mth),
        rec_force, rec_flag, np.array([_FORCE_ROWS[f] for f in _FORCES], np.intp),
    )  # fmt: skip
    chunk = max(1, min(steps, 50))  # ticks a call: Ctrl-C and progress between calls
    k = 0
    while k < steps or (k == 0 and steps == 0):
        k1 = min(k + chunk, steps)
        run_scenes(k, k1, *run_args)
        if progress is not None:
            for j in range(k + 1, k1 + 1):
                progress(j, steps)
        if k1 == k:
            break
        k = k1
    for r in (r_left, r_right):
        r[:, steps] = r[:, steps - 1] if steps else 0.0
    t = np.arange(steps + 1, dtype=np.float64) * dt
    out = []
    for b in range(nb):
        out.append(
            SimResult(
                t=t.copy(),
                xy=r_xy[b],
                theta=r_th[b],
                v=r_v[b],
                omega=r_w[b],
                left=r_left[b],
                right=r_right[b],
                slot_xy=r_slot[b],
                **{"f_" + f: rec_force[b, q] for q, f in enumerate(_FORCES)},
                **{f: rec_flag[b, q] for q, f in enumerate(_FLAGS)},
                measured_xy=r_mxy[b],
                measured_theta=r_mth[b],
            )  # fmt: skip
        )
    return out
