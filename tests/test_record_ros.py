"""Recordings as ROS 2 tools read them: every message decoded by rosbags with the
distro's definitions, frames, QoS profiles in metadata.yaml, the distro option, and the
covariance of the recorded measured pose against the noise and sensor models."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rosbags")

from rosbags.interfaces import QosDurability, QosReliability  # noqa: E402
from rosbags.rosbag2 import Reader  # noqa: E402

from bag_reading import sonar_run, yaw  # noqa: E402
from formation_control.geometry.arcs import integrate_body  # noqa: E402
from formation_control.model import RobotParams  # noqa: E402
from formation_control.model.state import FleetState  # noqa: E402
from formation_control.record import write_rosbag  # noqa: E402
from formation_control.record.distro import typestore  # noqa: E402
from formation_control.record.rosbag import TOPIC_QOS  # noqa: E402
from formation_control.sim.covariance import pose_covariance  # noqa: E402
from formation_control.sim.sensing import Sensing  # noqa: E402
from formation_control.sim.sensors import Odometry, SensorSuite  # noqa: E402
from formation_control.sim.setup import Setup  # noqa: E402
from formation_control.sim.simulator import SimResult  # noqa: E402


def decode_all(bag: Path, distro: str) -> dict[str, list[tuple[int, Any]]]:
    """Every message of the bag, decoded by rosbags with ``distro``'s definitions."""
    store = typestore(distro)
    out: dict[str, list[tuple[int, Any]]] = {}
    with Reader(bag) as reader:
        for conn, t, raw in reader.messages():
            out.setdefault(conn.topic, []).append((t, store.deserialize_cdr(raw, conn.msgtype)))
    return out


@pytest.fixture(scope="module")
def sonar_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Setup, SimResult, Path]:
    setup, result = sonar_run()
    out = write_rosbag(tmp_path_factory.mktemp("ros") / "sonar_bag", setup, result)
    return setup, result, out


def test_every_message_decodes_with_the_kilted_definitions(
    sonar_bag: tuple[Setup, SimResult, Path],
) -> None:
    setup, result, bag = sonar_bag
    msgs = decode_all(bag, "kilted")
    n, s, nt = setup.n, setup.sensors.sonar.count, len(result.t)  # type: ignore[union-attr]
    per_robot = ("odom", "ground_truth", "cmd_vel", "slot")
    topics = {"/tf", "/tf_static", "/obstacles", "/formation", "/footprints"}
    topics |= {f"/robot_{i + 1}/{t}" for i in range(n) for t in per_robot}
    topics |= {f"/robot_{i + 1}/sonar_{k + 1}" for i in range(n) for k in range(s)}
    assert set(msgs) == topics
    assert len(msgs["/tf_static"]) == 1
    # every Range names its own sonar frame, which /tf_static mounts on its robot
    (static,) = [m for _, m in msgs["/tf_static"]]
    parent = {tr.child_frame_id: tr.header.frame_id for tr in static.transforms}
    for i in range(n):
        for k in range(s):
            frame = f"robot_{i + 1}/sonar_{k + 1}"
            ranges = msgs[f"/robot_{i + 1}/sonar_{k + 1}"]
            assert len(ranges) == nt
            assert {m.header.frame_id for _, m in ranges} == {frame}
            assert parent[frame] == f"robot_{i + 1}/base_link"
            assert {m.variance for _, m in ranges} == {np.float32(0.01**2)}
    # /tf moves every base_link from the world frame, each sample, to the true pose
    for k, (_, tf) in enumerate(msgs["/tf"]):
        assert [tr.header.frame_id for tr in tf.transforms] == ["map"] * n
        assert [tr.child_frame_id for tr in tf.transforms] == [
            f"robot_{i + 1}/base_link" for i in range(n)
        ]
        got = [(tr.transform.translation.x, tr.transform.translation.y) for tr in tf.transforms]
        np.testing.assert_allclose(got, result.xy[k], rtol=0, atol=1e-12)
        th = [yaw(tr.transform.rotation) for tr in tf.transforms]
        np.testing.assert_allclose(th, result.theta[k], rtol=0, atol=1e-9)


