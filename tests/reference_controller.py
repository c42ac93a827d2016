"""The numpy reference of the fleet controller (tests only): one step, vectorised rule by rule.

The production controller is the compiled :class:`formation_control.control.FleetController`;
this class computes the same step with numpy, one stage at a time, so the tests can check
the compiled step against it (and its stages one by one).


``FleetController.step(measured_state, slots, obstacles, memory, rng)`` returns
wheel commands, the new memory and diagnostics. Memory is explicit (previous
commands, previous repulsion for eq. 10, the position window and disturbance of
eq. 9, the side choice of the tangential escape), so a run can be recorded,
replayed and tested. The same object drives simulated or networked robots.

One step, for the whole fleet:

1. neighbours: pairs closer than P (:mod:`neighbours`), footprint clearances;
2. forces: eq. 1 attraction, eq. 2 neighbours, eq. 3 obstacles (+ default extras);
3. conflict: eq. 10 feedback on growing repulsion, eq. 9 deadlock disturbance
   (default: a robot pinned in a knot with other formations' robots backs off);
4. eq. 4 resultant -> eqs. 5-6 velocities -> governor -> eqs. 7-8 wheels -> limits.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

import reference_safety
from formation_control import geometry
from formation_control.control.memory import ControllerMemory, Diagnostics
from formation_control.model import ControllerParams, RobotParams
from formation_control.model.state import FleetState, SlotTargets, WheelCommand
from formation_control.rules import roadmap as navigate
from numpy_ref import assign as swap_assign
from numpy_ref import conflict, corners, dynamics, estimate, forces, reciprocal, safety
from numpy_ref import detour as ref_detour
from numpy_ref.neighbours import neighbour_pairs
from numpy_ref.relax import approach_offset, relax_slots

Array = NDArray[np.float64]
Index = NDArray[np.intp]


@dataclass(frozen=True)
class ReferenceController:
    """The multi-input feedback controller for N robots (numpy reference).

    Parameters
    ----------
    params : gains and switches (presets ``paper`` and ``default``).
    robot : footprint and limits of the robots.
    offsets : (N, 2) each robot's slot offset in its leader's frame, m (gives the
        per-pair rest lengths of the default controller).
    group : (N,) formation index of each robot (pairs across formations use L).
    """

    params: ControllerParams
    robot: RobotParams
    offsets: Array
    group: Index = field(default_factory=lambda: np.zeros(0, dtype=np.intp))

    def initial_memory(self, state: FleetState) -> ControllerMemory:
        n = state.n
        w = self.params.window_steps
        return ControllerMemory(
            v=state.v.copy(),
            omega=state.omega.copy(),
            left=state.v - 0.5 * self.robot.wheel_base * state.omega,
            right=state.v + 0.5 * self.robot.wheel_base * state.omega,
            rep_prev=np.zeros((n, 2)),
            history=np.repeat(state.xy[None], w, axis=0),
            filled=0,
            head=0,
            disturbance=np.zeros((n, 2)),
            hold=np.zeros(n),
            side=np.zeros(n, dtype=np.int8),
            stuck=np.zeros(n, dtype=np.bool_),
            relax_side=np.zeros(n, dtype=np.int8),
            relax_offset=np.zeros((n, 2)),
        )

    # ------------------------------------------------------------------------------
    def _rest_lengths(self, i: Index, j: Index, slot_xy: Array, assign: Index) -> Array:
        """Rest length of each neighbour pair: L (paper), or the pair's slot distance in
        the formation (default), shortened to their current slot distance while slot
        relaxation squeezes the formation, so the springs never push against it."""
        p = self.params
        if not p.neighbours.rest_lengths:
            return np.full(len(i), p.neighbours.L)
        group = self.group if len(self.group) else np.zeros(self.offsets.shape[0], np.intp)
        same = group[i] == group[j]
        off = self.offsets[assign]
        d = np.linalg.norm(off[i] - off[j], axis=1)
        now = np.linalg.norm(slot_xy[i] - slot_xy[j], axis=1)
        return np.where(same, np.minimum(d, now), p.neighbours.L)

    def step(
        self,
        state: FleetState,
        slots: SlotTargets,
        obstacles: geometry.Shapes,
        memory: ControllerMemory,
        rng: np.random.Generator,
    ) -> tuple[WheelCommand, ControllerMemory, Diagnostics]:
        """One control tick for the whole fleet (see the module docstring)."""
        p, rb = self.params, self.robot
        n = state.n
        state, est = self._estimate(state, memory)
        heading = state.heading
        # the body centre (centre of mass) sits lever_arm ahead of the axle centre, so it
        # moves at v h + l omega J h (the paper's v_ir is this point's velocity)
        jh = np.stack([-heading[:, 1], heading[:, 0]], axis=1)
        vel = state.v[:, None] * heading + (p.dynamics.lever_arm * state.omega)[:, None] * jh
        body = geometry.rect_vertices(state.xy, state.theta, rb.length, rb.width)

        # --- members that swapped places swap slots (default) -------------------------
        i, j = neighbour_pairs(state.xy, p.neighbours.P)
        assign = self._reassign(state.xy, slots, i, j, memory.assign)
        if p.exchange.enabled:
            slots = _take(slots, assign)
        # --- slots relaxed around obstacles (default) ---------------------------------
        slots, relax_side, relax_offset = self._relax(slots, obstacles, memory)
        # --- detours where the straight line to the slot is blocked (default) ---------
        slots, roadmap = self._detour(state.xy, slots, obstacles, memory)

        # --- neighbours (eq. 2) and body clearances ---------------------------------
        rest = self._rest_lengths(i, j, slots.xy, assign)
        nb = p.neighbours
        f_nb = forces.neighbour_force(
            state.xy, vel, i, j, rest, nb.I2, nb.rho, repulsive_only=nb.repulsive_only
        )
        bodies = self._body_pairs(state.xy, body, i, j)
        f_contact = forces.contact_force(
            bodies.clear, bodies.normal, bodies.i, bodies.j, p.contact.gain, p.contact.distance, n
        )

        # --- obstacles (eq. 3) -------------------------------------------------------
        oc, on, opa = obstacle_clearance(body, obstacles, rb.radius)
        f_obs = forces.obstacle_force(
            oc, on, vel, p.obstacles.I3, p.obstacles.sigma, p.obstacles.influence
        )
        f_bar = forces.obstacle_barrier(oc, on, p.contact.gain, p.contact.distance)

        # --- attraction (eq. 1) ------------------------------------------------------
        a = p.attraction
        if a.vector_pd:
            acc = slots.acc if a.feedforward else np.zeros_like(slots.acc)
            f_att = forces.attraction_pd(
                state.xy, vel, slots.xy, slots.vel, acc, a.I1, a.mu, p.dynamics.mass, a.limit
            )
        else:
            f_att = forces.attraction_paper(state.xy, vel, slots.xy, slots.vel, a.I1, a.mu)
        f_vortex, side = self._escape(state, slots, obstacles, oc, on, f_att, memory.side)
        f_pass = self._passing(state.xy, f_att, i, j, slots.xy)

        # --- eq. 10: variable repulsive force feedback -----------------------------
        f_nb_rep = forces.neighbour_force(
            state.xy, vel, i, j, rest, nb.I2, nb.rho, nb.repulsive_only, part="repulsive"
        )
        f_rep = f_obs + f_bar + f_contact + f_nb_rep
        f_fb, fb_active = conflict.repulsion_feedback(f_rep, memory.rep_prev, p.conflict.kp)

        # --- eq. 9: deadlock detection and random disturbance ----------------------
        base = forces.resultant(f_att, f_nb, f_contact, f_obs, f_bar, f_vortex, f_fb, f_pass)
        stuck, disturbance, hold, draw = self._deadlock(state, slots, base, memory, rng)
        total = forces.resultant(base, disturbance)

        # --- eqs. 5-6: force -> (v, omega); safety filter ----------------------------
        v_new, w_new = dynamics.force_to_velocity(
            total,
            state.theta,
            memory.v,
            memory.omega,
            p.dynamics.mass,
            p.dynamics.inertia,
            p.dynamics.lever_arm,
            p.dt,
            exact=p.dynamics.exact_linearisation,
            damping=p.dynamics.damping,
        )
        backoff = self._backoff(stuck, draw, bodies, memory)
        if backoff is not None:  # out of a knot: straight back
            v_new = np.where(backoff > 0.0, -p.knot.speed, v_new)
            w_new = np.where(backoff > 0.0, 0.0, w_new)
        escape = self._wall_pin(stuck, draw, oc, on, heading, memory, backoff)
        if escape is not None:  # pinned by an obstacle: back off, turn, try again
            ev, ew = self._wall_pin_command(escape, heading, oc, on)
            run = (escape > 0.0) & ~(backoff > 0.0 if backoff is not None else False)
            v_new, w_new = np.where(run, ev, v_new), np.where(run, ew, w_new)
        # --- eqs. 7-8 and limits; the safety filter over what the wheels can reach ----
        cmd = dynamics.wheel_command(v_new, w_new, memory.left, memory.right, rb, p.dt)
        governed = np.zeros(n, dtype=np.bool_)
        if p.safety.enabled:
            near, obs_corners = self._corner_contacts(body, bodies, obstacles, oc)
            oc_filter = oc
            if escape is not None:  # the escaping robots' filter keeps pin.floor
                shift = max(p.safety.obstacle_reserve - p.pin.floor, 0.0)
                oc_filter = oc + np.where(escape > 0.0, shift, 0.0)[:, None]
                ew_who, ew_clear = obs_corners[0], obs_corners[1]
                ew_clear = ew_clear + np.where(escape[ew_who] > 0.0, shift, 0.0)
                obs_corners = (ew_who, ew_clear, obs_corners[2], obs_corners[3])
            who, c_rows, c_bounds = safety.constraints(
                state.xy,
                heading,
                vel,
                state.omega,
                near.i,
                near.j,
                near.clear,
                near.normal,
                near.point_i,
                near.point_j,
                oc_filter,
                on,
                opa,
                0.5 * rb.accel_max,
                p.safety.robot_reserve,
                p.safety.obstacle_reserve,
                p.dt,
                lever=p.dynamics.lever_arm,
                obs_extra=obs_corners,
            )
            if p.crowd.speed > 0:
                who, c_rows, c_bounds = self._crowd_rows(bodies, n, who, c_rows, c_bounds)
            soft = self._reciprocal(state.xy, vel, heading, i, j, slots.xy)
            if p.safety.separation_depth > 0:
                soft = safety.separation_rows(
                    state.xy,
                    heading,
                    near.i,
                    near.j,
                    near.clear,
                    near.normal,
                    near.point_i,
                    near.point_j,
                    p.dynamics.lever_arm,
                    p.safety.separation_depth,
                    p.safety.separation_rate,
                    soft,
                )
            box_a, box_b = safety.wheel_box(
                memory.left,
                memory.right,
                rb.speed_max,
                rb.wheel_speed_max,
                rb.accel_max,
                rb.wheel_base,
                p.dt,
            )
            v_safe, w_safe, governed = reference_safety.filter_command(
                v_new,
                w_new,
                cmd.v,
                cmd.omega,
                who,
                c_rows,
                c_bounds,
                box_a,
                box_b,
                rb.half_diagonal,
                soft=soft,
                max_rows=p.safety.max_rows,
                max_soft=p.reciprocal.max_rows,
                soft_turn_max=p.reciprocal.turn_max,
            )
            if np.any(governed):
                cmd = dynamics.wheel_command(v_safe, w_safe, memory.left, memory.right, rb, p.dt)

        history = memory.history.copy()
        history[memory.head] = state.xy
        new_memory = replace(
            memory,
            v=cmd.v,
            omega=cmd.omega,
            left=cmd.left,
            right=cmd.right,
            rep_prev=f_rep,
            history=history,
            filled=min(memory.filled + 1, history.shape[0]),
            head=(memory.head + 1) % history.shape[0],
            disturbance=disturbance,
            hold=hold,
            side=side,
            stuck=stuck,
            relax_side=relax_side,
            relax_offset=relax_offset,
            est_xy=est[0],
            est_theta=est[1],
            roadmap=roadmap,
            roadmap_of=obstacles if roadmap is not None else None,
            assign=assign if p.exchange.enabled else None,
            backoff=backoff,
            escape=escape,
        )
        diag = Diagnostics(
            attraction=f_att,
            neighbour=f_nb + f_contact + f_pass,
            obstacle=f_obs + f_bar + f_vortex,
            disturbance=disturbance,
            feedback=f_fb,
            total=total,
            deadlocked=stuck,
            new_deadlocks=stuck & ~memory.stuck,
            feedback_active=fb_active,
            governed=governed,
            slot_index=assign if p.exchange.enabled else None,
        )
        return cmd, new_memory, diag

    # -- stages of a step ----------------------------------------------------------
    def _estimate(
        self, state: FleetState, memory: ControllerMemory
    ) -> tuple[FleetState, tuple[Array | None, Array | None]]:
        """The pose the controller acts on: the measurement (gain 1), or odometry blended
        with it (:mod:`estimate`); the first tick takes the measurement."""
        gain = self.params.estimator.gain
        if gain >= 1.0:
            return state, (None, None)
        if memory.est_xy is None or memory.est_theta is None:
            xy, th = state.xy.copy(), state.theta.copy()
        else:
            xy, th = estimate.blend_pose(
                memory.est_xy,
                memory.est_theta,
                state.xy,
                state.theta,
                state.v,
                state.omega,
                self.params.dt,
                self.robot.axle_offset,
                gain,
            )
        return replace(state, xy=xy, theta=th), (xy, th)

    def _body_pairs(self, xy: Array, body: Array, i: Index, j: Index) -> BodyPairs:
        """Footprint clearances of the neighbour pairs whose bodies can come within
        ``safety.body_reach`` (only the contact barrier and the safety filter need them)."""
        p, rb = self.params, self.robot
        reach = 2.0 * rb.half_diagonal + p.safety.body_reach
        close = np.sum((xy[j] - xy[i]) ** 2, axis=1) < reach * reach
        if not (p.contact.gain > 0 or p.safety.enabled):
            close[:] = False
        ci, cj = i[close], j[close]
        if len(ci) == 0:
            e2 = np.zeros((0, 2))
            return BodyPairs(ci, cj, np.zeros(0), e2, e2, e2)
        rad = np.full(len(ci), rb.radius)
        c, nrm, pa, pb = geometry.clearance(body[ci], rad, body[cj], rad)
        return BodyPairs(ci, cj, c, nrm, pa, pb)

    def _crowd_rows(
        self, bodies: BodyPairs, n: int, who: Index, rows: Array, bounds: Array
    ) -> tuple[Index, Array, Array]:
        """Speed rows for robots in a crowd (default): with ``crowd.count`` or more
        bodies of other formations within ``crowd.reach``, |v| and the corners' turning
        speed stay below ``crowd.speed``, so nobody slides fast along a neighbour whose
        normal may turn (a formation's own members move with it and do not count); with
        one such body, the corners' turning speed stays below ``crowd.turn``."""
        crowd = self.params.crowd
        group = self.group if len(self.group) else np.zeros(n, np.intp)
        close = (bodies.clear < crowd.reach) & (group[bodies.i] != group[bodies.j])
        count = np.bincount(bodies.i[close], minlength=n) + np.bincount(
            bodies.j[close], minlength=n
        )
        r = self.robot.half_diagonal + self.params.dynamics.lever_arm
        one = np.flatnonzero((count >= 1) & (count < crowd.count))
        if len(one):  # one body that close: the corners' turning speed only
            turn = np.array([[0.0, r], [0.0, -r]])
            who = np.concatenate([who, np.repeat(one, 2)]).astype(np.intp)
            rows = np.concatenate([rows, np.tile(turn, (len(one), 1))])
            bounds = np.concatenate([bounds, np.full(2 * len(one), crowd.turn)])
        crowded = np.flatnonzero(count >= crowd.count)
        if len(crowded) == 0:
            return who, rows, bounds
        extra = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, r], [0.0, -r]])
        k = len(crowded)
        return (
            np.concatenate([who, np.repeat(crowded, 4)]).astype(np.intp),
            np.concatenate([rows, np.tile(extra, (k, 1))]),
            np.concatenate([bounds, np.full(4 * k, crowd.speed)]),
        )

    def _corner_contacts(
        self, body: Array, bodies: BodyPairs, obstacles: geometry.Shapes, oc: Array
    ) -> tuple[BodyPairs, tuple[Index, Array, Array, Array]]:
        """The body pairs plus a contact for every corner within ``safety.corner_reach``
        of another body (robots and obstacles), for the safety filter (see :mod:`corners`)."""
        rb, reach = self.robot, self.params.safety.corner_reach
        close = np.flatnonzero(bodies.clear < reach)
        if len(close):
            c, nrm, pa, pb, idx = corners.pair_corner_contacts(
                body[bodies.i[close]], body[bodies.j[close]], rb.radius
            )
            keep = c.reshape(-1) < reach
            rows = close[idx.reshape(-1)[keep]]
            bodies = BodyPairs(
                np.concatenate([bodies.i, bodies.i[rows]]),
                np.concatenate([bodies.j, bodies.j[rows]]),
                np.concatenate([bodies.clear, c.reshape(-1)[keep]]),
                np.concatenate([bodies.normal, nrm.reshape(-1, 2)[keep]]),
                np.concatenate([bodies.point_i, pa.reshape(-1, 2)[keep]]),
                np.concatenate([bodies.point_j, pb.reshape(-1, 2)[keep]]),
            )
        rob, obs = np.nonzero(oc < reach)
        if len(rob) == 0:
            e2 = np.zeros((0, 2))
            return bodies, (np.zeros(0, np.intp), np.zeros(0), e2, e2)
        c, nrm, _ = corners.point_polygon(
            body[rob], obstacles.vertices[obs], obstacles.radius[obs] + rb.radius
        )
        point = body[rob] - rb.radius * nrm  # on the robot's rounded surface
        keep = c.reshape(-1) < reach
        who = np.repeat(rob, 4)[keep]
        return bodies, (
            who.astype(np.intp),
            c.reshape(-1)[keep],
            nrm.reshape(-1, 2)[keep],
            point.reshape(-1, 2)[keep],
        )

    def _detour(
        self, xy: Array, slots: SlotTargets, obstacles: geometry.Shapes, memory: ControllerMemory
    ) -> tuple[SlotTargets, navigate.Roadmap | None]:
        """Blocked robots aim along the shortest free path (:mod:`navigate`): their target
        becomes the point at the path's length along the way to its first node, at rest."""
        p, rb = self.params, self.robot
        if not (p.detours.enabled and len(obstacles)):
            return slots, None
        rm = memory.roadmap
        if rm is None or memory.roadmap_of is not obstacles:
            rm = navigate.build_roadmap(
                obstacles,
                rb.half_diagonal + p.detour_clearance,
                rb.half_diagonal + p.detours.node_clearance,
            )
        aim, length, blocked = ref_detour.detour(rm, xy, slots.xy, p.detours.capture)
        if not np.any(blocked):
            return slots, rm
        way, _ = forces.unit(aim - xy, forces.unit(slots.xy - xy)[0])
        target = np.where(blocked[:, None], xy + way * length[:, None], slots.xy)
        still = np.where(blocked[:, None], 0.0, 1.0)
        return replace(slots, xy=target, vel=slots.vel * still, acc=slots.acc * still), rm

    def _relax(
        self, slots: SlotTargets, obstacles: geometry.Shapes, memory: ControllerMemory
    ) -> tuple[SlotTargets, NDArray[np.int8], Array]:
        """Slots moved aside around obstacles (default), the kept sides and offsets."""
        p, rb = self.params, self.robot
        if not (p.relaxation.enabled and len(obstacles)):
            return slots, memory.relax_side, memory.relax_offset
        relaxed, side = relax_slots(
            slots.xy,
            slots.vel,
            slots.heading,
            obstacles,
            rb.half_width + p.relaxation_margin,
            p.relaxation.lookahead,
            memory.relax_side,
            2.0 * rb.half_diagonal + p.relaxation.spacing,
            rest_slack=p.pin.rest_slack,
        )
        offset, rate = approach_offset(
            memory.relax_offset, relaxed - slots.xy, p.relaxation.rate, p.dt
        )
        return replace(slots, xy=slots.xy + offset, vel=slots.vel + rate), side, offset

    def _escape(
        self,
        state: FleetState,
        slots: SlotTargets,
        obstacles: geometry.Shapes,
        oc: Array,
        on: Array,
        f_att: Array,
        side: NDArray[np.int8],
    ) -> tuple[Array, NDArray[np.int8]]:
        """Tangential escape force around the nearest obstacle (default) and the sides."""
        p, n = self.params, state.n
        if not (p.escape.gain > 0 and oc.shape[1]):
            return np.zeros((n, 2)), side
        k_near = np.argmin(oc, axis=1)
        rows = np.arange(n)
        near = oc[rows, k_near] < p.obstacles.influence
        goal_dir, _ = forces.unit(slots.xy - state.xy, state.heading)
        side = conflict.choose_side(
            state.xy, goal_dir, obstacles.centroid[k_near], on[rows, k_near], near, side
        )
        side_pm = np.where(side == 0, 1, side).astype(float)
        gain, reach = p.escape.gain, p.obstacles.influence
        return forces.vortex_force(oc, on, f_att, side_pm, gain, reach), side

    def _reassign(
        self, xy: Array, slots: SlotTargets, i: Index, j: Index, assign: Index | None
    ) -> Index:
        """The slot each robot tracks this tick (default; :mod:`assign`): members of one
        formation whose exchange of slots shortens their summed squared distances by more
        than ``exchange.min_gain`` exchange them."""
        n = xy.shape[0]
        current = np.arange(n) if assign is None else assign
        if not self.params.exchange.enabled or len(i) == 0:
            return current
        group = self.group if len(self.group) else np.zeros(n, np.intp)
        same = group[i] == group[j]
        i, j = i[same], j[same]
        gain = swap_assign.swap_gain(xy, slots.xy[current], i, j)
        return swap_assign.greedy_swaps(current, i, j, gain, self.params.exchange.min_gain)

    def _reciprocal(
        self, xy: Array, vel: Array, heading: Array, i: Index, j: Index, slot_xy: Array
    ) -> tuple[Index, Array, Array] | None:
        """ORCA rows between robots of different formations (default; :mod:`reciprocal`):
        each robot's ``reciprocal.neighbours`` nearest, discs of the half diagonal plus
        ``reciprocal.margin``. None when off."""
        p, n = self.params, xy.shape[0]
        orca = p.reciprocal
        if orca.horizon == 0.0 or len(i) == 0:
            return None
        group = self.group if len(self.group) else np.zeros(n, np.intp)
        astray = np.linalg.norm(xy - slot_xy, axis=1) > orca.astray
        other = (group[i] != group[j]) | astray[i] | astray[j]
        i, j = i[other], j[other]
        if len(i) == 0:
            return None
        d = np.linalg.norm(xy[j] - xy[i], axis=1)
        # rank of each pair among each end's pairs by distance; keep a pair if it is
        # among the nearest of either end
        keep = np.zeros(len(i), np.bool_)
        for end in (i, j):
            order = np.lexsort((d, end))
            first = np.searchsorted(end[order], end[order], side="left")
            rank = np.empty(len(i), np.intp)
            rank[order] = np.arange(len(i)) - first
            keep |= rank < orca.neighbours
        radius = 2.0 * (self.robot.half_diagonal + orca.margin)
        return reciprocal.reciprocal_rows(
            xy, vel, heading, i[keep], j[keep], radius, orca.horizon, p.dynamics.lever_arm
        )

    def _backoff(
        self,
        stuck: NDArray[np.bool_],
        draw: NDArray[np.bool_],
        bodies: BodyPairs,
        memory: ControllerMemory,
    ) -> Array | None:
        """Seconds each robot has left backing out of a knot (default; None when off).

        A robot is pinned when it is stuck (eq. 9) and its last command was still
        (|v| < ``knot.pinned_speed``, |omega| < ``knot.pinned_turn``; in a knot, the
        safety filter's). A pinned robot that draws an eq. 9 disturbance and yields in its
        knot with robots of other formations (:func:`conflict.knot_yield`) backs off for
        ``knot.hold`` seconds."""
        p, k = self.params, self.params.knot
        if k.speed == 0.0:
            return None
        n = stuck.shape[0]
        left = np.zeros(n) if memory.backoff is None else np.maximum(memory.backoff - p.dt, 0.0)
        still = (np.abs(memory.v) < k.pinned_speed) & (np.abs(memory.omega) < k.pinned_turn)
        pinned = stuck & still & (left <= 0.0)
        group = self.group if len(self.group) else np.zeros(n, np.intp)
        other = group[bodies.i] != group[bodies.j]
        knot = conflict.knot_yield(
            pinned, bodies.i[other], bodies.j[other], bodies.clear[other], k.touch
        )
        return np.where(draw & pinned & knot, k.hold, left)

    def _wall_pin(
        self,
        stuck: NDArray[np.bool_],
        draw: NDArray[np.bool_],
        oc: Array,
        on: Array,
        heading: Array,
        memory: ControllerMemory,
        backoff: Array | None,
    ) -> Array | None:
        """Seconds each robot has left of its wall-pin escape (default; None when off).

        A robot pinned as in the knot rule (stuck, last command still, neither a knot
        back-off nor an escape running) with an obstacle closer than
        ``safety.obstacle_reserve + pin.reach``, its nose turned into that nearest
        obstacle's face by at most ``pin.heading``, that draws an eq. 9 disturbance
        escapes for ``pin.back + pin.turn`` seconds."""
        p, k, pin = self.params, self.params.knot, self.params.pin
        if pin.speed == 0.0:
            return None
        n = stuck.shape[0]
        left = np.zeros(n) if memory.escape is None else np.maximum(memory.escape - p.dt, 0.0)
        knot_left = np.zeros(n) if backoff is None else backoff
        still = (np.abs(memory.v) < k.pinned_speed) & (np.abs(memory.omega) < k.pinned_turn)
        pinned = stuck & still & (np.maximum(left, knot_left) <= 0.0)
        if oc.shape[1] == 0:
            return left
        nearest = np.argmin(oc, axis=1)
        near = oc[np.arange(n), nearest] < p.safety.obstacle_reserve + pin.reach
        face = np.sum(heading * on[np.arange(n), nearest], axis=1)
        into = (face <= 0.0) & (face >= -np.sin(pin.heading))
        return np.where(draw & pinned & near & into, pin.back + pin.turn, left)

    def _wall_pin_command(
        self, escape: Array, heading: Array, oc: Array, on: Array
    ) -> tuple[Array, Array]:
        """(v, omega) of the wall-pin escape: straight along the heading away from the
        nearest obstacle at ``pin.speed`` while more than ``pin.turn`` s are left, then a
        turn in place at ``pin.turn_rate``, nose away, until the heading points
        ``pin.angle`` away from the obstacle's face."""
        pin = self.params.pin
        n = heading.shape[0]
        if oc.shape[1] == 0:
            return np.zeros(n), np.zeros(n)
        normal = on[np.arange(n), np.argmin(oc, axis=1)]
        away = np.sum(heading * normal, axis=1)
        jh = np.stack([-heading[:, 1], heading[:, 0]], axis=1)
        side = np.where(np.sum(jh * normal, axis=1) >= 0.0, 1.0, -1.0)
        backing = escape > pin.turn
        v = np.where(backing, np.where(away >= 0.0, pin.speed, -pin.speed), 0.0)
        turning = ~backing & (away < np.sin(pin.angle))
        return v, np.where(turning, side * pin.turn_rate, 0.0)

    def _passing(
        self, xy: Array, f_att: Array, i: Index, j: Index, target: Array | None = None
    ) -> Array:
        """Keep-right force between robots of different formations (default); with
        ``passing.on_way`` each robot only against a robot on its way to its target."""
        p = self.params
        if p.passing.gain == 0.0 or len(i) == 0:
            return np.zeros_like(xy)
        group = self.group if len(self.group) else np.zeros(xy.shape[0], np.intp)
        other = group[i] != group[j]
        lane = 2.0 * (self.robot.half_diagonal + p.passing.margin) if p.passing.on_way else 0.0
        return forces.passing_force(
            xy, f_att, i[other], j[other], p.passing.gain, p.passing.distance, target, lane
        )

    def _deadlock(
        self,
        state: FleetState,
        slots: SlotTargets,
        base: Array,
        memory: ControllerMemory,
        rng: np.random.Generator,
    ) -> tuple[NDArray[np.bool_], Array, Array, NDArray[np.bool_]]:
        """Eq. 9: who is stuck, the disturbance in force, how long it is held and who
        drew a fresh one this tick."""
        p, n = self.params, state.n
        error = np.linalg.norm(slots.xy - state.xy, axis=1)  # to the (relaxed) slot
        progress = np.linalg.norm(state.xy - memory.history[memory.head], axis=1)
        full = memory.filled >= memory.history.shape[0]
        stuck = conflict.deadlock_mask(
            np.linalg.norm(base, axis=1),
            error,
            progress,
            full,
            p.conflict.away,
            p.conflict.force,
            p.conflict.progress,
        )
        hold = np.maximum(memory.hold - p.dt, 0.0)
        draw = stuck & (hold <= 0.0)
        disturbance = np.where(hold[:, None] > 0, memory.disturbance, 0.0)
        if np.any(draw):
            fresh = conflict.random_disturbance(n, p.conflict.tau, rng)
            disturbance = np.where(draw[:, None], fresh, disturbance)
            hold = np.where(draw, p.conflict.hold, hold)
        return stuck, disturbance, hold, draw


