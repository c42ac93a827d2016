"""The runtime over real Zenoh sessions on loopback (ports chosen free at test time):
authentication, ROS 2 graph tokens, and one short launched run against the simulator."""

from __future__ import annotations

import time

import pytest

zenoh = pytest.importorskip("zenoh")

from formation_control.runtime import names, wire  # noqa: E402
from formation_control.runtime.clock import WallClock  # noqa: E402
from formation_control.runtime.launch import free_port, write_credentials  # noqa: E402
from formation_control.runtime.transport import TransportConfig, ZenohBus  # noqa: E402
from launch_checks import assert_launch_matches_run  # noqa: E402


def _wait(pred, timeout=10.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if pred():
            return True
        time.sleep(0.05)
    return pred()


def test_a_peer_without_credentials_delivers_no_command_and_reads_no_state(tmp_path):
    creds = write_credentials(tmp_path)
    wrong = tmp_path / "wrong"
    wrong.write_text("formation:not-the-password\n")
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    clock = WallClock()
    robot = ZenohBus(TransportConfig(listen=(endpoint,), credentials=creds), clock, "robot_0")
    buses = [robot]
    try:
        commands: dict[str, list[bytes]] = {"friend": [], "intruder": []}
        robot.subscribe(
            names.cmd_vel(0),
            wire.TWIST,
            lambda p, a: commands["friend" if p == b"F" else "intruder"].append(p),
        )
        state = robot.publisher(names.odom(0), wire.ODOMETRY)
        peers = {}
        for name, cfg in {
            "friend": TransportConfig(connect=(endpoint,), credentials=creds),
            "anonymous": TransportConfig(connect=(endpoint,)),
            "wrong": TransportConfig(connect=(endpoint,), credentials=wrong),
        }.items():
            bus = ZenohBus(cfg, clock, name)
            buses.append(bus)
            got: list[bytes] = []
            bus.subscribe(names.odom(0), wire.ODOMETRY, lambda p, a, got=got: got.append(p))
            peers[name] = (bus.publisher(names.cmd_vel(0), wire.TWIST), got)

        def exchange():
            state.put(b"S")
            peers["friend"][0].put(b"F")
            peers["anonymous"][0].put(b"X")
            peers["wrong"][0].put(b"X")
            return len(commands["friend"]) >= 5 and len(peers["friend"][1]) >= 5

        assert _wait(exchange, timeout=20.0), "the authenticated peer never got through"
        for _ in range(10):  # a little longer, for anything late from the others
            exchange()
            time.sleep(0.05)
        assert commands["intruder"] == []
        assert peers["anonymous"][1] == [] and peers["wrong"][1] == []
    finally:
        for bus in buses:
            bus.close()


def test_a_polled_subscription_delivers_at_poll_in_order_and_in_the_polling_thread():
    import threading

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    clock = WallClock()
    ctl = ZenohBus(TransportConfig(listen=(endpoint,)), clock, "controller")
    robot = ZenohBus(TransportConfig(connect=(endpoint,)), clock, "robot_0")
    try:
        polled: list[tuple[bytes, int, str]] = []
        direct: list[tuple[bytes, str]] = []

        def on_state(payload, attachment):
            seq = wire.Attachment.decode(attachment).sequence
            polled.append((payload, seq, threading.current_thread().name))

        ctl.subscribe(names.odom(0), wire.ODOMETRY, on_state, polled=True)
        ctl.subscribe(
            names.cmd_vel(0),
            wire.TWIST,
            lambda p, a: direct.append((p, threading.current_thread().name)),
        )
        state = robot.publisher(names.odom(0), wire.ODOMETRY)
        other = robot.publisher(names.cmd_vel(0), wire.TWIST)
        assert _wait(lambda: (other.put(b"C"), len(direct) > 0)[1]), "no link"
        for k in range(5):
            state.put(bytes([k]))
        other.put(b"D")
        assert _wait(lambda: direct[-1][0] == b"D")  # the states have arrived too by now
        time.sleep(0.2)
        assert polled == []  # nothing runs before the poll
        ctl.poll()
        me = threading.current_thread().name
        assert [p for p, _, _ in polled] == [bytes([k]) for k in range(5)]
        assert [s for _, s, _ in polled] == [1, 2, 3, 4, 5]
        assert {t for _, _, t in polled} == {me}
        assert all(t != me for _, t in direct)  # the others on Zenoh's own thread
        ctl.poll()
        assert len(polled) == 5  # each sample once
    finally:
        robot.close()
        ctl.close()


def test_nodes_declare_ros2_liveliness_tokens(tmp_path):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    clock = WallClock()
    node = ZenohBus(TransportConfig(listen=(endpoint,)), clock, "robot_3")
    node.publisher(names.odom(3), wire.ODOMETRY)
    viewer = zenoh.open(
        __import__("formation_control.runtime.transport", fromlist=["zenoh_config"]).zenoh_config(
            TransportConfig(connect=(endpoint,))
        )
    )
    try:
        keys: list[str] = []

        def look():
            keys[:] = [
                str(r.ok.key_expr)
                for r in viewer.liveliness().get("@ros2_lv/0/**")
                if r.ok is not None
            ]
            return any("/MP/" in k for k in keys)

        assert _wait(look, timeout=20.0)
        assert any(k.endswith("/NN/%/%/robot_3") for k in keys)
        assert any("%robot_3%odom/nav_msgs::msg::dds_::Odometry_/RIHS01_" in k for k in keys)
    finally:
        viewer.close()
        node.close()


@pytest.mark.slow
def test_formation_launch_matches_formation_run(tmp_path):
    from formation_control.cli.main import main

    scenario = tmp_path / "sim.yaml"
    assert main(["init", "simulation", str(scenario)]) == 0
    text = scenario.read_text().replace("seed: 0", "seed: 0\nduration: 6.0")
    scenario.write_text(text)
    assert main(["run", str(scenario), "--out", str(tmp_path / "run"), "--quiet"]) == 0
    assert main(["launch", str(scenario), "--out", str(tmp_path / "launch"), "--quiet"]) == 0
    assert_launch_matches_run(tmp_path / "run", tmp_path / "launch", robots=5, steps=120)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["robot", "{file}", "--id", "7"], "--id 7: the scenario has robots 0-2"),
        (["robot", "{file}", "--id", "0", "--initial", "1,2"], "--initial: expected X,Y,THETA"),
        (["control", "{file}", "--credentials", "{missing}"], "credentials file"),
        (["control", "{file}", "--config", "{config}"], "unknown transport key 'port'"),
        (["control", "{file}", "--mode", "router"], "invalid choice"),
        (["launch", "{file}", "--out", "{out}", "--drop", "1.5"], "expected a number in [0, 1)"),
        (
            ["control", "{file}", "--transport", "ros2", "--credentials", "{missing}"],
            "transport ros2: credentials is a Zenoh setting",
        ),
        (
            ["robot", "{file}", "--id", "0", "--transport", "ros2", "--connect", "tcp/1.2.3.4:1"],
            "transport ros2: connect is a Zenoh setting",
        ),
        (["control", "{file}", "--transport", "dds"], "invalid choice: 'dds'"),
    ],
)
def test_runtime_verbs_report_user_errors_in_one_line(tmp_path, capsys, argv, message):
    from formation_control.cli.main import main

    scenario = tmp_path / "entity.yaml"
    assert main(["init", "entity", str(scenario)]) == 0
    config = tmp_path / "config.yaml"
    config.write_text("transport:\n  port: 7447\n")
    capsys.readouterr()
    fill = {"file": scenario, "missing": tmp_path / "nope", "config": config,
            "out": tmp_path / "out"}  # fmt: skip
    assert main([a.format(**fill) for a in argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("formation: error: ") and message in err[0]


@pytest.mark.parametrize(
    "argv",
    [
        ["robot", "{file}", "--id", "0", "--transport", "ros2"],
        ["control", "{file}", "--transport", "ros2"],
        ["launch", "{file}", "--out", "{out}", "--transport", "ros2"],
    ],
)
def test_transport_ros2_without_rclpy_says_what_to_install(tmp_path, capsys, argv):
    import importlib.util

    if importlib.util.find_spec("rclpy") is not None:
        pytest.skip("rclpy is installed here")
    from formation_control.cli.main import main

    scenario = tmp_path / "entity.yaml"
    assert main(["init", "entity", str(scenario)]) == 0
    capsys.readouterr()
    fill = {"file": scenario, "out": tmp_path / "out"}
    assert main([a.format(**fill) for a in argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("formation: error: --transport ros2 needs")
    assert "pip install 'formation-control[ros2]'" in err[0]
    assert "ros-kilted-rclpy[fastrtps]" in err[0]
    assert not (tmp_path / "out").exists()


def test_the_controllers_real_time_priority_is_set_where_allowed_and_reported_otherwise():
    import os
    import subprocess
    import sys

    from formation_control.runtime.launch import CONTROLLER_RT_PRIORITY, realtime

    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(10)"])
    try:
        made = realtime(child.pid)
        policy = os.sched_getscheduler(child.pid)
        assert made == (policy == os.SCHED_RR)  # True exactly when it took effect
        if made:
            assert os.sched_getparam(child.pid).sched_priority == CONTROLLER_RT_PRIORITY
    finally:
        child.kill()
        child.wait()
    assert realtime(child.pid) is False  # no such process any more: refused, no raise
