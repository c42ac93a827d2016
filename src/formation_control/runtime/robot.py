"""One lower computer: a robot's plant, encoders and sonar ring, driven by the wheel
commands it receives.

Each tick k (at ``start + k dt``) the robot first executes the command it holds over
the last period (over every period since its last tick when it fell behind; the plant
of :mod:`formation_control.sim.plant`, through the noise model's latency), then
publishes what it measures: ``/robot_i/odom`` (the measured pose with its covariance
and the encoder velocity), ``/tf`` (map -> robot_i/base_link), the sonar readings
``/robot_i/sonar_k`` at the ring's rate, and, being a simulated robot, its true pose on
``/robot_i/ground_truth`` (for scoring only; the controller never reads it).

Safety, as a ROS 2 base controller does it:

* a command watchdog: with no accepted command for ``cmd_timeout`` the wheels are
  driven to zero (through the drivers' acceleration limit);
* the robot's own limits: the body speed and turn rate are clipped to the robot's,
  then every wheel to its speed and acceleration limits (the plant's drivers);
* a command is dropped, and counted, when malformed (attachment, CDR, non-finite
  values), older than ``max_age`` by its stamp, or not newer than the last accepted
  one by its publisher's sequence number (or, from another publisher, its stamp).
"""

from __future__ import annotations

import dataclasses
import math
import threading
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from formation_control.laws.dynamics import wheel_speeds
from formation_control.model.state import FleetState
from formation_control.runtime import names, wire
from formation_control.runtime.clock import Clock
from formation_control.runtime.transport import Bus, Lossy
from formation_control.sim.plant import DiffDrivePlant
from formation_control.sim.sensing import Sensing
from formation_control.sim.sensors import beam_angles
from formation_control.sim.setup import Setup


@dataclass(frozen=True)
class RobotSafety:
    """Command watchdog and freshness limits of the lower computer, s."""

    cmd_timeout: float = 0.25
    max_age: float | None = 0.25  # None: no stamp check (clocks not synchronised)


DEFAULT_SAFETY = RobotSafety()


@dataclass
class CommandCounts:
    received: int = 0
    accepted: int = 0
    malformed: int = 0
    stale: int = 0
    out_of_order: int = 0
    lost: int = 0
    watchdog_ticks: int = 0


def one_robot_setup(setup: Setup, i: int, initial: FleetState | None = None) -> Setup:
    """``setup`` reduced to robot i (from ``initial`` when given, a 1-robot state)."""
    if not 0 <= i < setup.n:
        raise ValueError(f"robot id {i}: the scenario has robots 0-{setup.n - 1}")
    s = setup.initial
    start = initial or FleetState(
        s.xy[i : i + 1], s.theta[i : i + 1], s.v[i : i + 1], s.omega[i : i + 1]
    )
    return dataclasses.replace(
        setup,
        offsets=setup.offsets[i : i + 1],
        group=setup.group[i : i + 1],
        initial=start,
        leader_robots=(),
    )


