"""Tests for formation_control.sim.metrics on tiny hand-made runs with known answers."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from formation_control import geometry
from formation_control.model import RobotParams
from formation_control.sim import clearances, metrics

# Robot footprints in these tests: 0.30 m long (along the heading) x 0.20 m wide.


@pytest.fixture
def two_robots(make_setup, make_result):
    """Two robots over three samples, with a circle of radius 0.1 m at (0, 1).

    t0: both heading +x, centres 0.5 m apart along x -> gap 0.5 - 0.3 = 0.20 m.
    t1: robot 2 turned by 90 deg (0.20 m along x) -> gap 0.5 - 0.15 - 0.10 = 0.25 m.
    t2: centres 0.2 m apart, both heading +x -> overlap 0.1 m along x: -0.10 m.
    """
    xy = np.array(
        [
            [[0.0, 0.0], [0.5, 0.0]],
            [[0.0, 0.0], [0.5, 0.0]],
            [[0.0, 0.0], [0.2, 0.0]],
        ]
    )
    theta = np.array([[0.0, 0.0], [0.0, np.pi / 2], [0.0, 0.0]])
    setup = make_setup(2, obstacles=geometry.circle([0.0, 1.0], 0.1))
    return setup, make_result(xy, theta=theta)


def test_body_clearances_exact(two_robots):
    setup, result = two_robots
    rr, ro = metrics.body_clearances(result, setup)
    assert rr.shape == ro.shape == (3,)
    assert_allclose(rr, [0.20, 0.25, -0.10], atol=1e-12)
    # Robot 1's top edge (y = 0.1) is 0.8 m below the circle's surface at every sample.
    assert_allclose(ro, [0.8, 0.8, 0.8], atol=1e-12)


def test_robot_obstacle_clearance_per_robot(two_robots):
    setup, result = two_robots
    ro = metrics.robot_obstacle_clearance(result, setup)
    assert ro.shape == (3, 2)
    assert_allclose(ro[:, 0], 0.8, atol=1e-12)
    # Robot 2 at (0.5, 0), heading +x: nearest corner (0.35, 0.10).
    assert ro[0, 1] == pytest.approx(math.hypot(0.35, 0.9) - 0.1, abs=1e-12)
    # Turned by 90 deg: nearest corner (0.40, 0.15).
    assert ro[1, 1] == pytest.approx(math.hypot(0.40, 0.85) - 0.1, abs=1e-12)
    # At (0.2, 0): nearest corner (0.05, 0.10).
    assert ro[2, 1] == pytest.approx(math.hypot(0.05, 0.9) - 0.1, abs=1e-12)


def test_clearances_with_several_obstacles_and_radius(make_setup, make_result):
    obstacles = geometry.concat(
        geometry.rectangle([2.0, 0.0], 0.2, 0.2),  # gap to robot 1: 2.0 - 0.1 - 0.15
        geometry.wall([-1.0, -1.0], [1.0, -1.0], 0.1),  # gap: 1.0 - 0.05 - 0.1
    )
    setup = make_setup(1, obstacles=obstacles)
    result = make_result(np.zeros((2, 1, 2)))
    ro = metrics.robot_obstacle_clearance(result, setup)
    assert_allclose(ro[:, 0], 0.85, atol=1e-12)
    rr, ro_min = metrics.body_clearances(result, setup)
    assert np.all(np.isinf(rr))  # one robot: no pair
    assert_allclose(ro_min, 0.85, atol=1e-12)


def test_no_obstacles_gives_inf(make_setup, make_result):
    setup = make_setup(2)
    result = make_result(np.array([[[0.0, 0.0], [1.0, 0.0]]] * 4))
    rr, ro = metrics.body_clearances(result, setup)
    assert_allclose(rr, 0.7, atol=1e-12)
    assert np.all(np.isinf(ro))
    assert metrics.robot_obstacle_clearance(result, setup).shape == (4, 2)


def test_clearances_chunking_matches(make_setup, make_result, monkeypatch):
    rng = np.random.default_rng(1)
    xy = rng.uniform(-1.0, 1.0, size=(37, 4, 2))
    theta = rng.uniform(-np.pi, np.pi, size=(37, 4))
    setup = make_setup(
        4,
        obstacles=geometry.concat(
            geometry.circle([0.0, 0.0], 0.2), geometry.rectangle([1.0, 1.0], 0.3, 0.5, 0.3)
        ),
    )
    result = make_result(xy, theta=theta)
    full = (
        metrics.robot_robot_clearance(result, setup),
        metrics.robot_obstacle_clearance(result, setup),
    )
    monkeypatch.setattr(clearances, "_CHUNK_ROWS", 5)
    small = (
        metrics.robot_robot_clearance(result, setup),
        metrics.robot_obstacle_clearance(result, setup),
    )
    assert_allclose(small[0], full[0], atol=0)
    assert_allclose(small[1], full[1], atol=0)
    # Against a direct per-sample computation.
    k = 11
    fp = geometry.rect_vertices(xy[k], theta[k], 0.30, 0.20)
    mat = geometry.footprint_clearance_matrix(fp, fp)
    i, j = np.triu_indices(4, 1)
    assert_allclose(full[0][k], mat[i, j], atol=1e-12)
    obs = setup.obstacles
    mat_o = geometry.footprint_clearance_matrix(fp, obs.vertices, 0.0, obs.radius)
    assert_allclose(full[1][k], mat_o.min(axis=1), atol=1e-12)


def test_tracking_error_is_result_error(make_result):
    xy = np.array([[[0.0, 0.0]], [[0.3, 0.4]]])
    result = make_result(xy, slot_xy=np.zeros_like(xy))
    assert_allclose(metrics.tracking_error(result), [[0.0], [0.5]])


def test_error_stats_known_values():
    err = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0], [7.0, 8.0]]) / 1000.0
    t = np.array([0.0, 1.0, 2.0, 3.0])
    stats = metrics.error_stats(err, t, ((1.0, 2.0),))
    assert set(stats) == {"1", "2"}
    s1 = stats["1"]
    assert s1["mean"] == pytest.approx(4.0)
    assert s1["rms"] == pytest.approx(math.sqrt((1 + 9 + 25 + 49) / 4))
    assert s1["p95"] == pytest.approx(6.7)  # linear interpolation at 0.95 * 3 = 2.85
    assert s1["max"] == pytest.approx(7.0)
    assert s1["steady_mean"] == pytest.approx(4.0)
    assert stats["2"]["steady_mean"] == pytest.approx(5.0)
    # Two windows; a window without samples.
    two = metrics.error_stats(err, t, ((0.0, 0.0), (3.0, 9.0)))
    assert two["1"]["steady_mean"] == pytest.approx(4.0)  # samples 1 and 7 mm
    none = metrics.error_stats(err, t, ((10.0, 20.0),))
    assert none["1"]["steady_mean"] is None
    assert metrics.error_stats(err, t, ())["2"]["steady_mean"] is None


def test_error_stats_shape_check():
    with pytest.raises(ValueError):
        metrics.error_stats(np.zeros((3, 2)), np.zeros(4), ())


def _series(n=11, robots=1):
    t = np.arange(n, dtype=float)
    err = np.zeros((n, robots))
    return t, err


def test_recovery_time_synthetic():
    t, err = _series()
    err[:7, 0] = 0.08  # above the 0.05 threshold until t = 6
    assert metrics.recovery_time(err, t, 5.0, 0.05) == pytest.approx(2.0)
    # Already below the threshold when the last robot leaves the obstacle.
    err[:, 0] = 0.0
    assert metrics.recovery_time(err, t, 5.0, 0.05) == pytest.approx(0.0)
    # A spike after recovering first: only the final entry into the band counts.
    err[8, 0] = 0.06
    assert metrics.recovery_time(err, t, 5.0, 0.05) == pytest.approx(4.0)
    # Error exactly at the threshold is not below it.
    err[8, 0] = 0.05
    assert metrics.recovery_time(err, t, 5.0, 0.05) == pytest.approx(4.0)


def test_recovery_time_none_cases():
    t, err = _series()
    assert metrics.recovery_time(err, t, None, 0.05) is None  # never passed
    err[-1, 0] = 0.1  # not recovered at the end
    assert metrics.recovery_time(err, t, 4.0, 0.05) is None
    err[-1, 0] = np.nan
    assert metrics.recovery_time(err, t, 4.0, 0.05) is None


def test_recovery_time_waits_for_every_robot():
    t, err = _series(robots=2)
    err[:6, 0] = 0.1
    err[:9, 1] = 0.1  # robot 2 slower: all below from t = 9
    assert metrics.recovery_time(err, t, 4.0, 0.05) == pytest.approx(5.0)


def test_passing_time_is_when_the_rear_clears_the_far_side(make_setup, make_result):
    from formation_control.formation.leader import PolylineLeader
    from formation_control.geometry import rectangle

    # one 0.30 x 0.20 robot driving along y = 0.30 past a 0.2 m square at x = 1 (far side
    # x = 1.1); its rear (x - 0.15) clears the far side when x > 1.25
    setup = make_setup(1, obstacles=rectangle([1.0, 0.0], 0.2, 0.2))
    setup = replace(setup, leaders=[PolylineLeader([[0, 0], [5, 0]], 1.0)])
    x = np.linspace(0.0, 2.0, 21)  # dt = 0.1, x = 0.1 * k
    xy = np.stack([x, np.full_like(x, 0.30)], axis=1)[:, None, :]
    result = make_result(xy)
    # last not-passed sample: x = 1.2 (t = 1.2); passed from t = 1.3
    assert metrics.passing_time(result, setup) == pytest.approx(1.3)
    far = make_result(xy + np.array([0.0, 5.0]))  # never within the passing radius
    assert metrics.passing_time(far, setup) is None


def test_limit_violations_counts(make_setup, make_result):
    robot = RobotParams(length=0.3, width=0.2, speed_max=0.5, accel_max=1.5, wheel_speed_max=0.6)
    setup = make_setup(1, robot=robot)
    dt = 0.1  # 0.15 m/s per tick
    left = np.array([[0.15], [0.30], [0.45], [0.61], [0.61]])
    right = np.array([[0.15], [0.30], [0.45], [0.45], [0.45]])
    result = make_result(np.zeros((5, 1, 2)), left=left, right=right, dt=dt)
    got = metrics.limit_violations(result, setup, dt)
    assert got == {
        "wheel_speed": 1,  # 0.61 at sample 3 (the repeated last sample is not checked)
        "body_speed": 1,  # (0.61 + 0.45) / 2 = 0.53
        "wheel_accel": 1,  # 0.45 -> 0.61
        "non_finite": 0,
        "total": 3,
    }


def test_limit_violations_edge_cases(make_setup, make_result):
    robot = RobotParams(length=0.3, width=0.2, speed_max=0.5, accel_max=1.5, wheel_speed_max=0.6)
    setup = make_setup(2, robot=robot)
    dt = 0.1
    # Exactly at the limits: no violation.  Robot 2: a jump from rest and a reversal.
    left = np.array([[0.15, 0.2], [0.30, -0.7], [0.45, -0.7], [0.5, np.nan], [0.5, np.nan]])
    right = np.array([[0.15, 0.0], [0.30, -0.7], [0.45, -0.7], [0.5, 0.0], [0.5, 0.0]])
    result = make_result(np.zeros((5, 2, 2)), left=left, right=right, dt=dt)
    got = metrics.limit_violations(result, setup, dt)
    assert got["wheel_speed"] == 4  # robot 2: |-0.7| on both wheels at samples 1 and 2
    assert got["body_speed"] == 2  # robot 2: -0.7 at samples 1 and 2
    # robot 2: 0.2 from rest, 0.2 -> -0.7, 0 -> -0.7, -0.7 -> 0.0 (NaN changes are not counted)
    assert got["wheel_accel"] == 4
    assert got["non_finite"] == 1
    assert got["total"] == 4 + 2 + 4 + 1


def test_table1_picks_nearest_rows():
    t = np.arange(0.0, 10.01, 0.5)
    err = (np.arange(t.size)[:, None] * 1.0 + np.array([[0.0, 0.1]])) / 1000.0  # mm = index
    paper = {"E1": [11.0, 22.0, 33.0]}
    rows = metrics.table1(err, t, (1.0, 2.2, 2.4, 50.0), paper)
    assert [r["time_s"] for r in rows] == [1.0, 2.0, 2.5]  # 50 s lies outside the run
    assert rows[0] == {"time_s": 1.0, "E1": 2.0, "E1_paper": 11.0, "E2": 2.1}
    assert rows[1]["E1"] == 4.0 and rows[1]["E1_paper"] == 22.0
    assert rows[2]["E2"] == 5.1 and rows[2]["E1_paper"] == 33.0
    assert list(rows[0]) == ["time_s", "E1", "E1_paper", "E2"]
    # A paper list shorter than the table times gives None, not an error.
    short = metrics.table1(err, t, (1.0, 2.0), {"E2": [7.0]})
    assert short[1]["E2_paper"] is None and "E1_paper" not in short[1]
    assert metrics.table1(err, t, (), paper) == []


def test_summarize_keys_and_json(two_robots):
    setup, result = two_robots
    summary = metrics.summarize(result, setup, "tiny", "default", 3)
    for key in (
        "experiment", "controller", "noise", "seed", "collision_steps", "min_clearance_m",
        "tracking_error_mm", "recovery_s", "recovery_threshold_mm", "deadlock_events",
        "feedback_activations", "governor_steps", "limit_violations", "limit_violation_detail",
        "duration_s", "steps",
    ):  # fmt: skip
        assert key in summary
    assert summary["collision_steps"] == {"robot_robot": 1, "robot_obstacle": 0}
    assert summary["min_clearance_m"] == {"robot_robot": -0.1, "robot_obstacle": 0.8}
    assert summary["tracking_error_mm"]["1"]["max"] == 0.0
    assert summary["recovery_s"] is None  # no robot within the 0.30 m passing radius
    assert summary["recovery_threshold_mm"] == 50.0
    assert summary["steps"] == 2 and summary["duration_s"] == pytest.approx(0.2)
    assert summary["noise"] == "ideal" and summary["seed"] == 3
    assert isinstance(summary["limit_violations"], int)
    json.dumps(summary, allow_nan=False)


def test_summarize_without_obstacles(make_setup, make_result):
    setup = make_setup(1)
    summary = metrics.summarize(make_result(np.zeros((3, 1, 2))), setup, "x", "paper", 0)
    assert summary["min_clearance_m"] == {"robot_robot": None, "robot_obstacle": None}
    assert summary["collision_steps"] == {"robot_robot": 0, "robot_obstacle": 0}
    json.dumps(summary, allow_nan=False)


def test_near_pairs_give_every_pair_minimum(make_setup, make_result) -> None:
    # 40 robots (780 pairs) on a 0.6 m lattice, jittering, while robot 0 drives into
    # robot 1: the k-d tree's candidate pairs hold the same per-sample minimum as all
    # pairs, bit for bit, NaN (a lost robot) included
    rng = np.random.default_rng(5)
    n, n_t = 40, 61
    gx, gy = np.meshgrid(np.arange(8) * 0.6, np.arange(5) * 0.6)
    base = np.stack([gx.ravel(), gy.ravel()], axis=1)
    xy = base[None] + rng.normal(0.0, 0.01, (n_t, n, 2))
    xy[:, 0, 0] += np.linspace(0.0, 0.5, n_t)  # 0.6 m -> 0.1 m from robot 1's centre
    theta = rng.uniform(-0.1, 0.1, (n_t, n))
    xy[7, 3] = np.nan  # one robot lost at sample 7
    setup, result = make_setup(n), make_result(xy, theta=theta)
    near = metrics.min_robot_clearance(result, setup, all_pairs=False)
    every = metrics.min_robot_clearance(result, setup, all_pairs=True)
    assert np.isnan(near[7]) and np.isnan(every[7])
    assert np.array_equal(near, every, equal_nan=True)
    assert near[-1] < 0.0 < near[0]  # clear at the start, in contact at the end
