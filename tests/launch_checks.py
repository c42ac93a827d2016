"""What a launched run must share with ``formation run`` of the same file (the runtime tests
over Zenoh and over ROS 2 both check it)."""

from __future__ import annotations

import json
from pathlib import Path


def assert_launch_matches_run(run: Path, launch: Path, robots: int, steps: int) -> None:
    """The summaries of ``run`` and ``launch`` (output folders) agree: the same number of
    steps, 0 collisions and limit violations, each robot's RMS tracking error within 20 %
    (and half a mm of rounding); and at least 95 % of the commands crossed, none malformed."""
    ran = json.loads((run / "summary.json").read_text())
    launched = json.loads((launch / "summary.json").read_text())
    assert launched["steps"] == ran["steps"] == steps
    assert launched["collision_steps"] == {"robot_robot": 0, "robot_obstacle": 0}
    assert launched["limit_violations"] == 0
    for i in map(str, range(1, robots + 1)):
        a, b = ran["tracking_error_mm"][i]["rms"], launched["tracking_error_mm"][i]["rms"]
        assert abs(b - a) <= 0.2 * a + 0.5
    rt = json.loads((launch / "runtime.json").read_text())
    assert rt["robots_reporting"] == robots
    assert rt["commands"]["accepted"] >= 0.95 * robots * steps
    assert rt["commands"]["malformed"] == 0 and rt["states"]["malformed"] == 0
