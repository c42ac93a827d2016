"""rmw_zenoh's wire format: key expressions, attachments, liveliness tokens and the CDR
payloads of the stock messages the runtime exchanges.

A ROS 2 node on rmw_zenoh publishes a message of type ``pkg/msg/Name`` on topic
``/a/b`` in domain ``d`` under the key expression
``d/a/b/pkg::msg::dds_::Name_/RIHS01_<sha256 of the type description>``; the payload is
the message's CDR encoding (little-endian, 4-byte encapsulation header), and every
sample carries a 33-byte attachment: the sequence number (int64), the source timestamp
(int64, ns) and the 16-byte publisher GID as a sequence (one length byte, 16), in
Zenoh's serializer format (little-endian, LEB128 length). Graph discovery
(``ros2 node list``, ``ros2 topic list``) rests on liveliness tokens under
``@ros2_lv/<domain>/...``. The type hashes and serialisers come from rosbags'
typestore of the distro chosen (default: Kilted, whose ``sensor_msgs/Range`` has the
``variance`` field; :mod:`formation_control.record.distro`).

Every decoder here raises :class:`WireError` on a payload that is not a well-formed
message of its type or that carries a non-finite number: the caller drops and counts it.
"""

from __future__ import annotations

import functools
import math
import os
import struct
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

try:
    from formation_control.record.distro import DEFAULT_DISTRO, typestore
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        "formation_control.runtime needs the 'runtime' extra: "
        "pip install 'formation-control[runtime]'"
    ) from exc

ODOMETRY = "nav_msgs/msg/Odometry"
TWIST = "geometry_msgs/msg/Twist"
RANGE = "sensor_msgs/msg/Range"
TF = "tf2_msgs/msg/TFMessage"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"

GID_SIZE = 16
ATTACHMENT_SIZE = 8 + 8 + 1 + GID_SIZE  # seq, timestamp, LEB128 length 16, GID
_ATTACHMENT = struct.Struct("<qqB16s")
# rmw_zenoh's liveliness QoS field for the default profile (every policy at its default)
DEFAULT_QOS = "::,:,:,:,,"
_NS = 1_000_000_000


class WireError(ValueError):
    """A payload or attachment that is not a well-formed message of its type."""


def dds_type_name(msgtype: str) -> str:
    """``pkg/msg/Name`` -> ``pkg::msg::dds_::Name_`` (the name rmw_zenoh puts in keys)."""
    pkg, kind, name = msgtype.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def type_hash(msgtype: str, distro: str = DEFAULT_DISTRO) -> str:
    """The RIHS01 hash of a message type (``RIHS01_<64 hex digits>``)."""
    return str(typestore(distro).hash_rihs01(msgtype))


def topic_key(domain: int, topic: str, msgtype: str, distro: str = DEFAULT_DISTRO) -> str:
    """The key expression rmw_zenoh publishes ``topic`` of ``msgtype`` under."""
    return f"{domain}/{topic.strip('/')}/{dds_type_name(msgtype)}/{type_hash(msgtype, distro)}"


def _mangle(name: str) -> str:
    """rmw_zenoh's liveliness mangling: '/' -> '%' (an empty name is '%')."""
    return name.replace("/", "%") or "%"


def node_token(domain: int, zid: str, node: str, namespace: str = "/") -> str:
    """The liveliness token that makes a node visible to ``ros2 node list``."""
    return f"@ros2_lv/{domain}/{zid}/0/0/NN/%/{_mangle(namespace)}/{_mangle(node)}"


def entity_token(
    domain: int,
    zid: str,
    ident: int,
    kind: str,
    node: str,
    topic: str,
    msgtype: str,
    namespace: str = "/",
    distro: str = DEFAULT_DISTRO,
) -> str:
    """The liveliness token of a publisher (``kind`` MP) or subscription (MS)."""
    if kind not in ("MP", "MS"):
        raise ValueError(f"entity kind {kind!r}; expected MP or MS")
    return (
        f"@ros2_lv/{domain}/{zid}/0/{ident}/{kind}/%/{_mangle(namespace)}/{_mangle(node)}/"
        f"{_mangle(topic)}/{dds_type_name(msgtype)}/{type_hash(msgtype, distro)}/{DEFAULT_QOS}"
    )


def new_gid() -> bytes:
    """A fresh 16-byte publisher GID."""
    return os.urandom(GID_SIZE)


