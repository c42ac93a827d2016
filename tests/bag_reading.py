"""Reading rosbag2 / MCAP recordings back in the tests: the independent ``mcap`` reader
with its ROS 2 decoder (the schemas embedded in the file), and rosbags."""

from __future__ import annotations

import dataclasses
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import yaml


@dataclasses.dataclass
class Decoded:
    """Everything in one bag, per topic in log-time order."""

    schema: dict[str, str]  # topic -> schema name
    log_time: dict[str, list[int]]
    publish_time: dict[str, list[int]]
    msgs: dict[str, list[Any]]
    profile: str
    metadata: dict[str, Any]


def read_bag(bag: Path) -> Decoded:
    from mcap import reader as mcap_reader
    from mcap_ros2 import decoder as mcap_ros2_decoder

    assert sorted(f.name for f in bag.iterdir()) == sorted([f"{bag.name}.mcap", "metadata.yaml"])
    mcap_file = bag / f"{bag.name}.mcap"
    with mcap_file.open("rb") as f:
        assert f.read(8) == b"\x89MCAP0\r\n"
        f.seek(-8, 2)
        assert f.read(8) == b"\x89MCAP0\r\n"
    schema: dict[str, str] = {}
    log_time: dict[str, list[int]] = defaultdict(list)
    publish_time: dict[str, list[int]] = defaultdict(list)
    msgs: dict[str, list[Any]] = defaultdict(list)
    with mcap_file.open("rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[mcap_ros2_decoder.DecoderFactory()])
        profile = reader.get_header().profile
        for sch, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            assert channel.message_encoding == "cdr"
            assert sch is not None and sch.encoding == "ros2msg"
            schema[channel.topic] = sch.name
            log_time[channel.topic].append(message.log_time)
            publish_time[channel.topic].append(message.publish_time)
            msgs[channel.topic].append(decoded)
    metadata = yaml.safe_load((bag / "metadata.yaml").read_text())
    return Decoded(schema, dict(log_time), dict(publish_time), dict(msgs), profile, metadata)


def yaw(q: Any) -> float:
    assert q.x == 0.0 and q.y == 0.0
    assert math.isclose(q.z**2 + q.w**2, 1.0, abs_tol=1e-12)
    return 2.0 * math.atan2(q.z, q.w)


def angle_diff(a: Any, b: Any) -> np.ndarray:
    d = np.asarray(a) - np.asarray(b)
    return np.abs((d + np.pi) % (2 * np.pi) - np.pi)


def stamp_ns(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def sonar_run(duration: float = 2.0) -> tuple[Any, Any]:
    """(setup, result) of the entity scenario with a ring of 4 sonars and the platform
    noise model, ``duration`` s (seed 0): every topic of a recording has messages."""
    from formation_control.model import preset
    from formation_control.scenario.experiments import entity
    from formation_control.sim.noise import PLATFORM
    from formation_control.sim.sensors import SensorSuite, SonarRing
    from formation_control.sim.simulator import simulate

    ring = SonarRing(count=4, cone_deg=30.0, max_range=2.0, noise=0.01)
    setup = dataclasses.replace(
        entity(),
        duration=duration,
        noise=PLATFORM,
        sensors=SensorSuite(kind="sonar", sonar=ring),
    )
    return setup, simulate(setup, preset("default"), 0)
