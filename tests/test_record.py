"""The rosbag2 / MCAP recorder, read back with the independent ``mcap`` reader."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rosbags")
pytest.importorskip("mcap.reader")
pytest.importorskip("mcap_ros2.decoder")

from bag_reading import Decoded, angle_diff, read_bag, stamp_ns, yaw  # noqa: E402
from formation_control import geometry  # noqa: E402
from formation_control.formation import outline_order  # noqa: E402
from formation_control.model import preset  # noqa: E402
from formation_control.model.state import FleetState  # noqa: E402
from formation_control.record import write_rosbag  # noqa: E402
from formation_control.scenario.experiments import entity  # noqa: E402
from formation_control.sim.sensors import SensorSuite, SonarRing  # noqa: E402
from formation_control.sim.setup import Setup  # noqa: E402
from formation_control.sim.simulator import SimResult, simulate  # noqa: E402

DURATION = 3.0
SAMPLES = 61  # 3 s at dt = 0.05 s, both ends included
MARKER_SAMPLES = [0, 20, 40, 60]  # 1 Hz
MARKER_TOPICS = ("/obstacles", "/formation", "/footprints")


@pytest.fixture(scope="module")
def run() -> tuple[Setup, SimResult]:
    setup = dataclasses.replace(entity(), duration=DURATION)
    return setup, simulate(setup, preset("default"), 0)


@pytest.fixture(scope="module")
def bag(run: tuple[Setup, SimResult], tmp_path_factory: pytest.TempPathFactory) -> Decoded:
    setup, result = run
    out = tmp_path_factory.mktemp("record") / "entity_bag"
    assert write_rosbag(out, setup, result) == out
    return read_bag(out)


ROBOT_TOPICS = {
    "odom": "nav_msgs/msg/Odometry",
    "ground_truth": "nav_msgs/msg/Odometry",
    "cmd_vel": "geometry_msgs/msg/Twist",
    "slot": "geometry_msgs/msg/PoseStamped",
}


def test_run_has_the_expected_length(run: tuple[Setup, SimResult]) -> None:
    setup, result = run
    assert result.t.shape == (SAMPLES,) and setup.n == 3


def test_topics_and_stock_schemas(bag: Decoded) -> None:
    expected = {"/tf": "tf2_msgs/msg/TFMessage"}
    for name in ("/obstacles", "/formation", "/footprints"):
        expected[name] = "visualization_msgs/msg/MarkerArray"
    for i in range(1, 4):
        for name, typ in ROBOT_TOPICS.items():
            expected[f"/robot_{i}/{name}"] = typ
    assert bag.schema == expected
    assert bag.profile == "ros2"


def test_message_counts(bag: Decoded) -> None:
    for i in range(1, 4):
        for name in ROBOT_TOPICS:
            assert len(bag.msgs[f"/robot_{i}/{name}"]) == SAMPLES
    assert len(bag.msgs["/tf"]) == SAMPLES
    for name in MARKER_TOPICS:
        assert len(bag.msgs[name]) == len(MARKER_SAMPLES)


def test_metadata_yaml(bag: Decoded) -> None:
    info = bag.metadata["rosbag2_bagfile_information"]
    assert info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["entity_bag.mcap"]
    assert info["version"] == 9  # the default distro, kilted, writes version 9
    assert info["message_count"] == (3 * len(ROBOT_TOPICS) + 1) * SAMPLES + 3 * len(MARKER_SAMPLES)
    counts = {
        t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]
    }
    assert counts == {topic: len(m) for topic, m in bag.msgs.items()}
    assert info["starting_time"]["nanoseconds_since_epoch"] == 0
    assert info["duration"]["nanoseconds"] == 3_000_000_000
    assert info["custom_data"]["formation_control.setup"] == "entity"
    assert info["custom_data"]["formation_control.ros_distro"] == "kilted"


def test_timestamps_are_simulation_time(bag: Decoded, run: tuple[Setup, SimResult]) -> None:
    _, result = run
    expected = [round(t * 1e9) for t in result.t.tolist()]
    for topic, times in bag.log_time.items():
        assert times == bag.publish_time[topic]
        if topic in MARKER_TOPICS:
            assert times == [expected[k] for k in MARKER_SAMPLES]
        else:
            assert times == expected
            np.testing.assert_allclose(np.array(times) * 1e-9, result.t, rtol=0, atol=1e-12)
        headers = [m.header for m in bag.msgs[topic] if hasattr(m, "header")]
        assert [stamp_ns(h) for h in headers] == (times if headers else [])
    for msg, t in zip(bag.msgs["/tf"], expected, strict=True):
        assert {stamp_ns(tr.header) for tr in msg.transforms} == {t}
    for topic in ("/obstacles", "/formation", "/footprints"):
        for msg, t in zip(bag.msgs[topic], bag.log_time[topic], strict=True):
            assert {stamp_ns(mk.header) for mk in msg.markers} == {t}


def test_ground_truth_matches_the_simulation(bag: Decoded, run: tuple[Setup, SimResult]) -> None:
    _, result = run
    for i in range(3):
        odom = bag.msgs[f"/robot_{i + 1}/ground_truth"]
        assert {m.header.frame_id for m in odom} == {"map"}
        assert {m.child_frame_id for m in odom} == {f"robot_{i + 1}/base_link"}
        pos = np.array([[m.pose.pose.position.x, m.pose.pose.position.y] for m in odom])
        np.testing.assert_allclose(pos, result.xy[:, i], rtol=0, atol=1e-9)
        assert all(m.pose.pose.position.z == 0.0 for m in odom)
        th = [yaw(m.pose.pose.orientation) for m in odom]
        assert np.max(angle_diff(th, result.theta[:, i])) < 1e-9
        v = [m.twist.twist.linear.x for m in odom]
        w = [m.twist.twist.angular.z for m in odom]
        np.testing.assert_allclose(v, result.v[:, i], rtol=0, atol=1e-12)
        np.testing.assert_allclose(w, result.omega[:, i], rtol=0, atol=1e-12)
        assert all(not np.any(m.pose.covariance) and not np.any(m.twist.covariance) for m in odom)


def test_cmd_vel_is_the_commanded_body_velocity(bag: Decoded, run: tuple[Setup, SimResult]) -> None:
    setup, result = run
    for i in range(3):
        cmd = bag.msgs[f"/robot_{i + 1}/cmd_vel"]
        v = [m.linear.x for m in cmd]
        w = [m.angular.z for m in cmd]
        left, right = result.left[:, i], result.right[:, i]
        np.testing.assert_allclose(v, (left + right) / 2, rtol=0, atol=1e-12)
        np.testing.assert_allclose(w, (right - left) / setup.robot.wheel_base, rtol=0, atol=1e-12)
        assert all(m.linear.y == m.linear.z == m.angular.x == m.angular.y == 0.0 for m in cmd)
    assert np.any(result.left != 0)  # the comparison is not vacuous


def test_slot_pose_and_formation_heading(bag: Decoded, run: tuple[Setup, SimResult]) -> None:
    setup, result = run
    for i in range(3):
        slot = bag.msgs[f"/robot_{i + 1}/slot"]
        assert {m.header.frame_id for m in slot} == {"map"}
        pos = np.array([[m.pose.position.x, m.pose.position.y] for m in slot])
        np.testing.assert_allclose(pos, result.slot_xy[:, i], rtol=0, atol=1e-9)
        expected = [
            setup.slots(
                float(t), FleetState(result.xy[k], result.theta[k], result.v[k], result.omega[k])
            ).heading[i]
            for k, t in enumerate(result.t)
        ]
        got = [yaw(m.pose.orientation) for m in slot]
        assert np.max(angle_diff(got, expected)) < 1e-9


def test_obstacle_markers(bag: Decoded, run: tuple[Setup, SimResult]) -> None:
    setup, _ = run
    for array in bag.msgs["/obstacles"]:
        assert len(array.markers) == len(setup.obstacles) == 1
        (m,) = array.markers
        assert (m.ns, m.id, m.type, m.action) == ("obstacles", 0, 1, 0)  # CUBE, ADD
        assert m.header.frame_id == "map"
        assert (m.pose.position.x, m.pose.position.y) == pytest.approx((4.0, 0.0), abs=1e-12)
        assert yaw(m.pose.orientation) == pytest.approx(0.0, abs=1e-12)
        assert (m.scale.x, m.scale.y) == pytest.approx((0.30, 0.40), abs=1e-12)
        assert m.scale.z > 0 and m.color.a > 0


def test_formation_outline_follows_the_slots(bag: Decoded, run: tuple[Setup, SimResult]) -> None:
    setup, result = run
    order = list(outline_order(setup.offsets)) + [outline_order(setup.offsets)[0]]
    for k, array in zip(MARKER_SAMPLES, bag.msgs["/formation"], strict=True):
        (m,) = array.markers
        assert (m.ns, m.id, m.type) == ("formation", 0, 4)  # LINE_STRIP
        assert m.header.frame_id == "map" and m.scale.x > 0 and m.color.a > 0
        pts = np.array([[p.x, p.y] for p in m.points])
        np.testing.assert_allclose(pts, result.slot_xy[k, order], rtol=0, atol=1e-9)
    first, last = bag.msgs["/formation"][0], bag.msgs["/formation"][-1]
    assert last.markers[0].points[0].x > first.markers[0].points[0].x  # it moves


def test_sonar_range_messages(run: tuple[Setup, SimResult], tmp_path: Path) -> None:
    setup, result = run
    ring = SonarRing(count=4, cone_deg=30.0, max_range=2.0)
    setup = dataclasses.replace(setup, sensors=SensorSuite(kind="sonar", sonar=ring))
    rng = np.random.default_rng(1)
    ranges = rng.uniform(0.05, 2.0, size=(SAMPLES, 3, 4))
    angles = np.array([0.0, 0.5, 1.0, 1.5]) * np.pi
    result = dataclasses.replace(result, sonar_ranges=ranges, sonar_angles=angles)
    out = write_rosbag(tmp_path / "sonar", setup, result, frame_id="world")
    decoded = read_bag(out)
    expected_t = [round(t * 1e9) for t in result.t.tolist()]
    for i in range(3):
        assert {m.header.frame_id for m in decoded.msgs[f"/robot_{i + 1}/odom"]} == {"world"}
        for s in range(4):
            topic = f"/robot_{i + 1}/sonar_{s + 1}"
            assert decoded.schema[topic] == "sensor_msgs/msg/Range"
            msgs = decoded.msgs[topic]
            assert len(msgs) == SAMPLES
            assert decoded.log_time[topic] == expected_t
            assert {m.header.frame_id for m in msgs} == {f"robot_{i + 1}/sonar_{s + 1}"}
            assert {m.radiation_type for m in msgs} == {0}  # ULTRASOUND
            np.testing.assert_allclose([m.field_of_view for m in msgs], math.radians(30.0))
            np.testing.assert_allclose([m.min_range for m in msgs], 0.02)
            np.testing.assert_allclose([m.max_range for m in msgs], 2.0)
            # float32 on the wire
            np.testing.assert_allclose([m.range for m in msgs], ranges[:, i, s], rtol=1e-6)
            assert {m.variance for m in msgs} == {np.float32(ring.noise**2)}  # float32 field
    assert len(decoded.schema) == 5 + 3 * (4 + 4)  # /tf, /tf_static, 3 marker arrays
    (static,) = decoded.msgs["/tf_static"]
    assert decoded.log_time["/tf_static"] == [0]
    mounts = {(tr.header.frame_id, tr.child_frame_id): tr for tr in static.transforms}
    assert len(mounts) == len(static.transforms) == 3 * 4
    for i in range(3):
        for s in range(4):
            tr = mounts[(f"robot_{i + 1}/base_link", f"robot_{i + 1}/sonar_{s + 1}")]
            p = tr.transform.translation
            assert (p.x, p.y, p.z) == (0.0, 0.0, 0.0)
            assert yaw(tr.transform.rotation) == pytest.approx(angles[s], abs=1e-12)


def test_sonar_needs_a_sonar_ring(run: tuple[Setup, SimResult], tmp_path: Path) -> None:
    setup, result = run
    result = dataclasses.replace(
        result, sonar_ranges=np.ones((SAMPLES, 3, 8)), sonar_angles=np.zeros(8)
    )
    with pytest.raises(ValueError, match="sonar"):
        write_rosbag(tmp_path / "bag", setup, result)
    setup = dataclasses.replace(setup, sensors=SensorSuite("sonar", SonarRing(count=4)))
    with pytest.raises(ValueError, match="count"):
        write_rosbag(tmp_path / "bag", setup, result)
    assert not (tmp_path / "bag").exists()


def test_refuses_to_overwrite(run: tuple[Setup, SimResult], tmp_path: Path) -> None:
    setup, result = run
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "keep.txt").write_text("precious")
    with pytest.raises(ValueError, match="not empty"):
        write_rosbag(busy, setup, result)
    assert [p.name for p in busy.iterdir()] == ["keep.txt"]
    assert (busy / "keep.txt").read_text() == "precious"

    a_file = tmp_path / "file"
    a_file.write_text("x")
    with pytest.raises(ValueError, match="not a directory"):
        write_rosbag(a_file, setup, result)

    out = write_rosbag(tmp_path / "bag", setup, result)
    with pytest.raises(ValueError, match="refusing to overwrite"):
        write_rosbag(out, setup, result)

    empty = tmp_path / "empty"
    empty.mkdir()
    assert write_rosbag(str(empty), setup, result) == empty  # an empty directory is reused
    assert (empty / "metadata.yaml").is_file()


def test_rejects_a_result_of_another_setup(run: tuple[Setup, SimResult], tmp_path: Path) -> None:
    setup, result = run
    other = dataclasses.replace(
        setup, offsets=setup.offsets[:2], group=setup.group[:2], initial=setup.initial
    )
    with pytest.raises(ValueError, match="N = setup.n = 2"):
        write_rosbag(tmp_path / "bag", other, result)
    bad_t = dataclasses.replace(result, t=result.t[::-1].copy())
    with pytest.raises(ValueError, match="increasing"):
        write_rosbag(tmp_path / "bag", setup, bad_t)
    assert not (tmp_path / "bag").exists()


def test_obstacle_kinds_and_heading_fallback(
    make_setup: Callable[..., Setup], make_result: Callable[..., SimResult], tmp_path: Path
) -> None:
    obstacles = geometry.concat(
        geometry.circle([1.0, 2.0], 0.25),
        geometry.rectangle([3.0, -1.0], 0.6, 0.2, angle=0.5),
        geometry.polygon([[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]]),
        geometry.wall([-1.0, -1.0], [2.0, -1.0], 0.1),
    )
    setup = make_setup(2, obstacles=obstacles)  # no leader: headings from the slot motion
    t = np.arange(12) * 0.1
    xy = np.zeros((12, 2, 2))
    xy[:, 1, 1] = 0.2 * t  # robot 2's slot moves along +y, robot 1's stays put
    theta = np.full((12, 2), 0.3)
    result = make_result(xy, theta=theta, dt=0.1)
    decoded = read_bag(write_rosbag(tmp_path / "kinds", setup, result))

    assert len(decoded.msgs["/obstacles"]) == 2  # samples 0 and 10 at dt = 0.1 s
    circle, rect, poly, wall = decoded.msgs["/obstacles"][0].markers
    assert [m.id for m in (circle, rect, poly, wall)] == [0, 1, 2, 3]
    assert circle.type == 3  # CYLINDER
    assert (circle.pose.position.x, circle.pose.position.y) == (1.0, 2.0)
    assert (circle.scale.x, circle.scale.y) == pytest.approx((0.5, 0.5))
    assert rect.type == 1  # CUBE
    assert (rect.pose.position.x, rect.pose.position.y) == pytest.approx((3.0, -1.0))
    assert yaw(rect.pose.orientation) == pytest.approx(0.5)
    assert (rect.scale.x, rect.scale.y) == pytest.approx((0.6, 0.2))
    assert poly.type == 4  # LINE_STRIP, closed
    pts = [(p.x, p.y) for p in poly.points]
    assert len(pts) == 4 and pts[0] == pts[-1]
    assert set(pts) == {(0.0, 0.0), (1.0, 0.0), (0.5, 1.0)}
    assert wall.type == 4 and wall.scale.x == pytest.approx(0.1)
    assert [(p.x, p.y) for p in wall.points] == [(-1.0, -1.0), (2.0, -1.0)]

    still = [yaw(m.pose.orientation) for m in decoded.msgs["/robot_1/slot"]]
    moving = [yaw(m.pose.orientation) for m in decoded.msgs["/robot_2/slot"]]
    np.testing.assert_allclose(still, 0.3, atol=1e-12)
    np.testing.assert_allclose(moving, np.pi / 2, atol=1e-12)
    (outline,) = decoded.msgs["/formation"][1].markers
    pts = [(p.x, p.y) for p in outline.points]
    np.testing.assert_allclose(pts, [(0.0, 0.0), (0.0, 0.2)], rtol=0, atol=1e-12)
