"""The runtime over ROS 2 itself (``--transport ros2``, rclpy on Fast DDS): a plain rclpy
node drives one robot of a run, a launched run over DDS agrees with ``formation run``,
and the nodes' drops of malformed messages work on raw DDS samples (optional: needs
rclpy and the message packages, e.g. the PyPI builds of ROS 2 Kilted; ``make test-ros2``).

Every test runs in a ROS domain of its own (100-199, from the process id) with
discovery on this machine only."""

from __future__ import annotations

import json
import math
import os
import sys
import threading
import time

import numpy as np
import pytest

pytest.importorskip("zenoh")
rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import PoseStamped, Twist  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402

from formation_control.runtime import names, wire  # noqa: E402
from formation_control.runtime.clock import WallClock  # noqa: E402
from formation_control.runtime.launch import _Child  # noqa: E402
from formation_control.runtime.ros2_bus import Ros2Bus  # noqa: E402
from formation_control.runtime.transport import TransportConfig  # noqa: E402
from launch_checks import assert_launch_matches_run  # noqa: E402

DOMAIN = 100 + os.getpid() % 100


@pytest.fixture(autouse=True)
def _isolated(monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(DOMAIN))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def _wait(pred, timeout=10.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if pred():
            return True
        time.sleep(0.05)
    return pred()


def _scenario(tmp_path, name: str, duration: float):
    from formation_control.cli.main import main
    from formation_control.scenario import load

    path = tmp_path / f"{name}.yaml"
    assert main(["init", name, str(path)]) == 0
    lines = [x for x in path.read_text().splitlines() if not x.startswith("duration:")]
    path.write_text("\n".join([*lines, f"duration: {duration}", ""]))
    return path, load(path)


def test_ros2_bus_drops_malformed_commands_and_stamps_them_on_arrival():
    from formation_control.runtime.robot import RobotNode
    from formation_control.scenario import load_builtin

    _, setup, params, seed = load_builtin("entity")
    clock = WallClock()
    cfg = TransportConfig(kind="ros2", domain=DOMAIN)
    robot_bus, ctl_bus = Ros2Bus(cfg, clock, "robot_0"), Ros2Bus(cfg, clock, "ctl")
    try:
        robot = RobotNode(setup, 0, params.dt, seed, robot_bus, clock, clock.now())
        pub = ctl_bus.publisher(names.cmd_vel(0), wire.TWIST)
        good = wire.encode_twist(0.2, 0.1)
        assert _wait(lambda: (pub.put(good), robot.counts.accepted > 0)[1], timeout=20.0)
        time.sleep(0.3)  # the last of those in flight
        before = dict(robot.counts.__dict__)
        for payload in (b"\x00\x01\x00\x00garbage", wire.encode_twist(math.nan, 0.0), good):
            pub.put(payload)
        assert _wait(lambda: robot.counts.received >= before["received"] + 3)
        time.sleep(0.2)
        c = robot.counts
        assert c.malformed - before["malformed"] == 2
        assert c.accepted - before["accepted"] == 1
        assert robot.command() == (0.2, 0.1)
        assert max(robot.latencies) < 0.25  # stamped on arrival from DDS's source time
    finally:
        robot_bus.close()
        ctl_bus.close()


def _open_and_close(cfg: TransportConfig, clock: WallClock, name: str) -> dict:
    """A bus that hears cmd_vel 0, closed once a message has arrived: what close did."""
    got: list[bytes] = []
    bus = Ros2Bus(cfg, clock, name)
    bus.subscribe(names.cmd_vel(0), wire.TWIST, lambda p, a: got.append(p))
    arrived = _wait(lambda: len(got) > 0, timeout=20.0)
    shutdown, spinning = bus.executor.shutdown, []

    def spy(*args, **kwargs):
        spinning.append(bus._thread.is_alive())
        return shutdown(*args, **kwargs)

    bus.executor.shutdown = spy
    t0 = time.monotonic()
    bus.close()
    took = time.monotonic() - t0
    return {
        "arrived": arrived,
        "took": took,
        "alive": bus._thread.is_alive(),
        "spinning at shutdown": spinning,
        "context ok": bus.context.ok(),
    }


def test_ros2_bus_close_stops_its_spin_thread_while_messages_arrive():
    """close leaves no thread spinning and never waits out its timeout, with messages
    arriving throughout; the executor is shut down only once its spin thread has left
    (rclpy's shutdown destroys the guard condition a concurrent spin waits on, which
    once hung a robot process at exit)."""
    from formation_control.runtime import ros2_bus

    clock = WallClock()
    cfg = TransportConfig(kind="ros2", domain=DOMAIN)
    sender = Ros2Bus(cfg, clock, "sender")
    pub = sender.publisher(names.cmd_vel(0), wire.TWIST)
    stop = threading.Event()

    def flood() -> None:
        while not stop.is_set():
            pub.put(wire.encode_twist(0.1, 0.0))
            time.sleep(0.002)

    flooder = threading.Thread(target=flood, daemon=True)
    flooder.start()
    try:
        for k in range(20):
            got = _open_and_close(cfg, clock, f"listener_{k}")
            assert got["arrived"], f"round {k}: nothing arrived"
            assert got["took"] < ros2_bus.CLOSE_TIMEOUT, f"round {k}: {got}"
            want = {"alive": False, "spinning at shutdown": [False], "context ok": False}
            assert {key: got[key] for key in want} == want, f"round {k}: {got}"
    finally:
        stop.set()
        flooder.join(5.0)
        sender.close()


class PlainRobot:
    """Robot 0 as an ordinary ROS 2 node: a unicycle integrated at 20 Hz from the last
    Twist it received, published as Odometry; it also listens to its slot."""

    def __init__(self, x: float, y: float, theta: float) -> None:
        from rclpy.executors import SingleThreadedExecutor

        self.pose = np.array([x, y, theta])
        self.cmd = (0.0, 0.0)
        self.commands: list[tuple[float, float]] = []
        self.slots: list[tuple[float, float]] = []
        self.lock = threading.Lock()
        self.ctx = rclpy.Context()
        self.ctx.init(domain_id=DOMAIN)
        self.node = rclpy.create_node("plain_robot_0", context=self.ctx)
        self.pub = self.node.create_publisher(Odometry, "/robot_0/odom", 10)
        self.node.create_subscription(Twist, "/robot_0/cmd_vel", self.on_cmd, 10)
        self.node.create_subscription(PoseStamped, "/robot_0/slot", self.on_slot, 10)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def on_cmd(self, msg: Twist) -> None:
        with self.lock:
            self.cmd = (msg.linear.x, msg.angular.z)
            self.commands.append(self.cmd)

    def on_slot(self, msg: PoseStamped) -> None:
        with self.lock:
            self.slots.append((msg.pose.position.x, msg.pose.position.y))

    def step(self, dt: float) -> None:
        with self.lock:
            v, w = self.cmd
        x, y, th = self.pose
        self.pose = np.array([x + v * math.cos(th) * dt, y + v * math.sin(th) * dt, th + w * dt])
        self.publish(v, w)

    def publish(self, v: float, w: float) -> None:
        now = time.time_ns()
        msg = Odometry()
        msg.header.stamp.sec, msg.header.stamp.nanosec = now // 10**9, now % 10**9
        msg.header.frame_id, msg.child_frame_id = "map", "robot_0/base_link"
        p = msg.pose.pose
        p.position.x, p.position.y = float(self.pose[0]), float(self.pose[1])
        p.orientation.z = math.sin(self.pose[2] / 2)
        p.orientation.w = math.cos(self.pose[2] / 2)
        msg.twist.twist.linear.x, msg.twist.twist.angular.z = v, w
        self.pub.publish(msg)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        self.ctx.try_shutdown()


def test_a_plain_rclpy_node_drives_robot_0_of_a_run(tmp_path):
    duration = 8.0
    path, (_, setup, params, seed) = _scenario(tmp_path, "entity", duration)
    dt = params.dt
    steps = int(round(duration / dt))
    rb = setup.robot
    x0, y0 = setup.initial.xy[0]
    plain = PlainRobot(float(x0), float(y0), float(setup.initial.theta[0]))
    base = [sys.executable, "-m", "formation_control"]
    common = ["--transport", "ros2", "--domain", str(DOMAIN), "--wait-start"]
    log = (tmp_path / "processes.log").open("w")
    children = [
        _Child(
            "controller",
            [
                *base,
                "control",
                str(path),
                *common,
                "--stats",
                str(tmp_path / "ctl.json"),
                "--diagnostics",
                str(tmp_path / "diag.npz"),
            ],  # fmt: skip
            log,
        )
    ] + [
        _Child(
            f"robot_{i}",
            [
                *base,
                "robot",
                str(path),
                "--id",
                str(i),
                *common,
                "--stats",
                str(tmp_path / f"robot_{i}.json"),
            ],  # fmt: skip
            log,
        )
        for i in (1, 2)
    ]
    try:
        for child in children:
            assert child.ready.wait(300), f"{child.name} not ready"
        start = time.time() + 3.0  # DDS endpoints match in the meantime
        for child in children:
            child.start(start)
        t = start - 2.0
        while t < start:  # the initial pose, for the controller's first ticks
            time.sleep(max(0.0, t - time.time()))
            plain.publish(0.0, 0.0)
            t += dt
        for k in range(steps + 1):
            time.sleep(max(0.0, start + k * dt - time.time()))
            plain.step(dt)
        for child in children:
            assert child.proc.wait(60) == 0, f"{child.name} failed"
    finally:
        for child in children:
            child.kill()
        log.close()
        plain.close()
    cmds = np.array(plain.commands)
    assert len(cmds) >= 0.8 * steps, f"{len(cmds)} commands in {steps} ticks"
    v, w = cmds[:, 0], cmds[:, 1]
    assert np.isfinite(cmds).all()
    assert np.abs(v).max() > 0.05  # it was driven
    wheels = np.concatenate([v - 0.5 * w * rb.wheel_base, v + 0.5 * w * rb.wheel_base])
    assert np.abs(v).max() <= rb.speed_max + 1e-9
    assert np.abs(wheels).max() <= rb.wheel_speed_max + 1e-9
    moved = float(np.hypot(plain.pose[0] - x0, plain.pose[1] - y0))
    assert moved > 0.4, f"robot 0 moved {moved:.3f} m"  # the leader goes ~0.75 m
    slot = np.array(plain.slots[-1])
    assert float(np.hypot(*(plain.pose[:2] - slot))) < 0.1  # and it kept its slot
    ctl = json.loads((tmp_path / "ctl.json").read_text())
    assert ctl["states"]["malformed"] == 0
    with np.load(tmp_path / "diag.npz") as diag:
        steered = diag["steered"]
    assert steered[:, 0].mean() > 0.9  # robot 0's state (the node's odom) was fresh
    for i in (1, 2):
        robot = json.loads((tmp_path / f"robot_{i}.json").read_text())
        assert robot["commands"]["accepted"] >= 0.8 * steps
        assert robot["commands"]["malformed"] == 0


def test_formation_launch_over_ros2_matches_formation_run(tmp_path):
    from formation_control.cli.main import main

    path, _ = _scenario(tmp_path, "simulation", 6.0)
    assert main(["run", str(path), "--out", str(tmp_path / "run"), "--quiet"]) == 0
    argv = ["launch", str(path), "--out", str(tmp_path / "launch"), "--transport", "ros2"]
    assert main([*argv, "--quiet"]) == 0
    assert_launch_matches_run(tmp_path / "run", tmp_path / "launch", robots=5, steps=120)


def test_the_bus_refuses_definitions_of_another_distro():
    from sensor_msgs.msg import Range

    from formation_control.runtime.ros2_bus import check_definition

    check_definition(Range, wire.RANGE, "kilted")  # the installed builds' own
    with pytest.raises(ValueError, match="--distro humble: its sensor_msgs/msg/Range"):
        check_definition(Range, wire.RANGE, "humble")  # no variance field
