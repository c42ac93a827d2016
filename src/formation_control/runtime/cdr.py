"""Fixed-layout CDR of the messages the runtime exchanges every tick, packed and read
with precompiled :class:`struct.Struct` objects, without message objects.

A CDR payload is a 4-byte encapsulation header (``00 01 00 00``: CDR little-endian;
``00 00`` is big-endian) followed by the fields in definition order, each aligned to its
own size (at most 8) counted from the end of the header. A string is a uint32 length that
counts a NUL terminator, then the UTF-8 bytes and the NUL. The layouts written here, with
``str`` for such a string and ``pad4``/``pad8`` for zero padding to the next multiple:

- ``geometry_msgs/msg/Twist``: 6 float64 (linear x y z, angular x y z), 52 bytes.
- ``std_msgs/msg/Header`` (the head of the others): int32 sec, uint32 nanosec, str frame.
- ``nav_msgs/msg/Odometry``: Header, pad4, str child_frame_id, pad8, 85 float64: position
  x y z, orientation x y z w, 36 pose covariance, linear x y z, angular x y z,
  36 twist covariance.
- ``sensor_msgs/msg/Range``: Header, uint8 radiation_type, pad4, float32 field_of_view,
  min_range, max_range, range, and float32 variance from Jazzy on.
- ``geometry_msgs/msg/PoseStamped``: Header, pad8, 7 float64 (position, orientation).
- ``tf2_msgs/msg/TFMessage`` of one transform: uint32 count 1, Header, pad4, str child,
  pad8, 7 float64 (translation x y z, rotation x y z w).

The bytes are those of rosbags' serialiser for every distro (the tests compare them over
many random messages). The readers accept what rosbags' deserialiser accepts: either
byte order, at most 3 trailing bytes, string lengths that fit and end in a NUL over valid
UTF-8; anything else raises :class:`CdrError`.
"""

from __future__ import annotations

import functools
import struct

__all__ = [
    "HEADER_LE",
    "RANGE_VARIANCE",
    "CdrError",
    "decode_odometry",
    "decode_pose_stamped",
    "decode_range",
    "decode_twist",
    "encode_odometry",
    "encode_pose_stamped",
    "encode_range",
    "encode_tf",
    "encode_twist",
]

HEADER_LE = b"\x00\x01\x00\x00"
RANGE_VARIANCE = {"humble": False, "jazzy": True, "kilted": True}
"""Whether a distro's ``sensor_msgs/msg/Range`` ends in the float32 ``variance``."""
_NS = 1_000_000_000
_ULTRASOUND = 0  # sensor_msgs/msg/Range.ULTRASOUND


class CdrError(ValueError):
    """A payload that is not the CDR of the expected message."""


def _pad(offset: int, align: int) -> int:
    return -offset % align


def _layout(order: str, *parts: tuple[str, int]) -> str:
    """A struct format over ``parts`` ((code, count) with code in ``d f i I B s``, ``s``
    of ``count`` bytes, or ``z``: ``count`` float64 zeros, written as zero bytes) with
    CDR's padding, offsets counted after the 4-byte header."""
    size = {"d": 8, "z": 8, "f": 4, "i": 4, "I": 4, "B": 1, "s": 1}
    fmt, pos = [order, "4s"], 0
    for code, count in parts:
        pad = _pad(pos, size[code])
        if pad:
            fmt.append(f"{pad}x")
        fmt.append(f"{8 * count}x" if code == "z" else f"{count}{code}")
        pos += pad + size[code] * count
    return "".join(fmt)


def _head(frame_len: int) -> tuple[tuple[str, int], ...]:
    """Header's parts: sec, nanosec, the frame string of ``frame_len`` bytes with NUL."""
    return (("i", 1), ("I", 1), ("I", 1), ("s", frame_len))


# ------------------------------------------------------------------ writers


_TWIST = struct.Struct(_layout("<", ("d", 1), ("z", 4), ("d", 1)))


def encode_twist(v: float, omega: float) -> bytes:
    """A Twist with linear.x ``v`` and angular.z ``omega``, every other field zero."""
    return _TWIST.pack(HEADER_LE, v, omega)