@dataclass
class RobotNode:
    """Robot ``index`` of ``setup`` on ``bus``; call :meth:`tick` at ``start + k dt``."""

    setup: Setup
    index: int
    dt: float
    seed: int
    bus: Bus
    clock: Clock
    start: float
    safety: RobotSafety = DEFAULT_SAFETY
    initial: FleetState | None = None
    loss: float = 0.0
    counts: CommandCounts = field(default_factory=CommandCounts)
    latencies: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        i, setup = self.index, self.setup
        self.own = one_robot_setup(setup, i, self.initial)
        self.plant = DiffDrivePlant(setup.robot, setup.noise)
        self.sensing = Sensing(self.own, self.plant, self.dt)
        seq = np.random.SeedSequence(self.seed, spawn_key=(1000 + i,))
        self.rng_sense, self.rng_act, rng_loss = (np.random.default_rng(s) for s in seq.spawn(3))
        self.state = self.own.initial
        self.last_tick: int | None = None
        self.exec_l, self.exec_r = np.zeros(1), np.zeros(1)
        zero = (np.zeros(1), np.zeros(1))
        self.queue: deque[tuple[Any, Any]] = deque([zero] * setup.noise.latency_ticks)
        self._lock = threading.Lock()
        self._cmd: tuple[float, float, float] | None = None  # v, omega, received at
        self._cmd_stamp = -1
        self._last_seq: dict[bytes, int] = {}
        self.distro = self.bus.distro
        self.pub_odom = self.bus.publisher(names.odom(i), wire.ODOMETRY)
        self.pub_truth = self.bus.publisher(names.ground_truth(i), wire.ODOMETRY, block=True)
        self.pub_tf = self.bus.publisher(names.TF, wire.TF)
        ring = self.sensing.ring
        count = ring.count if ring is not None else 0
        self.pub_sonar = [self.bus.publisher(names.sonar(i, k), wire.RANGE) for k in range(count)]
        callback: Any = self.on_command
        if self.loss > 0:
            callback = self.lossy = Lossy(self.on_command, self.loss, rng_loss)
        self.bus.subscribe(names.cmd_vel(i), wire.TWIST, callback)

    # ------------------------------------------------------------------ commands

    def on_command(self, payload: bytes, attachment: bytes | None) -> None:
        """A sample on ``/robot_i/cmd_vel``: accepted, or dropped and counted."""
        c = self.counts
        with self._lock:
            c.received += 1
            try:
                att = wire.Attachment.decode(attachment)
                v, w = wire.decode_twist(payload, self.distro)
            except wire.WireError:
                c.malformed += 1
                return
            now = self.clock.now()
            age = now - att.stamp_ns * 1e-9
            if self.safety.max_age is not None and age > self.safety.max_age:
                c.stale += 1
                return
            last = self._last_seq.get(att.gid)
            if (last is not None and att.sequence <= last) or att.stamp_ns < self._cmd_stamp:
                c.out_of_order += 1
                return
            self._last_seq[att.gid] = att.sequence
            self._cmd_stamp = att.stamp_ns
            self._cmd = (v, w, now)
            c.accepted += 1
            self.latencies.append(age)

    def command(self) -> tuple[float, float]:
        """The (v, omega) to execute now: the last accepted command within its limits,
        or zero when the watchdog has fired."""
        rb = self.setup.robot
        with self._lock:
            cmd = self._cmd
        if cmd is None or self.clock.now() - cmd[2] > self.safety.cmd_timeout:
            self.counts.watchdog_ticks += 1
            return 0.0, 0.0
        v = min(max(cmd[0], -rb.speed_max), rb.speed_max)
        w = min(max(cmd[1], -rb.omega_max), rb.omega_max)
        return v, w

    # ---------------------------------------------------------------------- tick

    def tick(self, k: int) -> None:
        """Execute the held command over every period since the last tick (none at the
        first), then publish the state at tick k. A robot that fell behind integrates
        the periods it missed but publishes only the present."""
        if self.last_tick is not None:
            for _ in range(self.last_tick, k):
                self._step()
        self.last_tick = k
        measured, _, ranges = self.sensing.observe(k, self.state, self.rng_sense)
        self.publish(k, measured, ranges)

    def _step(self) -> None:
        v, w = self.command()
        left, right = wheel_speeds(np.array([v]), np.array([w]), self.setup.robot.wheel_base)
        self.queue.append((left, right))
        apply_l, apply_r = self.queue.popleft()
        self.state, self.exec_l, self.exec_r = self.plant.step(
            self.state, apply_l, apply_r, self.exec_l, self.exec_r, self.dt, self.rng_act
        )
        self.sensing.after_step(self.state, self.rng_sense)

    def publish(self, k: int, measured: FleetState, ranges: Any) -> None:
        i, d = self.index, self.distro
        stamp = int(round((self.start + k * self.dt) * 1e9))
        nz = self.setup.noise
        mine = wire.Pose2D(
            stamp,
            float(measured.xy[0, 0]),
            float(measured.xy[0, 1]),
            float(measured.theta[0]),
            float(measured.v[0]),
            float(measured.omega[0]),
        )
        base = names.base_link(i)
        self.pub_odom.put(
            wire.encode_odometry(
                mine, names.WORLD, base, nz.position_sigma**2, nz.heading_sigma**2, d
            )
        )
        s = self.state
        truth = wire.Pose2D(
            stamp,
            float(s.xy[0, 0]),
            float(s.xy[0, 1]),
            float(s.theta[0]),
            float(s.v[0]),
            float(s.omega[0]),
        )
        self.pub_truth.put(wire.encode_odometry(truth, names.WORLD, base, distro=d))
        self.pub_tf.put(wire.encode_tf(stamp, names.WORLD, base, mine.x, mine.y, mine.theta, d))
        ring = self.sensing.ring
        if ring is not None and ranges is not None and k % self.sensing.every == 0:
            fov = math.radians(ring.cone_deg)
            for kk, pub in enumerate(self.pub_sonar):
                pub.put(
                    wire.encode_range(
                        stamp,
                        names.sonar_frame(i, kk),
                        float(ranges[0, kk]),
                        fov,
                        0.02,
                        ring.max_range,
                        ring.noise**2,
                        d,
                    )
                )

    def warm_up(self) -> None:
        """Load the compiled plant, sensing and serialisers before the run (a throwaway
        sensing state and streams: the run's own are left untouched), every function
        a tick calls included, so that the first ticks cost no compilation."""
        rng = np.random.default_rng(0)
        z = np.zeros(1)
        left, right = wheel_speeds(z, z, self.setup.robot.wheel_base)
        state, _, _ = self.plant.step(self.state, left, right, z, z, self.dt, rng)
        sensing = Sensing(self.own, self.plant, self.dt)
        sensing.after_step(state, rng)
        sensing.observe(0, state, rng)
        wire.encode_odometry(wire.Pose2D(0, 0.0, 0.0, 0.0, 0.0, 0.0), "a", "b", distro=self.distro)
        wire.decode_twist(wire.encode_twist(0.0, 0.0, self.distro), self.distro)
        wire.encode_tf(0, "a", "b", 0.0, 0.0, 0.0, self.distro)
        if self.pub_sonar:
            wire.encode_range(0, "a", 0.0, 0.1, 0.0, 1.0, 0.0, self.distro)

    def stats(self) -> dict[str, Any]:
        lat = np.asarray(self.latencies)
        counts = dataclasses.asdict(self.counts)
        if hasattr(self, "lossy"):
            counts["lost"] = self.lossy.dropped
        return {
            "robot": self.index,
            "commands": counts,
            "latency_s": lat.tolist(),
            "beams_rad": beam_angles(self.sensing.ring).tolist() if self.sensing.ring else [],
        }