def test_measured_pose_and_its_covariance(sonar_bag: tuple[Setup, SimResult, Path]) -> None:
    setup, result, bag = sonar_bag
    assert result.measured_xy is not None and result.measured_theta is not None
    msgs = decode_all(bag, "kilted")
    nz = setup.noise
    assert nz.position_sigma == 0.010 and nz.heading_sigma == pytest.approx(math.radians(0.5))
    expected = np.zeros((6, 6))
    expected[0, 0] = expected[1, 1] = 0.010**2
    expected[5, 5] = math.radians(0.5) ** 2
    for i in range(setup.n):
        odom = [m for _, m in msgs[f"/robot_{i + 1}/odom"]]
        assert {m.child_frame_id for m in odom} == {f"robot_{i + 1}/base_link"}
        xy = [(m.pose.pose.position.x, m.pose.pose.position.y) for m in odom]
        np.testing.assert_allclose(xy, result.measured_xy[:, i], rtol=0, atol=1e-12)
        th = [yaw(m.pose.pose.orientation) for m in odom]
        np.testing.assert_allclose(th, result.measured_theta[:, i], rtol=0, atol=1e-9)
        for m in odom:
            np.testing.assert_array_equal(np.reshape(m.pose.covariance, (6, 6)), expected)
        # the measurement is noisy: it is off the truth by about the stated sigma
        gap = result.measured_xy[:, i] - result.xy[:, i]
        assert 0.005 < float(np.std(gap)) < 0.02
        dth = (result.measured_theta[:, i] - result.theta[:, i] + np.pi) % (2 * np.pi) - np.pi
        assert 0.5 * nz.heading_sigma < float(np.std(dth)) < 2.0 * nz.heading_sigma


def test_qos_profiles_in_metadata(sonar_bag: tuple[Setup, SimResult, Path]) -> None:
    import yaml

    _, _, bag = sonar_bag
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9
    profiles = {
        t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
        for t in info["topics_with_message_count"]
    }
    static = profiles["/tf_static"]
    assert len(static) == 1
    assert static[0]["durability"] == "transient_local" and static[0]["depth"] == 1
    assert static[0]["reliability"] == "reliable" and static[0]["history"] == "keep_last"
    assert profiles["/tf"][0]["durability"] == "volatile" and profiles["/tf"][0]["depth"] == 100
    assert profiles["/robot_1/sonar_1"][0]["reliability"] == "best_effort"
    assert profiles["/robot_1/odom"][0]["reliability"] == "reliable"
    for name in ("/obstacles", "/formation", "/footprints"):
        assert profiles[name][0]["durability"] == "transient_local"
    # and as a reader of the bag parses them (rosbags: what ros2 bag play replays with)
    with Reader(bag) as reader:
        offered = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}  # type: ignore[union-attr]
    assert offered["/tf_static"] == [TOPIC_QOS["tf_static"]]
    assert offered["/tf_static"][0].durability is QosDurability.TRANSIENT_LOCAL
    assert offered["/robot_2/sonar_3"][0].reliability is QosReliability.BEST_EFFORT
    assert all(len(p) == 1 for p in offered.values())


def test_footprint_markers(sonar_bag: tuple[Setup, SimResult, Path], tmp_path: Path) -> None:
    setup, result, bag = sonar_bag
    arrays = decode_all(bag, "kilted")["/footprints"]
    assert [t for t, _ in arrays] == [0, 1_000_000_000, 2_000_000_000]
    rb = setup.robot
    for _, array in arrays:
        assert [m.id for m in array.markers] == list(range(setup.n))
        for i, m in enumerate(array.markers):
            assert m.header.frame_id == f"robot_{i + 1}/base_link" and m.frame_locked
            assert (m.ns, m.type, m.action) == ("footprint", 1, 0)  # CUBE, ADD
            assert (m.scale.x, m.scale.y) == (rb.length, rb.width)
            assert (m.pose.position.x, m.pose.position.y) == (0.0, 0.0)
            assert yaw(m.pose.orientation) == 0.0
    # a round robot is a cylinder of its diameter
    round_setup = dataclasses.replace(setup, robot=RobotParams.circle(0.2))
    out = write_rosbag(tmp_path / "round", round_setup, result)
    (_, first), *_ = decode_all(out, "kilted")["/footprints"]
    assert {(m.type, m.scale.x, m.scale.y) for m in first.markers} == {(3, 0.4, 0.4)}