@functools.lru_cache(maxsize=1024)
def _odometry(order: str, frame_len: int, child_len: int) -> struct.Struct:
    # x y, (z qx qy), qz qw, covariance (x,x) (6) (y,y) (27) (yaw,yaw), linear.x (4)
    # angular.z, (36 twist covariance)
    floats: tuple[tuple[str, int], ...] = (("d", 2), ("z", 3), ("d", 2), ("d", 1), ("z", 6))
    floats += (("d", 1), ("z", 27), ("d", 1), ("d", 1), ("z", 4), ("d", 1), ("z", 36))
    return struct.Struct(_layout(order, *_head(frame_len), ("I", 1), ("s", child_len), *floats))


def _str(text: str) -> bytes:
    return text.encode()


def encode_odometry(
    stamp_ns: int,
    frame: str,
    child: str,
    x: float,
    y: float,
    qz: float,
    qw: float,
    v: float,
    omega: float,
    position_var: float,
    heading_var: float,
) -> bytes:
    """An Odometry of a planar pose (orientation (0, 0, qz, qw)) and body velocity; the pose
    covariance has ``position_var`` at (x, x) and (y, y), ``heading_var`` at (yaw, yaw),
    and every other entry, the twist covariance included, is zero."""
    f, c = _str(frame), _str(child)
    sec, nsec = divmod(stamp_ns, _NS)
    return _odometry("<", len(f) + 1, len(c) + 1).pack(
        HEADER_LE,
        sec,
        nsec,
        len(f) + 1,
        f,
        len(c) + 1,
        c,
        x,
        y,
        qz,
        qw,
        position_var,
        position_var,
        heading_var,
        v,
        omega,
    )


@functools.lru_cache(maxsize=1024)
def _range(order: str, frame_len: int, variance: bool) -> struct.Struct:
    return struct.Struct(_layout(order, *_head(frame_len), ("B", 1), ("f", 4 + variance)))


def encode_range(
    stamp_ns: int,
    frame: str,
    reading: float,
    field_of_view: float,
    min_range: float,
    max_range: float,
    variance: float,
    with_variance: bool,
) -> bytes:
    """An ULTRASOUND Range; ``variance`` written only ``with_variance`` (Jazzy on)."""
    f = _str(frame)
    sec, nsec = divmod(stamp_ns, _NS)
    extra = (variance,) if with_variance else ()
    return _range("<", len(f) + 1, with_variance).pack(
        HEADER_LE,
        sec,
        nsec,
        len(f) + 1,
        f,
        _ULTRASOUND,
        field_of_view,
        min_range,
        max_range,
        reading,
        *extra,
    )


@functools.lru_cache(maxsize=1024)
def _pose_stamped(order: str, frame_len: int) -> struct.Struct:
    return struct.Struct(_layout(order, *_head(frame_len), ("d", 2), ("z", 3), ("d", 2)))


def encode_pose_stamped(
    stamp_ns: int, frame: str, x: float, y: float, qz: float, qw: float
) -> bytes:
    """A PoseStamped at (x, y, 0) with orientation (0, 0, qz, qw)."""
    f = _str(frame)
    sec, nsec = divmod(stamp_ns, _NS)
    return _pose_stamped("<", len(f) + 1).pack(HEADER_LE, sec, nsec, len(f) + 1, f, x, y, qz, qw)


@functools.lru_cache(maxsize=1024)
def _tf(frame_len: int, child_len: int) -> struct.Struct:
    parts = (("I", 1), *_head(frame_len), ("I", 1), ("s", child_len), ("d", 2), ("z", 3), ("d", 2))
    return struct.Struct(_layout("<", *parts))


def encode_tf(
    stamp_ns: int, parent: str, child: str, x: float, y: float, qz: float, qw: float
) -> bytes:
    """A TFMessage of one transform parent -> child: translation (x, y, 0), rotation
    (0, 0, qz, qw)."""
    f, c = _str(parent), _str(child)
    sec, nsec = divmod(stamp_ns, _NS)
    return _tf(len(f) + 1, len(c) + 1).pack(
        HEADER_LE, 1, sec, nsec, len(f) + 1, f, len(c) + 1, c, x, y, qz, qw
    )


# ------------------------------------------------------------------ readers
# Each reader unpacks the fields the runtime uses and skips the others (``x`` padding of
# the same size), so a payload is accepted or refused on its full layout.


