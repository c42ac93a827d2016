"""The runtime's CDR bytes against ROS 2's own serialiser (optional: needs rclpy and the
message packages, e.g. the PyPI builds of ROS 2 Kilted; ``make test-ros2``)."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("zenoh")
serialization = pytest.importorskip("rclpy.serialization")

from builtin_interfaces.msg import Time  # noqa: E402
from geometry_msgs.msg import (  # noqa: E402
    Point,
    Pose,
    PoseStamped,
    PoseWithCovariance,
    Quaternion,
    Transform,
    TransformStamped,
    Twist,
    TwistWithCovariance,
    Vector3,
)
from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import Range  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

from formation_control.runtime import wire  # noqa: E402

STAMP = 1_765_000_123_456_789_012


def _header(frame: str) -> Header:
    return Header(stamp=Time(sec=STAMP // 10**9, nanosec=STAMP % 10**9), frame_id=frame)


def _yaw(theta: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2))


def test_twist_bytes_are_ros2s():
    theirs = serialization.serialize_message(Twist(linear=Vector3(x=0.12), angular=Vector3(z=-0.4)))
    assert wire.encode_twist(0.12, -0.4) == theirs
    back = serialization.deserialize_message(wire.encode_twist(0.3, 0.1), Twist)
    assert (back.linear.x, back.angular.z) == (0.3, 0.1)


def test_odometry_bytes_are_ros2s():
    pose = wire.Pose2D(STAMP, 1.5, -0.25, 0.7, 0.1, 0.05)
    cov = [0.0] * 36
    cov[0] = cov[7] = 1e-4
    cov[35] = 7.6e-5
    msg = Odometry(
        header=_header("map"),
        child_frame_id="robot_0/base_link",
        pose=PoseWithCovariance(
            pose=Pose(position=Point(x=1.5, y=-0.25), orientation=_yaw(0.7)), covariance=cov
        ),
        twist=TwistWithCovariance(twist=Twist(linear=Vector3(x=0.1), angular=Vector3(z=0.05))),
    )
    ours = wire.encode_odometry(pose, "map", "robot_0/base_link", 1e-4, 7.6e-5)
    assert ours == serialization.serialize_message(msg)


def test_range_bytes_are_ros2s_with_variance():
    msg = Range(
        header=_header("robot_0/sonar_3"),
        radiation_type=Range.ULTRASOUND,
        field_of_view=0.5,
        min_range=0.02,
        max_range=2.0,
        range=1.25,
        variance=1e-4,
    )
    ours = wire.encode_range(STAMP, "robot_0/sonar_3", 1.25, 0.5, 0.02, 2.0, 1e-4)
    theirs = serialization.serialize_message(msg)
    # the same bytes but the 3 alignment bytes after radiation_type (offset 32), which
    # ROS 2's serialiser leaves as they were in memory and rosbags writes as zeros
    pad = slice(33, 36)
    assert len(ours) == len(theirs) and ours[32] == theirs[32] == Range.ULTRASOUND
    assert ours[:33] == theirs[:33] and ours[36:] == theirs[36:] and ours[pad] == bytes(3)
    back = serialization.deserialize_message(ours, Range)
    assert (back.range, back.field_of_view, back.header) == (1.25, 0.5, msg.header)


def test_pose_stamped_bytes_are_ros2s():
    ps = PoseStamped(
        header=_header("map"), pose=Pose(position=Point(x=2.0, y=3.0), orientation=_yaw(-1.0))
    )
    assert wire.encode_pose_stamped(STAMP, "map", 2.0, 3.0, -1.0) == (
        serialization.serialize_message(ps)
    )


def test_tf_bytes_are_ros2s():
    tf2 = pytest.importorskip("tf2_msgs.msg")
    tf = tf2.TFMessage(
        transforms=[
            TransformStamped(
                header=_header("map"),
                child_frame_id="robot_1/base_link",
                transform=Transform(translation=Vector3(x=2.0, y=3.0), rotation=_yaw(-1.0)),
            )
        ]
    )
    ours = wire.encode_tf(STAMP, "map", "robot_1/base_link", 2.0, 3.0, -1.0)
    assert ours == serialization.serialize_message(tf)
