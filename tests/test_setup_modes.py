"""Round robots and formations led by one of the robots."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from formation_control import geometry
from formation_control.model import RobotParams, preset
from formation_control.model.state import FleetState
from formation_control.scenario.experiments import entity
from formation_control.sim import metrics
from formation_control.sim.noise import IDEAL
from formation_control.sim.simulator import simulate


def test_circle_robot_footprint() -> None:
    r = RobotParams.circle(0.15)
    assert (r.length, r.width, r.radius) == (0.0, 0.0, 0.15)
    assert r.half_diagonal == pytest.approx(0.15)
    assert r.half_width == pytest.approx(0.15)
    with pytest.raises(ValueError, match="length and width > 0, or a radius"):
        RobotParams(length=0.0, width=0.3)


def test_round_robots_clearance_is_centre_distance_minus_radii() -> None:
    setup = replace(entity(), robot=RobotParams.circle(0.15), duration=0.05)
    r = simulate(setup, preset("default"), 0)
    rr = metrics.robot_robot_clearance(r, setup)[0]  # pairs (1,2), (1,3), (2,3)
    xy = r.xy[0]
    d = [np.linalg.norm(xy[a] - xy[b]) - 0.30 for a, b in ((0, 1), (0, 2), (1, 2))]
    assert_allclose(rr, d, atol=1e-12)


@pytest.mark.slow
def test_entity_with_round_robots_passes_without_collision() -> None:
    setup = replace(entity(), robot=RobotParams.circle(0.15))
    r = simulate(setup, preset("default"), 0)
    s = metrics.summarize(r, setup, "entity", "default", 0)
    assert s["collision_steps"] == {"robot_robot": 0, "robot_obstacle": 0}
    assert max(v["steady_mean"] for v in s["tracking_error_mm"].values()) <= 25.0


def test_followers_ride_on_the_leading_robot() -> None:
    setup = replace(
        entity(), obstacles=geometry.empty_shapes(), noise=IDEAL, leader_robots=(2,), duration=20.0
    )
    # at any pose of robot 3 (index 2), the others' slots sit at their offsets relative to
    # robot 3's offset, rotated by robot 3's heading
    state = FleetState(
        np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 2.0]]),
        np.array([0.0, 0.0, np.pi / 2]),
        np.array([0.0, 0.0, 0.2]),
        np.array([0.0, 0.0, 0.1]),
    )
    slots = setup.slots(5.0, state)
    rel = setup.offsets[:2] - setup.offsets[2]  # robot 1/2 relative to robot 3
    rot = np.array([[0.0, -1.0], [1.0, 0.0]])  # 90 degrees
    assert_allclose(slots.xy[:2], np.array([1.0, 2.0]) + rel @ rot.T, atol=1e-12)
    assert_allclose(slots.heading[:2], np.pi / 2)
    assert_allclose(slots.xy[2], setup.slots(5.0).xy[2])  # the leader keeps its own slot
    r = simulate(setup, preset("default"), 0)
    assert np.all(np.isfinite(r.left))
    assert r.error[-100:].max() < 0.05  # followers settle on the real leader
