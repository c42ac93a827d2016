"""What crossed the network during a run, as the simulator's :class:`SimResult`.

Samples are queued as bytes while the run goes on and decoded afterwards.

The recorder subscribes, like any other node, to every robot's ground truth, odometry,
sonar readings, commands and slots, and files each sample at its tick: a stamped
message at ``k = round((stamp - start) / dt)``, a command (a Twist has no header) at
the tick its publisher stamped it in, ``floor((stamp - start) / dt)`` (the controller
publishes half a period after the robots). Gaps are filled as the physics has it: a
robot that sent nothing (dead) stood where it was last seen, at rest; a missing
command repeats the last one (the first command of a tick counts: a stop sent
at shutdown does not replace it) (zero before the first); a robot the controller did not
steer keeps the nominal slot. The controller's forces and flags come from its
diagnostics (``ControllerNode.diag``), filed by tick.
"""

from __future__ import annotations

import threading
from collections import deque
from typing import Any

import numpy as np

from formation_control.model.state import FleetState
from formation_control.runtime import names, wire
from formation_control.runtime.transport import Bus
from formation_control.sim.sensors import beam_angles
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import SimResult


def forward_fill(a: np.ndarray, valid: np.ndarray, before: Any) -> np.ndarray:
    """``a`` (T, N, ...) with each invalid row (valid (T, N)) replaced by the last valid
    one before it, or by ``before`` where there is none."""
    t = np.arange(a.shape[0])[:, None]
    last = np.maximum.accumulate(np.where(valid, t, -1), axis=0)
    out = np.take_along_axis(
        a, np.maximum(last, 0).reshape(last.shape + (1,) * (a.ndim - 2)), axis=0
    )
    missing = (last < 0).reshape(last.shape + (1,) * (a.ndim - 2))
    return np.where(missing, before, out)