def _both(fmt: str) -> dict[str, struct.Struct]:
    return {o: struct.Struct(o + fmt) for o in "<>"}


_U32 = _both("I")
_HEAD = _both("4xiII")  # encapsulation, sec, nanosec, frame length
_TWIST_IN = _both("6d")
# Odometry's 85 float64: x y (skip z, qx, qy) qz qw (skip 36 covariance) linear.x
# (skip linear y z, angular x y) angular.z (skip 36 covariance)
_ODOMETRY_IN = _both("2d24x2d288xd32xd288x")
# Range's float32 field_of_view min_range max_range (skipped) range [variance (skipped)]
_RANGE_IN = {(o, v): struct.Struct(o + "12xf" + "4x" * v) for o in "<>" for v in (False, True)}
_POSE_IN = _both("2d40x")  # position x y (skip z and the orientation)


def _string(data: bytes, pos: int, length: int) -> int:
    """The offset after the string whose ``length`` was read at ``pos`` (offsets count
    from the end of the header), checking the length, the terminator and the UTF-8."""
    end = pos + 4 + length
    if length < 1 or end + 4 > len(data):
        raise CdrError(f"invalid string length {length} at offset {pos}")
    if data[3 + end] != 0:
        raise CdrError(f"missing string terminator at offset {end - 1}")
    try:
        data[8 + pos : 3 + end].decode()
    except UnicodeDecodeError:
        raise CdrError(f"string at offset {pos} is not UTF-8") from None
    return end


def _header(data: bytes) -> tuple[str, int, int]:
    """(byte order '<' or '>', stamp ns, offset after the frame) of a payload that starts
    with the encapsulation header and a std_msgs/Header."""
    if len(data) < 16 or data[0] != 0 or data[1] > 1:
        if len(data) >= 4 and data[0] == 0 and data[1] <= 1:
            raise CdrError("payload too short")
        raise CdrError("invalid or unsupported CDR encapsulation")
    order = "<" if data[1] else ">"
    sec, nsec, length = _HEAD[order].unpack_from(data)
    return order, sec * _NS + nsec, _string(data, 8, length)


def _next_string(data: bytes, pos: int, order: str) -> int:
    pos += -pos % 4
    if pos + 8 > len(data):
        raise CdrError("payload too short")
    return _string(data, pos, _U32[order].unpack_from(data, 4 + pos)[0])


def _fixed(data: bytes, pos: int, block: struct.Struct, align: int) -> tuple[float, ...]:
    """``block`` unpacked at ``pos`` aligned to ``align``, after the size check of the
    whole payload (it ends with the block, or at most 3 bytes later)."""
    pos += -pos % align
    extra = len(data) - 4 - pos - block.size
    if extra < 0:
        raise CdrError("payload too short")
    if extra > 3:
        raise CdrError("payload too long")
    return block.unpack_from(data, 4 + pos)


def decode_twist(data: bytes) -> tuple[float, ...]:
    """The 6 float64 of a Twist: linear x y z, angular x y z."""
    if len(data) < 4 or data[0] != 0 or data[1] > 1:
        raise CdrError("invalid or unsupported CDR encapsulation")
    return _fixed(data, 0, _TWIST_IN["<" if data[1] else ">"], 8)


def decode_odometry(data: bytes) -> tuple[int, float, float, float, float, float, float]:
    """(stamp ns, x, y, qz, qw, linear.x, angular.z) of an Odometry."""
    order, stamp, pos = _header(data)
    pos = _next_string(data, pos, order)
    return (stamp, *_fixed(data, pos, _ODOMETRY_IN[order], 8))  # type: ignore[return-value]


def decode_range(data: bytes, with_variance: bool) -> tuple[int, float]:
    """(stamp ns, range) of a Range (``with_variance``: Jazzy's layout and later)."""
    order, stamp, pos = _header(data)
    # radiation_type (uint8, skipped), then the float32 aligned to 4
    return stamp, _fixed(data, pos + 1, _RANGE_IN[(order, with_variance)], 4)[0]


def decode_pose_stamped(data: bytes) -> tuple[int, float, float]:
    """(stamp ns, x, y) of a PoseStamped."""
    order, stamp, pos = _header(data)
    x, y = _fixed(data, pos, _POSE_IN[order], 8)
    return stamp, x, y
