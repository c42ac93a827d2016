"""The upper computer: the fleet controller fed by the network.

Each tick k (at ``start + (k + 1/2) dt``, half a period after the robots publish) the
node takes the latest ``/robot_i/odom`` of every robot, the slots at ``t = k dt``
and the obstacles (the scenario's map, or with sonars the points the rings reported
over the last 3 s, grouped as :mod:`formation_control.sim.sensing` does), runs the
same :class:`~formation_control.control.fleet.FleetController` as the simulator, and
publishes each robot's command on ``/robot_i/cmd_vel`` and its slot on
``/robot_i/slot``.

The states (and sonar ranges) wait on the bus and are taken in bulk at the start of a
tick (``Bus.poll``), in the tick's thread, a state's time of receipt being that tick's.
A robot whose state is older than ``state_timeout`` leaves the fleet the controller
steers: it is told to stop, the others see it as an obstacle at its last reported
footprint, and the controller runs on the robots left (the memory of the rules starts
afresh whenever that set changes). It rejoins with its next fresh state. Malformed
states (attachment, CDR, non-finite values) and states not newer than the last one are
dropped and counted.
"""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from formation_control import geometry
from formation_control.control.fleet import FleetController
from formation_control.control.memory import ControllerMemory
from formation_control.model import ControllerParams
from formation_control.model.state import FleetState, SlotTargets
from formation_control.runtime import names, wire
from formation_control.runtime.clock import Clock
from formation_control.runtime.transport import Bus, Lossy
from formation_control.sim.sensors import points_to_shapes, sonar_points
from formation_control.sim.setup import Setup

SONAR_MEMORY = 3.0  # s of sonar points pooled into obstacle estimates (as the simulator)
DIAGNOSTICS = ("attraction", "neighbour", "obstacle", "disturbance", "feedback", "total")
FLAGS = ("deadlocked", "new_deadlocks", "feedback_active", "governed")


@dataclass
class StateCounts:
    received: int = 0
    accepted: int = 0
    malformed: int = 0
    out_of_order: int = 0
    lost: int = 0


def footprint(setup: Setup, xy: np.ndarray, theta: float) -> geometry.Shapes:
    """A robot's footprint at a pose, as an obstacle shape."""
    rb = setup.robot
    box = geometry.rectangle(xy, rb.length, rb.width, theta)
    return geometry.Shapes(box.vertices, np.array([rb.radius]), box.kind)


def take(slots: SlotTargets, idx: np.ndarray) -> SlotTargets:
    return SlotTargets(
        slots.xy[idx], slots.vel[idx], slots.acc[idx], slots.heading[idx], slots.rate[idx]
    )


