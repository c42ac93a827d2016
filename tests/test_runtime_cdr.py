"""The runtime's fixed-layout CDR against rosbags' serialiser and deserialiser, the
reference: the same bytes for random messages of every distro, and the same payloads
accepted and the same values read from random mutants of them."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("zenoh")

from formation_control.record.distro import DISTROS, typestore  # noqa: E402
from formation_control.record.messages import Messages  # noqa: E402
from formation_control.runtime import cdr, wire  # noqa: E402

N = 200
ALPHABET = list("abz_/09") + ["é", "ß", "→", "𝛑"]


def _text(rng: np.random.Generator) -> str:
    return "".join(rng.choice(ALPHABET, size=int(rng.integers(0, 24))))


def _stamp(rng: np.random.Generator) -> int:
    return int(rng.integers(0, 2**31 - 1)) * 1_000_000_000 + int(rng.integers(0, 10**9))


def _float(rng: np.random.Generator) -> float:
    kind = rng.integers(0, 4)
    if kind == 0:
        return float(rng.normal() * 10.0 ** rng.integers(-300, 300))
    if kind == 1:
        return float(rng.choice([0.0, -0.0, 1.0, -1.0, 1e-310, math.pi]))
    return float(rng.uniform(-10, 10))


def _float32(rng: np.random.Generator) -> float:
    return float(np.float32(rng.uniform(-1e3, 1e3))) if rng.random() < 0.5 else _float(rng) % 1e30


def _cases(distro: str, rng: np.random.Generator):
    """(message name, our bytes, rosbags' bytes of the same message)."""
    m = Messages(distro)
    ts = typestore(distro)
    for _ in range(N):
        ns, frame, child = _stamp(rng), _text(rng), _text(rng)
        x, y, th, v, w, pv, hv = (_float(rng) for _ in range(7))
        th = float(rng.uniform(-10, 10))
        yield "twist", wire.encode_twist(v, w, distro), m.serialize(m.twist(v, w))
        cov = np.zeros(36)
        cov[0] = cov[7] = pv
        cov[35] = hv
        ref = m.odometry(m.header(ns, frame), child, m.pose(x, y, th), m.twist(v, w), cov)
        ours = wire.encode_odometry(wire.Pose2D(ns, x, y, th, v, w), frame, child, pv, hv, distro)
        yield "odometry", ours, m.serialize(ref)
        r, fov, lo, hi, var = (_float32(rng) for _ in range(5))
        ref = m.range(m.header(ns, frame), r, fov, lo, hi, var)
        yield "range", wire.encode_range(ns, frame, r, fov, lo, hi, var, distro), m.serialize(ref)
        ps = ts.types[wire.POSE_STAMPED](header=m.header(ns, frame), pose=m.pose(x, y, th))
        ours = wire.encode_pose_stamped(ns, frame, x, y, th, distro)
        yield "pose_stamped", ours, m.serialize(ps)
        ref = m.tf([m.transform(ns, frame, child, x, y, th)])
        yield "tf", wire.encode_tf(ns, frame, child, x, y, th, distro), m.serialize(ref)


@pytest.mark.parametrize("distro", sorted(DISTROS))
def test_the_fixed_layouts_write_rosbags_bytes_for_random_messages(distro):
    rng = np.random.default_rng(sum(map(ord, distro)))
    seen = set()
    for name, ours, ref in _cases(distro, rng):
        assert ours == ref, name
        seen.add(name)
    assert seen == {"twist", "odometry", "range", "pose_stamped", "tf"}


def test_range_has_variance_exactly_in_the_distros_whose_definition_has_it():
    for distro in DISTROS:
        fields = typestore(distro).types[wire.RANGE].__dataclass_fields__
        assert cdr.RANGE_VARIANCE[distro] == ("variance" in fields)


def test_the_known_type_hashes_are_the_typestores():
    for (distro, msgtype), digest in wire.KNOWN_HASHES.items():
        assert digest == str(typestore(distro).hash_rihs01(msgtype))
    assert len(wire.KNOWN_HASHES) == 5 * len(DISTROS)


def _reference(data: bytes, msgtype: str, distro: str) -> tuple | None:
    """What rosbags reads from ``data`` in the shape our reader returns; None when it
    refuses the payload."""
    try:
        msg = typestore(distro).deserialize_cdr(data, msgtype)
    except Exception:
        return None
    if msgtype == wire.TWIST:
        a, b = msg.linear, msg.angular
        return (a.x, a.y, a.z, b.x, b.y, b.z)
    ns = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
    if msgtype == wire.RANGE:
        return ns, msg.range
    p = msg.pose.pose if msgtype == wire.ODOMETRY else msg.pose
    if msgtype == wire.POSE_STAMPED:
        return ns, p.position.x, p.position.y
    t = msg.twist.twist
    q = p.orientation
    return ns, p.position.x, p.position.y, q.z, q.w, t.linear.x, t.angular.z


def _ours(data: bytes, msgtype: str, distro: str) -> tuple | None:
    try:
        if msgtype == wire.TWIST:
            return cdr.decode_twist(data)
        if msgtype == wire.RANGE:
            return cdr.decode_range(data, cdr.RANGE_VARIANCE[distro])
        if msgtype == wire.ODOMETRY:
            return cdr.decode_odometry(data)
        return cdr.decode_pose_stamped(data)
    except cdr.CdrError:
        return None


def _same(a: tuple, b: tuple) -> bool:
    return len(a) == len(b) and all(
        (x == y) or (math.isnan(x) and math.isnan(y)) for x, y in zip(a, b, strict=True)
    )


def _mutants(data: bytes, rng: np.random.Generator):
    yield data
    yield data[: int(rng.integers(0, len(data)))]
    yield data + bytes(int(rng.integers(1, 9)))
    for _ in range(6):
        b = bytearray(data)
        k = int(rng.integers(0, len(b)))
        b[k] = int(rng.integers(0, 256)) if rng.random() < 0.7 else b[k] ^ 0x80
        yield bytes(b)
    b = bytearray(data)
    b[1] ^= 1  # the other byte order
    yield bytes(b)


TYPES = {"twist": wire.TWIST, "odometry": wire.ODOMETRY, "range": wire.RANGE}
TYPES["pose_stamped"] = wire.POSE_STAMPED


@pytest.mark.parametrize("distro", sorted(DISTROS))
def test_the_readers_accept_and_read_what_rosbags_does_on_random_mutants(distro):
    rng = np.random.default_rng(7 + len(distro))
    accepted = refused = 0
    for name, ours, _ in _cases(distro, rng):
        if name not in TYPES:
            continue
        for data in _mutants(ours, rng):
            want = _reference(data, TYPES[name], distro)
            got = _ours(data, TYPES[name], distro)
            assert (got is None) == (want is None), (name, data)
            if got is not None:
                assert _same(got, want), (name, data)
                accepted += 1
            else:
                refused += 1
    assert accepted > 1000 and refused > 1000


@pytest.mark.parametrize(
    "data",
    [
        b"",
        b"\x00\x01\x00",
        b"\x01\x01\x00\x00" + bytes(48),  # an unknown encapsulation
        b"\x00\x02\x00\x00" + bytes(48),
        wire.encode_twist(0.1, 0.2)[:-1],
        wire.encode_twist(0.1, 0.2) + bytes(4),  # more than 3 trailing bytes
    ],
)
def test_malformed_twists_are_refused(data):
    with pytest.raises(wire.WireError):
        wire.decode_twist(data)


def test_frames_with_a_bad_length_terminator_or_utf8_are_refused():
    good = wire.encode_pose_stamped(5, "map", 1.0, 2.0, 0.3)
    assert wire.decode_pose_stamped(good) == (5, 1.0, 2.0)
    cases = [
        good[:12] + (0).to_bytes(4, "little") + good[16:],  # length 0: no terminator
        good[:12] + (999).to_bytes(4, "little") + good[16:],  # past the end
        good[:19] + b"x" + good[20:],  # "map" not NUL-terminated
        good[:16] + b"\xff\xfe" + good[18:],  # not UTF-8
    ]
    for data in cases:
        with pytest.raises(wire.WireError):
            wire.decode_pose_stamped(data)