@dataclass(frozen=True)
class BodyPairs:
    """Footprint clearances of K robot pairs (i, j): clear (K,) m, normal (K, 2) from j's
    body towards i's, point_i / point_j (K, 2) the nearest points on each body."""

    i: Index
    j: Index
    clear: Array
    normal: Array
    point_i: Array
    point_j: Array


def obstacle_clearance(
    body: Array, obstacles: geometry.Shapes, body_radius: float = 0.0
) -> tuple[Array, Array, Array]:
    """Body-to-surface clearance (N, K), m, unit normals (N, K, 2) from each obstacle
    towards each robot, and the nearest points on the robots (N, K, 2).
    ``body`` (N, 4, 2) footprint cores, rounded by ``body_radius`` (m)."""
    n, k = body.shape[0], len(obstacles)
    if k == 0:
        return np.zeros((n, 0)), np.zeros((n, 0, 2)), np.zeros((n, 0, 2))
    ii = np.repeat(np.arange(n), k)
    kk = np.tile(np.arange(k), n)
    c, nrm, pa, _ = geometry.clearance(
        body[ii], np.full(n * k, body_radius), obstacles.vertices[kk], obstacles.radius[kk]
    )
    return c.reshape(n, k), nrm.reshape(n, k, 2), pa.reshape(n, k, 2)


def _take(slots: SlotTargets, index: Index) -> SlotTargets:
    """The slot targets reordered so that robot r gets slot ``index[r]``."""
    return SlotTargets(
        slots.xy[index], slots.vel[index], slots.acc[index], slots.heading[index], slots.rate[index]
    )
