"""The built-in ``crossing`` scenes: the files are what the generator writes, the layout
holds what its docstring says, and the 400-robot scene runs safely."""

from __future__ import annotations

import math

import numpy as np
import pytest

import formation_control as fc
from formation_control.scenario import builtin_text, load_builtin
from formation_control.scenario.crossing import (
    SIZES,
    TRAVEL,
    crossing_scenario,
    crossing_text,
    travel_time,
)


@pytest.mark.parametrize(("name", "n"), [("crossing_400", 400), ("crossing", 10_000)])
def test_the_files_are_the_generators_output(name: str, n: int) -> None:
    assert builtin_text(name) == crossing_text(n)


def test_layout_of_the_400_robot_scene() -> None:
    data = crossing_scenario(400)
    groups = [
        {"count": 400 - sum(g["count"] for g in data["groups"]), **data},
        *data["groups"],
    ]
    counts = [g["count"] for g in groups]
    assert sum(counts) == 400 and len(counts) == 100
    assert counts == [SIZES[k % 4] for k in range(100)]
    heads = set()
    for g in groups:
        (a, b) = g["leader"]["waypoints"]
        d = np.subtract(b, a)
        assert math.hypot(*d) == pytest.approx(TRAVEL, abs=1e-3)
        assert min(abs(d[0]), abs(d[1])) < 1e-3  # along a lane: an axis
        heads.add((round(d[0] / TRAVEL), round(d[1] / TRAVEL)))
    assert heads == {(1, 0), (-1, 0), (0, 1), (0, -1)}  # four streams
    assert data["duration"] == pytest.approx(2 * travel_time()) and travel_time() == 21.0
    assert len(data["obstacles"]) == 8
    _, setup, _, _ = load_builtin("crossing_400")  # builds: no start overlaps
    assert setup.n == 400 and int(setup.group.max()) == 99
    with pytest.raises(ValueError, match="multiple of 16"):
        crossing_scenario(401)


@pytest.mark.slow
def test_the_400_robot_crossing_is_safe_and_arrives() -> None:
    s = fc.run("crossing_400").summary
    assert s.collisions == 0
    # measured: 95 of the 100 formations arrive (seed 0, default controller)
    assert s.arrived_share is not None and s.arrived_share >= 0.90
    assert s.min_clearance_m["robot_robot"] > 0.0
