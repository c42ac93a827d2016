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

import math
import os
import struct
from dataclasses import dataclass
from typing import NamedTuple

from formation_control.runtime import cdr

try:
    from formation_control.record.distro import DEFAULT_DISTRO, check_distro, typestore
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


_SAME = ("humble", "jazzy", "kilted")
KNOWN_HASHES = {
    (d, t): "RIHS01_" + h
    for t, h, distros in [
        (TWIST, "9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a", _SAME),
        (ODOMETRY, "3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0", _SAME),
        (RANGE, "9430b1915b94d4268ff903679e8ecd09b6a67d331bd028738ec1eeb592891ebd", ("humble",)),
        (RANGE, "b42b62562e93cbfe9d42b82fe5994dfa3d63d7d5c90a317981703f7388adff3a", _SAME[1:]),
        (POSE_STAMPED, "10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8", _SAME),
        (TF, "e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087", _SAME),
    ]
    for d in distros
}
"""The RIHS01 hashes of the runtime's types, as rosbags' typestore computes them (the
tests check it), so that a robot process needs no typestore to name its topics."""


def type_hash(msgtype: str, distro: str = DEFAULT_DISTRO) -> str:
    """The RIHS01 hash of a message type (``RIHS01_<64 hex digits>``)."""
    known = KNOWN_HASHES.get((distro, msgtype))
    return known if known is not None else str(typestore(distro).hash_rihs01(msgtype))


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
# The payloads come from the fixed layouts of :mod:`formation_control.runtime.cdr`
# (rosbags' bytes, checked by the tests); a decoder's CdrError becomes a WireError.


def _finite(msgtype: str, *values: float) -> None:
    if not all(map(math.isfinite, values)):
        raise WireError(f"{msgtype}: non-finite field")


def _bad(msgtype: str, exc: Exception) -> WireError:
    return WireError(f"{msgtype}: bad CDR ({exc})")


def _yaw(theta: float) -> tuple[float, float]:
    """(z, w) of the unit quaternion of a rotation by ``theta`` about +z."""
    half = 0.5 * theta
    return math.sin(half), math.cos(half)


def _theta(qz: float, qw: float) -> float:
    return 2.0 * math.atan2(qz, qw)


def encode_twist(v: float, omega: float, distro: str = DEFAULT_DISTRO) -> bytes:
    """A Twist (the same bytes in every distro)."""
    return cdr.encode_twist(v, omega)


def decode_twist(data: bytes, distro: str = DEFAULT_DISTRO) -> tuple[float, float]:
    """(v, omega) of a Twist; only linear.x and angular.z are used."""
    try:
        values = cdr.decode_twist(data)
    except cdr.CdrError as exc:
        raise _bad(TWIST, exc) from None
    _finite(TWIST, *values)
    return values[0], values[5]


class Pose2D(NamedTuple):
    """A planar pose and body velocity at one instant (an Odometry message's content; a
    named tuple: built for every state received)."""

    stamp_ns: int
    x: float
    y: float
    theta: float
    v: float
    omega: float


def encode_odometry(
    pose: Pose2D,
    frame: str,
    child: str,
    position_var: float = 0.0,
    heading_var: float = 0.0,
    distro: str = DEFAULT_DISTRO,
) -> bytes:
    """An Odometry message; the pose covariance carries the stated x, y and yaw variances."""
    qz, qw = _yaw(pose.theta)
    return cdr.encode_odometry(
        pose.stamp_ns,
        frame,
        child,
        pose.x,
        pose.y,
        qz,
        qw,
        pose.v,
        pose.omega,
        position_var,
        heading_var,
    )


def decode_odometry(data: bytes, distro: str = DEFAULT_DISTRO) -> Pose2D:
    try:
        stamp, x, y, qz, qw, v, omega = cdr.decode_odometry(data)
    except cdr.CdrError as exc:
        raise _bad(ODOMETRY, exc) from None
    _finite(ODOMETRY, x, y, qz, qw, v, omega)
    if abs(qz**2 + qw**2 - 1.0) > 1e-6:
        raise WireError(f"{ODOMETRY}: orientation is not a unit yaw quaternion")
    return Pose2D(stamp, x, y, _theta(qz, qw), v, omega)


def _variance(distro: str) -> bool:
    if distro not in cdr.RANGE_VARIANCE:
        check_distro(distro)
    return cdr.RANGE_VARIANCE[distro]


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
    """A sensor_msgs/Range (ULTRASOUND); ``variance`` where the distro has the field."""
    return cdr.encode_range(
        stamp_ns,
        frame,
        reading,
        field_of_view,
        min_range,
        max_range,
        variance,
        _variance(distro),
    )


def decode_range(data: bytes, distro: str = DEFAULT_DISTRO) -> tuple[int, float]:
    """(stamp ns, range m) of a Range message."""
    try:
        stamp, reading = cdr.decode_range(data, _variance(distro))
    except cdr.CdrError as exc:
        raise _bad(RANGE, exc) from None
    _finite(RANGE, reading)
    return stamp, reading


def encode_pose_stamped(
    stamp_ns: int, frame: str, x: float, y: float, theta: float, distro: str = DEFAULT_DISTRO
) -> bytes:
    return cdr.encode_pose_stamped(stamp_ns, frame, x, y, *_yaw(theta))


def decode_pose_stamped(data: bytes, distro: str = DEFAULT_DISTRO) -> tuple[int, float, float]:
    """(stamp ns, x, y) of a PoseStamped."""
    try:
        stamp, x, y = cdr.decode_pose_stamped(data)
    except cdr.CdrError as exc:
        raise _bad(POSE_STAMPED, exc) from None
    _finite(POSE_STAMPED, x, y)
    return stamp, x, y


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
    return cdr.encode_tf(stamp_ns, parent, child, x, y, *_yaw(theta))
