"""Sonar ring, obstacle estimates from its points, and odometry."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from formation_control import geometry
from formation_control.model import preset
from formation_control.scenario.experiments import entity
from formation_control.sim import metrics
from formation_control.sim.noise import IDEAL
from formation_control.sim.sensors import (
    Odometry,
    SensorSuite,
    SonarRing,
    beam_angles,
    points_to_shapes,
    sonar_points,
    sonar_ranges,
)
from formation_control.sim.simulator import simulate

OBS = geometry.concat(geometry.rectangle([1.0, 0.0], 0.2, 0.4), geometry.circle([0.0, -1.0], 0.25))
NARROW = SonarRing(count=4, cone_deg=1e-3, max_range=2.0, noise=0.0)


def test_beam_angles_start_ahead_and_turn_left() -> None:
    assert_allclose(beam_angles(NARROW), [0.0, np.pi / 2, np.pi, 3 * np.pi / 2])


def test_narrow_beams_read_hand_computed_ranges() -> None:
    # robot at the origin facing +x: ahead the rectangle's near face at x = 0.9;
    # left nothing (max range); behind nothing; right the circle's top at y = -0.75
    r = sonar_ranges(np.zeros((1, 2)), np.zeros(1), OBS, NARROW)
    assert_allclose(r, [[0.9, 2.0, 2.0, 0.75]], atol=2e-4)


def test_heading_rotates_the_ring() -> None:
    r = sonar_ranges(np.zeros((1, 2)), np.array([np.pi / 2]), OBS, NARROW)
    # now beam 0 looks along +y (nothing), beam 1 along -x (nothing), beam 2 along -y
    assert_allclose(r, [[2.0, 2.0, 0.75, 0.9]], atol=2e-4)


def test_a_wide_cone_sees_an_obstacle_off_its_axis() -> None:
    # a circle of radius 0.1 at 1 m, 20 degrees off the beam axis: a 1 degree cone misses
    # it, a 60 degree cone sees it at about 0.9 m
    c = geometry.circle([np.cos(np.radians(20)), np.sin(np.radians(20))], 0.1)
    narrow = sonar_ranges(np.zeros((1, 2)), np.zeros(1), c, SonarRing(1, 1.0, 2.0, 0.0))
    wide = sonar_ranges(np.zeros((1, 2)), np.zeros(1), c, SonarRing(1, 60.0, 2.0, 0.0))
    assert narrow[0, 0] == pytest.approx(2.0)
    assert 0.9 - 5e-3 < wide[0, 0] < 0.95


def test_noise_is_seeded_and_max_range_stays_exact() -> None:
    ring = replace(NARROW, noise=0.01)
    a = sonar_ranges(np.zeros((1, 2)), np.zeros(1), OBS, ring, np.random.default_rng(3))
    b = sonar_ranges(np.zeros((1, 2)), np.zeros(1), OBS, ring, np.random.default_rng(3))
    assert_allclose(a, b)
    assert a[0, 1] == 2.0 and a[0, 2] == 2.0  # nothing seen: no noise added
    assert abs(a[0, 0] - 0.9) < 0.05


def test_points_land_on_the_surfaces_and_group_into_hulls() -> None:
    r = sonar_ranges(np.zeros((1, 2)), np.zeros(1), OBS, NARROW)
    pts = sonar_points(np.zeros((1, 2)), np.zeros(1), r, NARROW)
    assert len(pts) == 2  # two readings below max range
    assert_allclose(np.sort(pts.vertices[:, 0, 0]), [0.0, 0.9], atol=2e-4)
    # a cloud on two separate faces -> two estimates; a triangle of points -> a polygon
    cloud = np.array([[1.0, -0.1], [1.0, 0.0], [1.0, 0.1], [3.0, 0.0], [3.1, 0.1], [3.0, 0.2]])
    shapes = points_to_shapes(cloud)
    assert len(shapes) == 2
    assert sorted(shapes.kind) == ["polygon", "wall"]
    assert len(points_to_shapes(np.zeros((0, 2)))) == 0


def test_odometry_without_drift_follows_the_true_pose() -> None:
    setup = replace(
        entity(), duration=5.0, noise=IDEAL, sensors=SensorSuite(odometry=Odometry(0.0))
    )
    r = simulate(setup, preset("default"), 0)
    assert r.measured_xy is not None
    assert_allclose(r.measured_xy, r.xy, atol=1e-9)


def test_odometry_drift_moves_the_estimate_away() -> None:
    setup = replace(
        entity(), duration=10.0, noise=IDEAL, sensors=SensorSuite(odometry=Odometry(0.02))
    )
    r = simulate(setup, preset("default"), 0)
    assert r.measured_xy is not None
    gap = np.linalg.norm(r.measured_xy - r.xy, axis=2)
    assert gap[-1].max() > 1e-3
    assert gap[0].max() == 0.0


@pytest.mark.slow
def test_entity_with_sonars_only_passes_without_collision() -> None:
    ring = SonarRing(count=12, cone_deg=30.0, max_range=1.5)
    setup = replace(entity(), sensors=SensorSuite("sonar", ring))
    r = simulate(setup, preset("default"), 0)
    s = metrics.summarize(r, setup, "entity", "default", 0)
    assert s["collision_steps"] == {"robot_robot": 0, "robot_obstacle": 0}
    assert s["min_clearance_m"]["robot_obstacle"] >= 0.05
    assert r.sonar_ranges is not None and r.sonar_ranges.shape == (len(r.t), 3, 12)
    assert np.all(r.sonar_ranges <= 1.5) and np.any(r.sonar_ranges < 1.5)