@dataclass(frozen=True)
class Attachment:
    """What rmw_zenoh attaches to every sample."""

    sequence: int
    stamp_ns: int
    gid: bytes

    def encode(self) -> bytes:
        return _ATTACHMENT.pack(self.sequence, self.stamp_ns, GID_SIZE, self.gid)

    @staticmethod
    def decode(data: bytes | None) -> Attachment:
        if data is None or len(data) != ATTACHMENT_SIZE:
            size = "none" if data is None else f"{len(data)} bytes"
            raise WireError(f"attachment: expected {ATTACHMENT_SIZE} bytes, got {size}")
        seq, stamp, length, gid = _ATTACHMENT.unpack(data)
        if length != GID_SIZE:
            raise WireError(f"attachment: GID length {length}, expected {GID_SIZE}")
        return Attachment(seq, stamp, gid)


# ------------------------------------------------------------------ messages


def _decode(data: bytes, msgtype: str, distro: str) -> Any:
    try:
        return typestore(distro).deserialize_cdr(data, msgtype)
    except Exception as exc:  # any malformed buffer: struct, index, unicode errors
        raise WireError(f"{msgtype}: bad CDR ({type(exc).__name__})") from None


def _finite(msgtype: str, *values: float) -> None:
    if not all(math.isfinite(x) for x in values):
        raise WireError(f"{msgtype}: non-finite field")


def _stamp(ts: Any, ns: int) -> Any:
    sec, nanosec = divmod(ns, _NS)
    return ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def _header(ts: Any, ns: int, frame: str) -> Any:
    return ts.types["std_msgs/msg/Header"](stamp=_stamp(ts, ns), frame_id=frame)


def _yaw(ts: Any, theta: float) -> Any:
    q = ts.types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
    _set_yaw(q, theta)
    return q


def _set_yaw(q: Any, theta: float) -> None:
    half = 0.5 * theta
    q.z, q.w = math.sin(half), math.cos(half)


def _theta(q: Any) -> float:
    return 2.0 * math.atan2(float(q.z), float(q.w))


def _ns(stamp: Any) -> int:
    return int(stamp.sec) * _NS + int(stamp.nanosec)


_MESSAGES = threading.local()


def _message(distro: str, msgtype: str, new: Callable[[Any], Any]) -> Any:
    """This thread's reusable message object of ``msgtype`` (built by ``new(typestore)``
    on first use): an encoder sets its fields and serialises it, instead of building a
    tree of message objects per sample."""
    cache = _MESSAGES.__dict__.setdefault("cache", {})
    msg = cache.get((distro, msgtype))
    if msg is None:
        msg = cache[(distro, msgtype)] = new(typestore(distro))
    return msg


def _set_stamp(header: Any, ns: int, frame: str) -> None:
    header.stamp.sec, header.stamp.nanosec = divmod(ns, _NS)
    header.frame_id = frame


def _new_twist(ts: Any) -> Any:
    vec = ts.types["geometry_msgs/msg/Vector3"]
    return ts.types[TWIST](linear=vec(x=0.0, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.0))


def encode_twist(v: float, omega: float, distro: str = DEFAULT_DISTRO) -> bytes:
    msg = _message(distro, TWIST, _new_twist)
    msg.linear.x, msg.angular.z = v, omega
    return bytes(typestore(distro).serialize_cdr(msg, TWIST))


def decode_twist(data: bytes, distro: str = DEFAULT_DISTRO) -> tuple[float, float]:
    """(v, omega) of a Twist; only linear.x and angular.z are used."""
    msg = _decode(data, TWIST, distro)
    lin, ang = msg.linear, msg.angular
    _finite(TWIST, lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)
    return float(lin.x), float(ang.z)


@dataclass(frozen=True)
class Pose2D:
    """A planar pose and body velocity at one instant (an Odometry message's content)."""

    stamp_ns: int
    x: float
    y: float
    theta: float
    v: float
    omega: float


def _new_odometry(ts: Any) -> Any:
    t = ts.types
    return t[ODOMETRY](
        header=_header(ts, 0, ""),
        child_frame_id="",
        pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=_new_pose(ts), covariance=np.zeros(36)),
        twist=t["geometry_msgs/msg/TwistWithCovariance"](
            twist=_new_twist(ts), covariance=np.zeros(36)
        ),
    )


def _new_pose(ts: Any) -> Any:
    t = ts.types
    return t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0), orientation=_yaw(ts, 0.0)
    )