def test_distro_choice(sonar_bag: tuple[Setup, SimResult, Path], tmp_path: Path) -> None:
    import yaml

    setup, result, kilted = sonar_bag
    humble = write_rosbag(tmp_path / "humble", setup, result, distro="humble")
    jazzy = write_rosbag(tmp_path / "jazzy", setup, result, distro="jazzy")
    info = yaml.safe_load((humble / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 8 and info["custom_data"]["formation_control.ros_distro"] == "humble"
    topics = {
        t["topic_metadata"]["name"]: t["topic_metadata"] for t in info["topics_with_message_count"]
    }
    # version 8 writes the QoS list as one YAML string with numeric enums
    static = yaml.safe_load(topics["/tf_static"]["offered_qos_profiles"])
    assert static[0]["durability"] == QosDurability.TRANSIENT_LOCAL.value == 1

    def raw_ranges(bag: Path) -> list[bytes]:
        with Reader(bag) as reader:
            conns = [c for c in reader.connections if c.topic == "/robot_1/sonar_1"]
            return [bytes(raw) for _, _, raw in reader.messages(connections=conns)]

    h, j, k = raw_ranges(humble), raw_ranges(jazzy), raw_ranges(kilted)
    assert j == k  # Jazzy and Kilted share Range's definition
    assert all(len(a) + 4 == len(b) for a, b in zip(h, k, strict=True))  # + float32 variance
    old = decode_all(humble, "humble")["/robot_1/sonar_1"]
    assert not hasattr(old[0][1], "variance")
    new = decode_all(kilted, "kilted")["/robot_1/sonar_1"]
    assert [m.range for _, m in old] == [m.range for _, m in new]
    # Humble's bytes are too short for Kilted's Range: the bug the distro option fixes
    with pytest.raises(Exception):  # noqa: B017 - rosbags raises a plain struct/index error
        typestore("kilted").deserialize_cdr(h[0], "sensor_msgs/msg/Range")


def test_unknown_distro_is_one_clear_line(
    sonar_bag: tuple[Setup, SimResult, Path], tmp_path: Path
) -> None:
    setup, result, _ = sonar_bag
    with pytest.raises(ValueError) as err:
        write_rosbag(tmp_path / "bag", setup, result, distro="iron")
    assert str(err.value) == "unknown ROS 2 distro 'iron'; expected one of: humble, jazzy, kilted"
    assert not (tmp_path / "bag").exists()


def test_odometry_covariance_matches_monte_carlo() -> None:
    """Dead reckoning through the simulator's own encoder model (Sensing.after_step),
    many robots driving the same wheel speeds: the spread of their estimates against the
    propagated covariance."""
    from conftest import tiny_setup

    m, dt, steps, drift = 20000, 0.05, 60, 0.05
    base = tiny_setup(m)
    setup = dataclasses.replace(
        base,
        initial=FleetState.at_rest(np.zeros((m, 2)), np.zeros(m)),
        sensors=SensorSuite(odometry=Odometry(drift=drift)),
    )
    sensing = Sensing(setup, None, dt)  # type: ignore[arg-type]  # after_step needs no plant
    rng = np.random.default_rng(7)
    t = np.arange(steps + 1) * dt
    v_seq, w_seq = 0.3 + 0.1 * np.sin(t), 0.8 * np.cos(0.7 * t)
    truth_xy, truth_th = [np.zeros((1, 2))], [np.zeros(1)]
    for k in range(1, steps + 1):
        state = FleetState(
            np.zeros((m, 2)), np.zeros(m), np.full(m, v_seq[k]), np.full(m, w_seq[k])
        )
        sensing.after_step(state, rng)
        xy, th = integrate_body(
            truth_xy[-1],
            truth_th[-1],
            v_seq[k : k + 1],
            w_seq[k : k + 1],
            dt,
            setup.robot.axle_offset,
        )
        truth_xy.append(xy)
        truth_th.append(th)
    est = np.concatenate([sensing.odo_xy, sensing.odo_theta[:, None]], axis=1)
    sample = np.cov(est.T)
    one = dataclasses.replace(tiny_setup(1), sensors=setup.sensors)
    cov = pose_covariance(
        one,
        np.stack(truth_xy),
        np.stack(truth_th),
        v_seq[:, None],
        w_seq[:, None],
        dt,
    )
    assert np.all(cov[0] == 0.0)
    predicted = cov[-1, 0]
    assert predicted[2, 2] > 0 and predicted[0, 0] > 0
    # each variance within 5 % (the sampling error of 20000 draws is ~1 %)
    np.testing.assert_allclose(np.diag(sample), np.diag(predicted), rtol=0.05)
    # and the correlations (strong here: heading errors turn into position errors)

    def corr(c: np.ndarray) -> np.ndarray:
        d = np.sqrt(np.diag(c))
        return c / np.outer(d, d)

    assert abs(corr(predicted)[0, 2]) > 0.5
    np.testing.assert_allclose(corr(sample), corr(predicted), rtol=0, atol=0.01)


def test_measured_pose_is_optional_and_checked(
    sonar_bag: tuple[Setup, SimResult, Path], tmp_path: Path
) -> None:
    setup, result, _ = sonar_bag
    bad = dataclasses.replace(result, measured_theta=result.theta[:-1])
    with pytest.raises(ValueError, match=r"result.measured_theta has shape"):
        write_rosbag(tmp_path / "bad", setup, bad)
    assert not (tmp_path / "bad").exists()
    none = dataclasses.replace(result, measured_xy=None, measured_theta=None)
    topics = set(decode_all(write_rosbag(tmp_path / "none", setup, none), "kilted"))
    assert "/robot_1/ground_truth" in topics and "/robot_1/odom" not in topics
