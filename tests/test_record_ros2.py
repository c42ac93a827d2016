"""Every message of a recording through ROS 2's own deserialiser (optional: needs rclpy
and the Kilted message packages, e.g. the PyPI builds of ROS 2 Kilted; ``make test-ros2``).

The bag is written with the default distro (Kilted); each message's bytes are decoded
by ``rclpy.serialization.deserialize_message`` into the generated Kilted message class,
and every field is compared with what rosbags decodes from the same bytes."""

from __future__ import annotations

import importlib
import math
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rosbags")
serialization = pytest.importorskip("rclpy.serialization")
pytest.importorskip("sensor_msgs.msg")
pytest.importorskip("nav_msgs.msg")
pytest.importorskip("visualization_msgs.msg")

from rosbags.rosbag2 import Reader  # noqa: E402

from bag_reading import sonar_run  # noqa: E402
from formation_control.record import write_rosbag  # noqa: E402
from formation_control.record.distro import typestore  # noqa: E402

Raw = dict[str, tuple[str, list[bytes]]]


def ros_class(msgtype: str) -> Any:
    """The generated class of ``pkg/msg/Name`` (ImportError when its package is missing)."""
    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def same(theirs: Any, ours: Any, where: str) -> int:
    """Assert that rclpy's message ``theirs`` holds rosbags' ``ours`` field by field;
    returns the number of leaf values compared."""
    if hasattr(ours, "__dataclass_fields__"):
        count = 0
        for name in ours.__dataclass_fields__:
            if name == "__msgtype__" or name.isupper():  # constants
                continue
            count += same(getattr(theirs, name), getattr(ours, name), f"{where}.{name}")
        return count
    if isinstance(ours, np.ndarray):
        np.testing.assert_array_equal(np.asarray(theirs), ours, err_msg=where)
        return max(1, ours.size)
    if isinstance(ours, list):
        assert len(theirs) == len(ours), where
        return sum(
            same(a, b, f"{where}[{k}]") for k, (a, b) in enumerate(zip(theirs, ours, strict=True))
        )
    if isinstance(ours, float):
        assert theirs == ours or (math.isnan(theirs) and math.isnan(ours)), where
        return 1
    assert theirs == ours, f"{where}: {theirs!r} != {ours!r}"
    return 1


@pytest.fixture(scope="module")
def raw(tmp_path_factory: pytest.TempPathFactory) -> Raw:
    setup, result = sonar_run(duration=1.0)
    bag = write_rosbag(tmp_path_factory.mktemp("ros2") / "bag", setup, result)
    out: Raw = {}
    with Reader(bag) as reader:
        for conn, _, data in reader.messages():
            out.setdefault(conn.topic, (conn.msgtype, []))[1].append(bytes(data))
    return out


def _check_topics(raw: Raw, topics: list[str]) -> int:
    store = typestore("kilted")
    leaves = 0
    for topic in topics:
        msgtype, payloads = raw[topic]
        cls = ros_class(msgtype)
        for k, data in enumerate(payloads):
            theirs = serialization.deserialize_message(data, cls)
            ours = store.deserialize_cdr(data, msgtype)
            leaves += same(theirs, ours, f"{topic}[{k}]")
    return leaves


def test_every_message_but_tf_decodes_in_rclpy(raw: Raw) -> None:
    topics = [t for t, (typ, _) in raw.items() if typ != "tf2_msgs/msg/TFMessage"]
    kinds = {raw[t][0] for t in topics}
    assert kinds == {
        "nav_msgs/msg/Odometry",
        "geometry_msgs/msg/Twist",
        "geometry_msgs/msg/PoseStamped",
        "sensor_msgs/msg/Range",
        "visualization_msgs/msg/MarkerArray",
    }
    assert _check_topics(raw, topics) > 10_000


def test_sonar_in_rclpy(raw: Raw) -> None:
    from sensor_msgs.msg import Range

    sonar = [t for t, (typ, _) in raw.items() if typ == "sensor_msgs/msg/Range"]
    assert len(sonar) == 3 * 4
    for topic in sonar:
        frame = topic.strip("/")  # /robot_i/sonar_k -> robot_i/sonar_k
        for data in raw[topic][1]:
            msg = serialization.deserialize_message(data, Range)
            assert msg.header.frame_id == frame
            assert msg.radiation_type == Range.ULTRASOUND
            assert msg.variance == pytest.approx(1e-4, rel=1e-6)  # float32 of 0.01 m squared
            assert 0.0 <= msg.range <= msg.max_range == 2.0


def test_measured_odometry_in_rclpy(raw: Raw) -> None:
    from nav_msgs.msg import Odometry

    for data in raw["/robot_1/odom"][1]:
        msg = serialization.deserialize_message(data, Odometry)
        cov = np.reshape(msg.pose.covariance, (6, 6))
        assert cov[0, 0] == cov[1, 1] == 1e-4 and cov[5, 5] == math.radians(0.5) ** 2
        assert (msg.header.frame_id, msg.child_frame_id) == ("map", "robot_1/base_link")


def test_tf_decodes_in_rclpy(raw: Raw) -> None:
    pytest.importorskip("tf2_msgs.msg")  # not among the PyPI builds of ROS 2 Kilted
    assert _check_topics(raw, ["/tf", "/tf_static"]) > 0
