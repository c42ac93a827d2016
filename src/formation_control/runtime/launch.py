"""The whole system on loopback: the controller and every robot as separate processes,
a recorder in this one, and the run's outputs from what crossed the network.

The launcher picks two free loopback ports (the controller's and its own), writes
fresh credentials (a random password, in a private temporary directory, never in the
repository) that every process must present, starts ``formation control`` and then one
``formation robot`` per robot (a few at a time, each batch once the last has said
``ready``), hands them all the same start time, and records. Faults can be injected
for tests and benchmarks: message loss, a robot killed (and restarted) at a given time,
the controller killed. When a restart is planned, a standby robot process (scenario and
compiled code loaded) waits beside the run and takes the killed robot's place, from
where it was last seen, so the restart costs no process start.
"""

from __future__ import annotations

import json
import os
import secrets
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from formation_control.runtime.clock import ScaledClock, WallClock
from formation_control.runtime.recorder import Recorder
from formation_control.runtime.transport import TransportConfig, env_domain, open_bus
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import SimResult

STARTUP_BATCH = 4  # robot processes started at once
ROS2_DISCOVERY = 2.0  # s more before the start on ros2: DDS endpoints match after ready
ROBOT_NICE = 10
"""Niceness of the robot processes: when the machine is short of cores (many robots on
few), the scheduler shares it by weight, and one controller at the default priority
among N robots at it would get 1 / (N + 1) of the machine for N times a robot's work;
at niceness 10 a robot weighs about a tenth of the controller (and of the recorder)."""
CONTROLLER_RT_PRIORITY = 10
"""Round-robin real-time priority of the controller process where the system allows it
(root, CAP_SYS_NICE or an RLIMIT_RTPRIO of at least this): the controller's threads
(its tick and Zenoh's receiving threads) then run as soon as they are runnable, ahead of
every ordinary process, the robots and other work on the machine included, so a tick
starts on time however loaded the cores are. It sleeps between ticks and needs a small
part of one core; Linux keeps 5 % of every core for ordinary processes in any case
(sched_rt_runtime_us). Elsewhere the controller keeps the default priority."""


def realtime(pid: int, priority: int = CONTROLLER_RT_PRIORITY) -> bool:
    """Make process ``pid`` (its threads started from now on too) round-robin real-time
    at ``priority``; False where the system does not allow it."""
    try:
        os.sched_setscheduler(pid, os.SCHED_RR, os.sched_param(priority))
    except (AttributeError, OSError):  # no real-time scheduling here, or not allowed
        return False
    return True


@dataclass(frozen=True)
class Faults:
    """What goes wrong during a launched run (times in run seconds)."""

    loss: float = 0.0  # fraction of states and commands dropped at random on receipt
    kill_robot: tuple[int, float] | None = None  # (robot, t): SIGKILL
    restart_robot: float | None = None  # t: start the killed robot again where it stood
    kill_controller: float | None = None  # t: SIGKILL the controller


@dataclass
class Launched:
    """A finished launched run."""

    result: SimResult
    robots: list[dict[str, Any]]  # each robot process's statistics (the last one's)
    controller: dict[str, Any]
    events: dict[str, float] = field(default_factory=dict)  # fault -> run time it happened
    start: float = 0.0
    truth_missing: int = 0  # (tick, robot) samples of ground truth that never arrived


