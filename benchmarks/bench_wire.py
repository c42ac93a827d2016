"""Microseconds per message of the runtime's CDR codecs (formation_control.runtime.wire)
and, beside them, of rosbags' generated (de)serialisers on the same messages.

    python benchmarks/bench_wire.py [--repeat 20000]

Every call is a full encode or decode through wire's public functions (the checks
included), one message at a time, as the controller and the robots call them. Timed in
CPU time (``time.process_time``), so that a shared machine's other processes count less.
"""

from __future__ import annotations

import argparse
import time
import timeit
from collections.abc import Callable

from formation_control.bench.machine import describe_machine
from formation_control.record.distro import typestore
from formation_control.runtime import wire

POSE = wire.Pose2D(12_345_678_901, 1.25, -2.5, 0.7, 0.3, -0.1)
BASE = "robot_12/base_link"


def cases() -> dict[str, Callable[[], object]]:
    twist = wire.encode_twist(0.3, -0.1)
    odom = wire.encode_odometry(POSE, "map", BASE, 1e-4, 1e-3)
    rng = wire.encode_range(12_345_678_901, "robot_12/sonar_3", 1.5, 0.26, 0.02, 2.0, 1e-4)
    pose = wire.encode_pose_stamped(12_345_678_901, "map", 1.0, 2.0, 0.5)
    ts = typestore()
    return {
        "encode Twist": lambda: wire.encode_twist(0.3, -0.1),
        "encode Odometry": lambda: wire.encode_odometry(POSE, "map", BASE, 1e-4, 1e-3),
        "encode Range": lambda: wire.encode_range(
            12_345_678_901, "robot_12/sonar_3", 1.5, 0.26, 0.02, 2.0, 1e-4
        ),
        "encode PoseStamped": lambda: wire.encode_pose_stamped(
            12_345_678_901, "map", 1.0, 2.0, 0.5
        ),
        "encode TFMessage": lambda: wire.encode_tf(12_345_678_901, "map", BASE, 1.0, 2.0, 0.5),
        "decode Twist": lambda: wire.decode_twist(twist),
        "decode Odometry": lambda: wire.decode_odometry(odom),
        "decode Range": lambda: wire.decode_range(rng),
        "decode PoseStamped": lambda: wire.decode_pose_stamped(pose),
        "rosbags deserialize_cdr Twist": lambda: ts.deserialize_cdr(twist, wire.TWIST),
        "rosbags deserialize_cdr Odometry": lambda: ts.deserialize_cdr(odom, wire.ODOMETRY),
        "rosbags deserialize_cdr Range": lambda: ts.deserialize_cdr(rng, wire.RANGE),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=20000)
    args = parser.parse_args()
    print(f"Machine: {describe_machine()}")
    print("| call | CPU us per message (best of 5) |\n|---|---|")
    for name, fn in cases().items():
        fn()
        runs = timeit.repeat(fn, number=args.repeat, repeat=5, timer=time.process_time)
        best = min(runs) / args.repeat
        print(f"| {name} | {best * 1e6:.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