def encode_odometry(
    pose: Pose2D,
    frame: str,
    child: str,
    position_var: float = 0.0,
    heading_var: float = 0.0,
    distro: str = DEFAULT_DISTRO,
) -> bytes:
    """An Odometry message; the pose covariance carries the stated x, y and yaw variances."""
    msg = _message(distro, ODOMETRY, _new_odometry)
    _set_stamp(msg.header, pose.stamp_ns, frame)
    msg.child_frame_id = child
    p = msg.pose.pose
    p.position.x, p.position.y = pose.x, pose.y
    _set_yaw(p.orientation, pose.theta)
    cov = msg.pose.covariance
    cov[0] = cov[7] = position_var
    cov[35] = heading_var
    msg.twist.twist.linear.x, msg.twist.twist.angular.z = pose.v, pose.omega
    return bytes(typestore(distro).serialize_cdr(msg, ODOMETRY))


def decode_odometry(data: bytes, distro: str = DEFAULT_DISTRO) -> Pose2D:
    msg = _decode(data, ODOMETRY, distro)
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    _finite(ODOMETRY, p.x, p.y, q.z, q.w, lin.x, ang.z)
    if abs(float(q.z) ** 2 + float(q.w) ** 2 - 1.0) > 1e-6:
        raise WireError(f"{ODOMETRY}: orientation is not a unit yaw quaternion")
    return Pose2D(
        _ns(msg.header.stamp), float(p.x), float(p.y), _theta(q), float(lin.x), float(ang.z)
    )


def encode_range(
    stamp_ns: int,
    frame: str,
    reading: float,
    field_of_view: float,
    min_range: float,
    max_range: float,
    variance: float = 0.0,
    distro: str = DEFAULT_DISTRO,
) -> bytes:
    """A sensor_msgs/Range (ULTRASOUND); ``variance`` where the distro has the field
    (built as recordings build it, :class:`formation_control.record.messages.Messages`)."""
    m = _messages(distro)
    header = m.header(stamp_ns, frame)
    return m.serialize(m.range(header, reading, field_of_view, min_range, max_range, variance))


@functools.cache
def _messages(distro: str) -> Any:
    from formation_control.record.messages import Messages

    return Messages(distro)


def decode_range(data: bytes, distro: str = DEFAULT_DISTRO) -> tuple[int, float]:
    """(stamp ns, range m) of a Range message."""
    msg = _decode(data, RANGE, distro)
    _finite(RANGE, msg.range)
    return _ns(msg.header.stamp), float(msg.range)


def encode_pose_stamped(
    stamp_ns: int, frame: str, x: float, y: float, theta: float, distro: str = DEFAULT_DISTRO
) -> bytes:
    msg = _message(
        distro,
        POSE_STAMPED,
        lambda ts: ts.types[POSE_STAMPED](header=_header(ts, 0, ""), pose=_new_pose(ts)),
    )
    _set_stamp(msg.header, stamp_ns, frame)
    msg.pose.position.x, msg.pose.position.y = x, y
    _set_yaw(msg.pose.orientation, theta)
    return bytes(typestore(distro).serialize_cdr(msg, POSE_STAMPED))


def decode_pose_stamped(data: bytes, distro: str = DEFAULT_DISTRO) -> tuple[int, float, float]:
    """(stamp ns, x, y) of a PoseStamped."""
    msg = _decode(data, POSE_STAMPED, distro)
    p = msg.pose.position
    _finite(POSE_STAMPED, p.x, p.y)
    return _ns(msg.header.stamp), float(p.x), float(p.y)


def _new_tf(ts: Any) -> Any:
    t = ts.types
    tr = t["geometry_msgs/msg/TransformStamped"](
        header=_header(ts, 0, ""),
        child_frame_id="",
        transform=t["geometry_msgs/msg/Transform"](
            translation=t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
            rotation=_yaw(ts, 0.0),
        ),
    )
    return t[TF](transforms=[tr])


def encode_tf(
    stamp_ns: int,
    parent: str,
    child: str,
    x: float,
    y: float,
    theta: float,
    distro: str = DEFAULT_DISTRO,
) -> bytes:
    """A TFMessage with one planar transform parent -> child."""
    msg = _message(distro, TF, _new_tf)
    tr = msg.transforms[0]
    _set_stamp(tr.header, stamp_ns, parent)
    tr.child_frame_id = child
    tr.transform.translation.x, tr.transform.translation.y = x, y
    _set_yaw(tr.transform.rotation, theta)
    return bytes(typestore(distro).serialize_cdr(msg, TF))