def free_port() -> int:
    """A TCP port free on 127.0.0.1 right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def write_credentials(folder: Path) -> Path:
    """A fresh ``user:password`` file readable by its owner only."""
    path = folder / "credentials"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(f"formation:{secrets.token_urlsafe(24)}\n")
    return path


class _Child:
    """One node process: its stdin for the start line, a thread reading its stdout."""

    def __init__(
        self, name: str, argv: list[str], log: IO[str], nice: int = 0, rt: bool = False
    ) -> None:
        self.name = name
        self.proc = subprocess.Popen(
            argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log, text=True
        )
        # right after the start, before the child opens its session: Zenoh's threads,
        # started later, inherit the policy
        self.realtime = rt and realtime(self.proc.pid)
        if nice:
            try:  # from here, not in the child before exec: this process has threads
                os.setpriority(
                    os.PRIO_PROCESS, self.proc.pid, os.getpriority(os.PRIO_PROCESS, 0) + nice
                )
            except (AttributeError, OSError):  # no priorities on this system
                pass
        self.ready = threading.Event()
        self.standby = threading.Event()  # a standby robot waiting for its assignment
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        try:
            for line in self.proc.stdout:
                if line.strip() == "ready":
                    self.ready.set()
                elif line.strip() == "standby":
                    self.standby.set()
        except (ValueError, OSError):  # the pipe was closed under the reader
            pass

    def start(self, t: float) -> None:
        self._say(f"start {t!r}")

    def assign(self, robot: int, pose: str) -> None:
        """Make a standby robot ``robot``, starting from ``pose`` (X,Y,THETA)."""
        self.name = f"robot_{robot}"
        self._say(f"robot {robot} {pose}")

    def _say(self, line: str) -> None:
        assert self.proc.stdin is not None
        try:
            self.proc.stdin.write(line + "\n")
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError):
            pass

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        for pipe in (self.proc.stdin, self.proc.stdout):
            if pipe is not None:
                try:
                    pipe.close()
                except OSError:
                    pass


def launch(
    scenario_file: Path,
    setup: Setup,
    dt: float,
    seed: int,
    workdir: Path,
    *,
    faults: Faults = Faults(),
    rate: float = 1.0,
    ready_timeout: float = 300.0,
    extra: tuple[str, ...] = (),
    transport: str = "zenoh",
    domain: int | None = None,
) -> Launched:
    """Run the scenario in ``scenario_file`` (built as ``setup``) as processes; process
    logs and statistics go into ``workdir``. ``rate`` > 1 runs faster than real time.
    ``transport`` ``ros2``: every process on rclpy in ROS domain ``domain`` (default
    ``ROS_DOMAIN_ID``, else 0), discovered by DDS on this machine."""
    workdir.mkdir(parents=True, exist_ok=True)
    steps = int(round(setup.duration / dt))
    with tempfile.TemporaryDirectory(prefix="formation-") as secret:
        clock = WallClock()
        if transport == "ros2":
            dom = env_domain() if domain is None else domain
            settle = ROS2_DISCOVERY
            node_args = ["--transport", "ros2", "--domain", str(dom)]
            robot_net: list[str] = []
            ctl_net: list[str] = []
            bus = open_bus(TransportConfig(kind="ros2", domain=dom), clock, "recorder")
        else:
            creds = write_credentials(Path(secret))
            ctl, rec = f"tcp/127.0.0.1:{free_port()}", f"tcp/127.0.0.1:{free_port()}"
            settle = 0.0
            node_args = ["--credentials", str(creds)]
            robot_net = ["--connect", ctl, "--connect", rec]
            ctl_net = ["--listen", ctl, "--connect", rec]
            bus = open_bus(TransportConfig(listen=(rec,), credentials=creds), clock, "recorder")
        log = (workdir / "processes.log").open("w")
        children: dict[str, _Child] = {}
        try:
            recorder = Recorder(setup, dt, 0.0, steps + 1, bus)
            base = [sys.executable, "-m", "formation_control"]
            common = [
                "--seed",
                str(seed),
                *node_args,
                "--wait-start",
                "--rate",
                repr(rate),
                "--drop",
                repr(faults.loss),
                *extra,
            ]

            def robot_argv(i: int | None) -> list[str]:
                who = ["--id", str(i)] if i is not None else ["--standby"]
                name = f"robot_{i}" if i is not None else "standby"
                return [
                    *base,
                    "robot",
                    str(scenario_file),
                    *who,
                    *common,
                    *robot_net,
                    "--stats",
                    str(workdir / f"{name}.json"),
                ]

            children["controller"] = _Child(
                "controller",
                [
                    *base,
                    "control",
                    str(scenario_file),
                    *common,
                    *ctl_net,
                    "--stats",
                    str(workdir / "controller.json"),
                    "--diagnostics",
                    str(workdir / "diagnostics.npz"),
                ],
                log,
                rt=True,
            )
            _wait_ready(children, ready_timeout)
            # robots in small batches: 50 processes loading compiled code at once would
            # starve each other (and the controller) of the machine's cores
            for first in range(0, setup.n, STARTUP_BATCH):
                batch = {}
                for i in range(first, min(first + STARTUP_BATCH, setup.n)):
                    batch[f"robot_{i}"] = _Child(f"robot_{i}", robot_argv(i), log, ROBOT_NICE)
                children.update(batch)
                _wait_ready(batch, ready_timeout)
            spare = None
            if faults.kill_robot is not None and faults.restart_robot is not None:
                spare = _Child("standby", robot_argv(None), log, ROBOT_NICE)
                _wait_ready({"standby": spare}, ready_timeout, spare.standby)
            start = time.time() + 1.0 + settle
            recorder.start = start
            for child in children.values():
                child.start(start)
            run_clock = ScaledClock(start, rate) if rate != 1.0 else clock
            events = _run_faults(children, faults, run_clock, start, recorder, spare, ready_timeout)
            run_clock.sleep_until(start + setup.duration + 4 * dt)
            _finish(children, timeout=30.0 + 0.05 * setup.n)
        finally:
            for child in children.values():
                child.kill()
            bus.close()
            log.close()
    diag = _load_diag(workdir / "diagnostics.npz")
    robots = [_load_json(workdir / f"robot_{i}.json") for i in range(setup.n)]
    if "restart_robot" in events and faults.kill_robot is not None:
        robots[faults.kill_robot[0]] = _load_json(workdir / "standby.json")
    result = recorder.result(diag)
    return Launched(
        result,
        robots,
        _load_json(workdir / "controller.json"),
        events,
        start,
        recorder.truth_missing(),
    )


def _wait_ready(
    children: dict[str, _Child], timeout: float, event: threading.Event | None = None
) -> None:
    """Wait for every child to say ``ready`` (or to set ``event``)."""
    deadline = time.time() + timeout
    for child in children.values():
        while not (event or child.ready).wait(0.2):
            if child.proc.poll() is not None:
                raise RuntimeError(
                    f"{child.name} exited with status {child.proc.returncode} before it was "
                    "ready (see processes.log)"
                )
            if time.time() > deadline:
                raise RuntimeError(f"{child.name} was not ready after {timeout:.0f} s")


def _run_faults(
    children: dict[str, _Child],
    faults: Faults,
    clock: Any,
    start: float,
    recorder: Recorder,
    spare: _Child | None,
    ready_timeout: float,
) -> dict[str, float]:
    """Inject the faults at their times; returns when each happened (run seconds):
    ``restart_requested`` when the standby ``spare`` was told to replace the killed
    robot, ``restart_robot`` when it was ready."""
    plan: list[tuple[float, str]] = []
    if faults.kill_robot is not None:
        plan.append((faults.kill_robot[1], "kill_robot"))
        if faults.restart_robot is not None:
            plan.append((faults.restart_robot, "restart_robot"))
    if faults.kill_controller is not None:
        plan.append((faults.kill_controller, "kill_controller"))
    events: dict[str, float] = {}
    for when, what in sorted(plan):
        clock.sleep_until(start + when)
        if what == "kill_controller":
            children["controller"].kill()
        elif what == "kill_robot" and faults.kill_robot is not None:
            children[f"robot_{faults.kill_robot[0]}"].kill()
        elif what == "restart_robot" and faults.kill_robot is not None and spare is not None:
            i = faults.kill_robot[0]
            x, y, th = recorder.last_pose(i)
            events["restart_requested"] = clock.now() - start
            spare.assign(i, f"{x!r},{y!r},{th!r}")
            children[f"robot_{i}"] = child = spare
            if not child.ready.wait(ready_timeout):
                raise RuntimeError(f"restarted robot_{i} was not ready")
            child.start(start)
        events[what] = clock.now() - start
    return events


def _finish(children: dict[str, _Child], timeout: float) -> None:
    """Wait for the processes to end by themselves; SIGTERM, then SIGKILL, stragglers."""
    deadline = time.time() + timeout
    for child in children.values():
        try:
            child.proc.wait(max(0.1, deadline - time.time()))
        except subprocess.TimeoutExpired:
            child.proc.send_signal(signal.SIGTERM)
            try:
                child.proc.wait(5.0)
            except subprocess.TimeoutExpired:
                child.kill()


def _load_json(path: Path) -> dict[str, Any]:
    try:
        return dict(json.loads(path.read_text()))
    except (OSError, ValueError):
        return {}


def _load_diag(path: Path) -> dict[str, np.ndarray] | None:
    try:
        with np.load(path) as data:
            return {k: data[k] for k in data.files}
    except (OSError, ValueError):
        return None