@dataclass
class ControllerNode:
    """The fleet controller of ``setup`` on ``bus``; call :meth:`tick` each period."""

    setup: Setup
    params: ControllerParams
    seed: int
    bus: Bus
    clock: Clock
    start: float
    ticks: int
    state_timeout: float = 0.3
    loss: float = 0.0
    counts: StateCounts = field(default_factory=StateCounts)

    def __post_init__(self) -> None:
        setup, n = self.setup, self.setup.n
        self.dt = self.params.dt
        self.rng = np.random.default_rng(np.random.SeedSequence(self.seed).spawn(3)[0])
        self._lock = threading.Lock()
        self.xy, self.theta = np.zeros((n, 2)), np.zeros(n)
        self.v, self.omega = np.zeros(n), np.zeros(n)
        self.rx = np.full(n, -np.inf)  # clock time each robot's state arrived
        self.stamp = np.full(n, -1, dtype=np.int64)
        ring = setup.sensors.sonar if setup.sensors.kind == "sonar" else None
        self.ring = ring
        self.ranges = np.full((n, ring.count if ring else 0), ring.max_range if ring else 0.0)
        self.fresh_ranges = np.zeros(n, dtype=bool)
        self.points: deque[tuple[float, np.ndarray]] = deque()
        self.sensed = geometry.empty_shapes()
        self.active: tuple[int, ...] = ()
        self.track = setup.new_track()  # robot leaders: filtered heading, driven path
        self.ctrl: FleetController | None = None
        self.memory: ControllerMemory | None = None
        self._obstacles: tuple[tuple[int, ...], geometry.Shapes] | None = None
        rng_loss = np.random.default_rng(np.random.SeedSequence(self.seed).spawn(4)[3])
        self.pub_cmd = [self.bus.publisher(names.cmd_vel(i), wire.TWIST) for i in range(n)]
        self.pub_slot = [
            self.bus.publisher(names.slot(i), wire.POSE_STAMPED, block=True) for i in range(n)
        ]
        self.lossy = []
        for i in range(n):
            cb: Any = self._on_odom(i)
            if self.loss > 0:
                cb = Lossy(cb, self.loss, rng_loss)
                self.lossy.append(cb)
            self.bus.subscribe(names.odom(i), wire.ODOMETRY, cb, polled=True)
            for k in range(self.ranges.shape[1]):
                on_range = self._on_range(i, k)
                self.bus.subscribe(names.sonar(i, k), wire.RANGE, on_range, polled=True)
        self.diag = {name: np.zeros((self.ticks, n, 2)) for name in DIAGNOSTICS}
        self.diag.update({name: np.zeros((self.ticks, n), dtype=bool) for name in FLAGS})
        self.steered = np.zeros((self.ticks, n), dtype=bool)
        self.compute_s: list[float] = []

    # -------------------------------------------------------------------- inputs

    def _on_odom(self, i: int) -> Any:
        def on_odom(payload: bytes, attachment: bytes | None) -> None:
            c = self.counts
            with self._lock:
                c.received += 1
                try:
                    wire.Attachment.decode(attachment)
                    pose = wire.decode_odometry(payload, self.bus.distro)
                except wire.WireError:
                    c.malformed += 1
                    return
                if pose.stamp_ns <= self.stamp[i]:
                    c.out_of_order += 1
                    return
                c.accepted += 1
                self.stamp[i] = pose.stamp_ns
                self.rx[i] = self.clock.now()
                self.xy[i] = pose.x, pose.y
                self.theta[i], self.v[i], self.omega[i] = pose.theta, pose.v, pose.omega

        return on_odom

    def _on_range(self, i: int, k: int) -> Any:
        def on_range(payload: bytes, attachment: bytes | None) -> None:
            try:
                wire.Attachment.decode(attachment)
                _, reading = wire.decode_range(payload, self.bus.distro)
            except wire.WireError:
                with self._lock:
                    self.counts.malformed += 1
                return
            with self._lock:
                self.ranges[i, k] = reading
                self.fresh_ranges[i] = True

        return on_range

    # --------------------------------------------------------------------- tick

    def _world(self, t: float, state: FleetState, lost: np.ndarray) -> geometry.Shapes:
        """The obstacles the controller steers around at time t."""
        base = self.setup.obstacles
        if self.ring is not None:
            with self._lock:
                new = np.flatnonzero(self.fresh_ranges)
                ranges = self.ranges[new].copy()
                self.fresh_ranges[:] = False
            if new.size:
                pts = sonar_points(state.xy[new], state.theta[new], ranges, self.ring)
                self.points.append((t, pts.vertices[:, 0, :]))
                while self.points and self.points[0][0] <= t - SONAR_MEMORY:
                    self.points.popleft()
                self.sensed = points_to_shapes(np.concatenate([p for _, p in self.points]))
                self._obstacles = None
            base = self.sensed
        key = tuple(int(i) for i in np.flatnonzero(lost))
        if self._obstacles is None or self._obstacles[0] != key:
            robots = [footprint(self.setup, state.xy[i], float(state.theta[i])) for i in key]
            self._obstacles = (key, geometry.concat(base, *robots) if robots else base)
        return self._obstacles[1]

    def tick(self, k: int) -> None:
        """One control period at t = k dt."""
        import time

        t0 = time.perf_counter()
        setup = self.setup
        self.bus.poll()  # the states and ranges received since the last tick, in bulk
        now = self.clock.now()
        with self._lock:
            state = FleetState(self.xy.copy(), self.theta.copy(), self.v.copy(), self.omega.copy())
            seen = np.isfinite(self.rx)
            fresh = seen & (now - self.rx <= self.state_timeout)
        lost = seen & ~fresh
        stop = wire.encode_twist(0.0, 0.0, self.bus.distro)
        for i in np.flatnonzero(lost):  # told to stop (I/O per robot)
            self.pub_cmd[i].put(stop)
        idx = np.flatnonzero(fresh)
        if idx.size == 0:
            return
        t = k * self.dt
        slots_all = setup.slots(t, state, self.track)
        obstacles = self._world(t, state, lost)
        mine = FleetState(state.xy[idx], state.theta[idx], state.v[idx], state.omega[idx])
        slots = take(slots_all, idx)
        if tuple(idx.tolist()) != self.active or self.ctrl is None or self.memory is None:
            self.active = tuple(idx.tolist())
            group = setup.group[idx]
            keeps = tuple(int(q) for q in np.flatnonzero(np.isin(idx, setup.keeps)))
            self.ctrl = FleetController(self.params, setup.robot, setup.offsets[idx], group, keeps)
            self.memory = self.ctrl.initial_memory(mine)
        cmd, self.memory, diag = self.ctrl.step(mine, slots, obstacles, self.memory, self.rng)
        assigned = slots.xy if diag.slot_index is None else slots.xy[diag.slot_index]
        d = self.bus.distro
        v = 0.5 * (cmd.left + cmd.right)
        w = (cmd.right - cmd.left) / setup.robot.wheel_base
        stamp = int(round((self.start + t) * 1e9))
        for j, i in enumerate(idx):  # one message per robot (I/O)
            self.pub_cmd[i].put(wire.encode_twist(float(v[j]), float(w[j]), d))
            self.pub_slot[i].put(
                wire.encode_pose_stamped(
                    stamp,
                    names.WORLD,
                    float(assigned[j, 0]),
                    float(assigned[j, 1]),
                    float(slots.heading[j]),
                    d,
                )
            )
        if k < self.ticks:
            self.steered[k, idx] = True
            for name in DIAGNOSTICS:
                self.diag[name][k, idx] = getattr(diag, name)
            for name in FLAGS:
                self.diag[name][k, idx] = getattr(diag, name)
        self.compute_s.append(time.perf_counter() - t0)

    def warm_up(self) -> None:
        """Load the compiled step and the serialisers before the run (throwaway
        controllers and streams: the run's own are left untouched), the paths of a
        robot lost to the fleet included (its footprint as an obstacle, a detour
        roadmap around it, the step on the robots left), so that the first robot late
        in a run costs a tick no compilation."""
        setup = self.setup
        state = setup.initial
        rng = np.random.default_rng(0)
        slots = setup.slots(0.0, state)
        ctrl = FleetController(self.params, setup.robot, setup.offsets, setup.group, setup.keeps)
        ctrl.step(state, slots, setup.obstacles, ctrl.initial_memory(state), rng)
        if setup.n > 1:
            rest = np.arange(1, setup.n)
            lost = footprint(setup, state.xy[0], float(state.theta[0]))
            world = geometry.concat(setup.obstacles, lost)
            mine = FleetState(state.xy[rest], state.theta[rest], state.v[rest], state.omega[rest])
            part = FleetController(self.params, setup.robot, setup.offsets[rest], setup.group[rest])
            part.step(mine, take(slots, rest), world, part.initial_memory(mine), rng)
        if self.ring is not None:
            ranges = np.full((1, self.ring.count), 0.5 * self.ring.max_range)
            pts = sonar_points(state.xy[:1], state.theta[:1], ranges, self.ring)
            points_to_shapes(pts.vertices[:, 0, :])
        pose = wire.Pose2D(0, 0.0, 0.0, 0.0, 0.0, 0.0)
        wire.decode_odometry(
            wire.encode_odometry(pose, "a", "b", distro=self.bus.distro), self.bus.distro
        )
        wire.encode_twist(0.0, 0.0, self.bus.distro)
        wire.encode_pose_stamped(0, "a", 0.0, 0.0, 0.0, self.bus.distro)

    def stop_all(self) -> None:
        """Tell every robot to stop (at shutdown)."""
        stop = wire.encode_twist(0.0, 0.0, self.bus.distro)
        for pub in self.pub_cmd:
            pub.put(stop)

    def stats(self) -> dict[str, Any]:
        counts = dict(self.counts.__dict__)
        counts["lost"] = sum(c.dropped for c in self.lossy)
        comp = np.asarray(self.compute_s)
        return {"states": counts, "compute_s": comp.tolist()}