class Recorder:
    """Records samples k = 0 .. samples - 1 of a run started at ``start`` (s)."""

    def __init__(self, setup: Setup, dt: float, start: float, samples: int, bus: Bus) -> None:
        self.setup, self.dt, self.start, self.samples = setup, dt, start, samples
        n, m = setup.n, samples
        ring = setup.sensors.sonar if setup.sensors.kind == "sonar" else None
        self.ring = ring
        s = ring.count if ring else 0
        self._lock = threading.Lock()
        self.truth = np.full((m, n, 5), np.nan)  # x, y, theta, v, omega
        self.measured = np.full((m, n, 3), np.nan)  # x, y, theta
        self.cmd = np.full((m, n, 2), np.nan)  # v, omega
        self.slot = np.full((m, n, 2), np.nan)
        self.sonar = np.full((m, n, s), np.nan)
        self.malformed = 0
        self.distro = bus.distro
        self._queue: deque[tuple[Any, bytes, bytes | None]] = deque()

        def later(handler: Any) -> Any:  # keep the bytes now, decode them in flush()
            return lambda payload, att: self._queue.append((handler, payload, att))

        for i in range(n):
            bus.subscribe(names.ground_truth(i), wire.ODOMETRY, later(self._pose(i, self.truth)))
            bus.subscribe(names.odom(i), wire.ODOMETRY, later(self._pose(i, self.measured)))
            bus.subscribe(names.cmd_vel(i), wire.TWIST, later(self._cmd(i)))
            bus.subscribe(names.slot(i), wire.POSE_STAMPED, later(self._slot(i)))
            for k in range(s):
                bus.subscribe(names.sonar(i, k), wire.RANGE, later(self._range(i, k)))

    def flush(self) -> None:
        """Decode and file every sample received so far (the recorder only queues bytes
        while the run goes on, to leave the machine to the nodes)."""
        while self._queue:
            handler, payload, att = self._queue.popleft()
            handler(payload, att)

    def _tick(self, stamp_ns: int, command: bool = False) -> int | None:
        x = (stamp_ns * 1e-9 - self.start) / self.dt
        k = int(np.floor(x)) if command else int(round(x))
        return k if 0 <= k < self.samples else None

    def _pose(self, i: int, into: np.ndarray) -> Any:
        def on(payload: bytes, attachment: bytes | None) -> None:
            try:
                p = wire.decode_odometry(payload, self.distro)
            except wire.WireError:
                self.malformed += 1
                return
            k = self._tick(p.stamp_ns)
            if k is not None:
                row = (p.x, p.y, p.theta, p.v, p.omega)
                with self._lock:
                    into[k, i] = row[: into.shape[2]]

        return on

    def _cmd(self, i: int) -> Any:
        def on(payload: bytes, attachment: bytes | None) -> None:
            try:
                att = wire.Attachment.decode(attachment)
                v, w = wire.decode_twist(payload, self.distro)
            except wire.WireError:
                self.malformed += 1
                return
            k = self._tick(att.stamp_ns, command=True)
            if k is not None:
                with self._lock:
                    if not np.isfinite(self.cmd[k, i, 0]):  # the tick's own, not a later stop
                        self.cmd[k, i] = v, w

        return on

    def _slot(self, i: int) -> Any:
        def on(payload: bytes, attachment: bytes | None) -> None:
            try:
                stamp, x, y = wire.decode_pose_stamped(payload, self.distro)
            except wire.WireError:
                self.malformed += 1
                return
            k = self._tick(stamp)
            if k is not None:
                with self._lock:
                    self.slot[k, i] = x, y

        return on

    def _range(self, i: int, kk: int) -> Any:
        def on(payload: bytes, attachment: bytes | None) -> None:
            try:
                stamp, reading = wire.decode_range(payload, self.distro)
            except wire.WireError:
                self.malformed += 1
                return
            k = self._tick(stamp)
            if k is not None:
                with self._lock:
                    self.sonar[k, i, kk] = reading

        return on

    def truth_missing(self) -> int:
        """(tick, robot) samples of ground truth that never arrived."""
        self.flush()
        with self._lock:
            return int(np.count_nonzero(~np.isfinite(self.truth[..., 0])))

    def last_pose(self, i: int) -> tuple[float, float, float]:
        """Robot i's last recorded true pose (x, y, theta); its start without one."""
        self.flush()
        with self._lock:
            rows = self.truth[:, i, :3]
            ok = np.flatnonzero(np.isfinite(rows[:, 0]))
            if ok.size:
                x, y, th = rows[ok[-1]]
                return float(x), float(y), float(th)
        init = self.setup.initial
        return float(init.xy[i, 0]), float(init.xy[i, 1]), float(init.theta[i])

    def result(self, diag: dict[str, np.ndarray] | None = None) -> SimResult:
        """The run as a SimResult (gaps filled as the module docstring says)."""
        self.flush()
        setup, m, n = self.setup, self.samples, self.setup.n
        with self._lock:
            truth, measured = self.truth.copy(), self.measured.copy()
            cmd, slot, sonar = self.cmd.copy(), self.slot.copy(), self.sonar.copy()
        ok = np.isfinite(truth[..., 0])
        init = setup.initial
        start = np.concatenate([init.xy, init.theta[:, None], np.zeros((n, 2))], axis=1)
        pose = forward_fill(truth[..., :3], ok, start[:, :3])
        vel = np.where(ok[..., None], truth[..., 3:], 0.0)
        meas = forward_fill(measured, np.isfinite(measured[..., 0]), pose[..., :3])
        c = forward_fill(cmd, np.isfinite(cmd[..., 0]), 0.0)
        c[-1] = c[-2] if m > 1 else 0.0
        half = 0.5 * setup.robot.wheel_base * c[..., 1]
        t = np.arange(m, dtype=np.float64) * self.dt
        has_slot = np.isfinite(slot[..., 0])
        if not has_slot.all():
            for k in np.flatnonzero(~has_slot.all(axis=1)):  # nominal slots where unsteered
                state = FleetState(pose[k, :, :2], pose[k, :, 2], vel[k, :, 0], vel[k, :, 1])
                nominal = setup.slots(float(t[k]), state).xy
                slot[k] = np.where(has_slot[k][:, None], slot[k], nominal)
        forces = {}
        flags = {}
        for name in ("attraction", "neighbour", "obstacle", "disturbance", "feedback", "total"):
            forces["f_" + name] = self._by_tick(diag, name, (m, n, 2), float)
        for name in ("deadlocked", "new_deadlocks", "feedback_active", "governed"):
            flags[name] = self._by_tick(diag, name, (m, n), bool)
        ranges = None
        if self.ring is not None:
            ranges = forward_fill(sonar, np.isfinite(sonar[..., 0]), self.ring.max_range)
        return SimResult(
            t=t,
            xy=pose[..., :2].copy(),
            theta=pose[..., 2].copy(),
            v=vel[..., 0].copy(),
            omega=vel[..., 1].copy(),
            left=c[..., 0] - half,
            right=c[..., 0] + half,
            slot_xy=slot,
            **forces,
            **flags,
            sonar_ranges=ranges,
            sonar_angles=beam_angles(self.ring) if self.ring is not None else None,
            measured_xy=meas[..., :2].copy(),
            measured_theta=meas[..., 2].copy(),
        )

    @staticmethod
    def _by_tick(
        diag: dict[str, np.ndarray] | None, name: str, shape: tuple[int, ...], dtype: Any
    ) -> np.ndarray:
        out = np.zeros(shape, dtype=dtype)
        if diag is not None and name in diag:
            src = diag[name]
            k = min(src.shape[0], shape[0])
            out[:k] = src[:k]
        return out
