"""rmw_zenoh's wire format as the runtime writes it: keys, attachments, tokens, CDR."""

from __future__ import annotations

import math
import struct
import threading

import numpy as np
import pytest

pytest.importorskip("zenoh")

from formation_control.runtime import wire  # noqa: E402


def test_attachment_is_rmw_zenohs_33_bytes():
    gid = bytes(range(16))
    data = wire.Attachment(7, 1_700_000_000_123_456_789, gid).encode()
    assert len(data) == 33
    # int64 sequence, int64 timestamp (little-endian), LEB128 length 16, the GID
    assert data[:8] == struct.pack("<q", 7)
    assert data[8:16] == struct.pack("<q", 1_700_000_000_123_456_789)
    assert data[16] == 16 and data[17:] == gid
    back = wire.Attachment.decode(data)
    assert (back.sequence, back.stamp_ns, back.gid) == (7, 1_700_000_000_123_456_789, gid)


@pytest.mark.parametrize("data", [None, b"", bytes(32), bytes(34), bytes(16) + b"\x0f" + bytes(16)])
def test_malformed_attachments_are_refused(data):
    with pytest.raises(wire.WireError):
        wire.Attachment.decode(data)


def test_key_expression_is_domain_topic_dds_type_and_rihs01_hash():
    key = wire.topic_key(3, "/robot_0/cmd_vel", wire.TWIST)
    domain, r, topic, dds, digest = key.split("/")
    assert (domain, r, topic) == ("3", "robot_0", "cmd_vel")
    assert dds == "geometry_msgs::msg::dds_::Twist_"
    # the type-description hash ROS 2 (Iron and later) gives geometry_msgs/msg/Twist
    assert digest == "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"


def test_liveliness_tokens_name_the_node_and_its_topics():
    node = wire.node_token(0, "abc", "robot_2")
    assert node == "@ros2_lv/0/abc/0/0/NN/%/%/robot_2"
    pub = wire.entity_token(0, "abc", 4, "MP", "robot_2", "/robot_2/odom", wire.ODOMETRY)
    parts = pub.split("/")
    assert parts[5] == "MP" and parts[9] == "%robot_2%odom"
    assert parts[10] == "nav_msgs::msg::dds_::Odometry_" and parts[11].startswith("RIHS01_")


def test_messages_round_trip_and_range_has_the_current_variance_field():
    v, w = wire.decode_twist(wire.encode_twist(0.1, -0.3))
    assert (v, w) == (0.1, -0.3)
    pose = wire.Pose2D(5_000_000_123, 1.5, -2.0, 3.0, 0.12, 0.4)
    back = wire.decode_odometry(wire.encode_odometry(pose, "map", "robot_0/base_link", 1e-4))
    assert back.stamp_ns == pose.stamp_ns and (back.x, back.y, back.v) == (1.5, -2.0, 0.12)
    assert math.isclose(back.theta, 3.0, abs_tol=1e-12)
    kilted = wire.encode_range(1, "s", 1.25, 0.5, 0.02, 2.0, 1e-4)
    humble = wire.encode_range(1, "s", 1.25, 0.5, 0.02, 2.0, 1e-4, distro="humble")
    assert len(kilted) == len(humble) + 4  # the float32 variance
    assert wire.decode_range(kilted) == (1, 1.25)
    msg = wire.typestore().deserialize_cdr(kilted, wire.RANGE)
    assert math.isclose(msg.variance, 1e-4, rel_tol=1e-6)


def test_encoders_reuse_no_field_of_an_earlier_message_and_are_thread_safe():
    # the encoders fill one message object per thread: every field must come from the
    # call, as when each message is built afresh with rosbags' own classes
    ts = wire.typestore()
    t = ts.types
    first = wire.encode_odometry(wire.Pose2D(7, 1.0, 2.0, 0.5, 0.3, 0.1), "a", "b", 0.25, 0.5)
    second = wire.encode_odometry(wire.Pose2D(9, -1.0, 3.0, -0.5, 0.2, -0.1), "map", "c")
    fresh = t[wire.ODOMETRY](
        header=t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=0, nanosec=9), frame_id="map"
        ),
        child_frame_id="c",
        pose=t["geometry_msgs/msg/PoseWithCovariance"](
            pose=t["geometry_msgs/msg/Pose"](
                position=t["geometry_msgs/msg/Point"](x=-1.0, y=3.0, z=0.0),
                orientation=t["geometry_msgs/msg/Quaternion"](
                    x=0.0, y=0.0, z=math.sin(-0.25), w=math.cos(-0.25)
                ),
            ),
            covariance=np.zeros(36),
        ),
        twist=t["geometry_msgs/msg/TwistWithCovariance"](
            twist=t[wire.TWIST](
                linear=t["geometry_msgs/msg/Vector3"](x=0.2, y=0.0, z=0.0),
                angular=t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=-0.1),
            ),
            covariance=np.zeros(36),
        ),
    )
    assert second == bytes(ts.serialize_cdr(fresh, wire.ODOMETRY))
    assert ts.deserialize_cdr(first, wire.ODOMETRY).pose.covariance[7] == 0.25

    def encode_many(offset: float, out: list[bool]) -> None:
        ok = True
        for k in range(2000):
            x = offset + k
            ok &= wire.decode_pose_stamped(wire.encode_pose_stamped(k, "m", x, -x, 0.1)) == (
                k,
                x,
                -x,
            )
        out.append(ok)

    results: list[bool] = []
    threads = [threading.Thread(target=encode_many, args=(1e4 * i, results)) for i in range(3)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert results == [True, True, True]


def test_bad_cdr_and_non_finite_values_are_wire_errors():
    good = wire.encode_twist(0.1, 0.2)
    with pytest.raises(wire.WireError):
        wire.decode_twist(good[:20])
    with pytest.raises(wire.WireError):
        wire.decode_twist(wire.encode_twist(float("nan"), 0.0))
    with pytest.raises(wire.WireError):
        wire.decode_twist(wire.encode_twist(0.0, float("inf")))
    with pytest.raises(wire.WireError):
        wire.decode_odometry(good)  # a Twist is too short for an Odometry


def test_a_dds_sample_gets_rmw_zenohs_attachment_from_its_message_info():
    import itertools
    import time

    from formation_control.runtime.ros2_bus import sample_attachment

    writer = bytes(range(16))
    info = {
        "source_timestamp": time.time_ns() - 100_000_000,  # written 0.1 s ago
        "publication_sequence_number": 41,
        "publisher_gid": {"implementation_identifier": "rmw_fastrtps_cpp", "data": writer},
    }
    now = 5_000.0  # the node's clock (a scaled run's time, say)
    att = wire.Attachment.decode(sample_attachment(info, now, itertools.count(1), b"f" * 16))
    assert (att.sequence, att.gid) == (41, writer)
    assert abs(att.stamp_ns * 1e-9 - (now - 0.1)) < 0.05
    longer = {**info, "publisher_gid": {"data": bytes(24)}}  # hashed to 16 bytes
    assert len(wire.Attachment.decode(sample_attachment(longer, now, iter([1]), b"")).gid) == 16
    order = itertools.count(1)
    old = {"source_timestamp": info["source_timestamp"], "publication_sequence_number": None}
    seqs = [wire.Attachment.decode(sample_attachment(old, now, order, b"f" * 16)) for _ in range(3)]
    assert [a.sequence for a in seqs] == [1, 2, 3] and {a.gid for a in seqs} == {b"f" * 16}
