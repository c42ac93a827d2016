"""Slots along the leader's driven path: trail formations and ``follow: path``.

Hand-computed positions on an L-shaped path, finite-difference checks of the slot
velocities and accelerations, the start (path extended back along the initial
heading) and stops (a leader at rest leaves the slots at rest), and a property test:
a trail's slots lie on the path the leader drove.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from formation_control.formation import trail
from formation_control.formation.leader import PolylineLeader, slot_targets

L_PATH = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]]


def _slots(leader: PolylineLeader, offsets: np.ndarray, t: float):
    n = offsets.shape[0]
    return slot_targets([leader], np.zeros(n, np.intp), offsets, t, np.ones(n, np.bool_))


def test_trail_offsets_are_k_spacings_back() -> None:
    np.testing.assert_allclose(trail(3, 0.6), [[-0.6, 0.0], [-1.2, 0.0], [-1.8, 0.0]], atol=1e-15)


def test_sharp_l_after_the_corner_by_hand() -> None:
    # 0.2 m/s after a 2 s ramp at 0.1 m/s^2: s(25 s) = 0.2 + 0.2 * 23 = 4.8 m, 0.8 m
    # past the corner at (4, 0). Slot 1 (0.6 m back) is 0.2 m up the second leg, slot 2
    # (1.2 m back) 0.4 m before the corner, slot 3 1.0 m before it.
    leader = PolylineLeader(L_PATH, speed=0.2, accel=0.1, turn_radius=0.0)
    s = _slots(leader, trail(3, 0.6), 25.0)
    np.testing.assert_allclose(s.xy, [[4.0, 0.2], [3.6, 0.0], [3.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(s.vel, [[0.0, 0.2], [0.2, 0.0], [0.2, 0.0]], atol=1e-12)
    np.testing.assert_allclose(s.heading, [math.pi / 2, 0.0, 0.0], atol=1e-12)
    # follow: path with an offset across: 0.3 m to the left of the path at s = 4.2 m
    # (heading +y, left is -x): (3.7, 0.2); on the first leg 0.3 m left is +y.
    s = _slots(leader, np.array([[-0.6, 0.3], [-1.2, 0.3]]), 25.0)
    np.testing.assert_allclose(s.xy, [[3.7, 0.2], [3.6, 0.3]], atol=1e-12)


def test_rounded_l_on_the_arc_by_hand() -> None:
    # turn_radius 0.5: the corner becomes a quarter circle centred on (3.5, 0.5) from
    # s = 3.5 m to 3.5 + pi/4 m. At s(25 s) = 4.8 m, the slot 1.3 - pi/8 m back lies half
    # way round the arc: centre + 0.5 (sin 45, -cos 45), heading 45 degrees; it moves
    # at 0.2 m/s along the arc, its acceleration 0.2^2 / 0.5 towards the centre.
    leader = PolylineLeader(L_PATH, speed=0.2, accel=0.1, turn_radius=0.5)
    back = 4.8 - (3.5 + math.pi / 8)
    s = _slots(leader, np.array([[-back, 0.0], [-back, 0.1]]), 25.0)
    r = math.sqrt(0.5) / 2
    np.testing.assert_allclose(s.xy[0], [3.5 + r, 0.5 - r], atol=1e-12)
    np.testing.assert_allclose(s.heading[0], math.pi / 4, atol=1e-12)
    np.testing.assert_allclose(s.vel[0], [0.2 * math.sqrt(0.5)] * 2, atol=1e-12)
    np.testing.assert_allclose(s.acc[0], 0.08 * np.array([-math.sqrt(0.5), math.sqrt(0.5)]))
    # 0.1 m towards the centre: radius 0.4, so it moves at 0.2 * 0.4 / 0.5 = 0.16 m/s
    np.testing.assert_allclose(np.hypot(*s.vel[1]), 0.16, atol=1e-12)
    np.testing.assert_allclose(np.hypot(*(s.xy[1] - [3.5, 0.5])), 0.4, atol=1e-12)


def test_start_extends_the_path_back_and_waits() -> None:
    # before the leader starts (start_time 5 s) and at its start, the slots sit on the
    # line back along its initial heading (+y here), at rest
    leader = PolylineLeader([[1.0, 1.0], [1.0, 5.0]], speed=0.1, start_time=5.0)
    for t in (0.0, 3.0, 5.0):
        s = _slots(leader, trail(2, 0.5), t)
        np.testing.assert_allclose(s.xy, [[1.0, 0.5], [1.0, 0.0]], atol=1e-12)
        np.testing.assert_allclose(s.vel, 0.0, atol=1e-12)
    # early on (s = 0.05 m at 6 s) the slots are still on that line
    s = _slots(leader, trail(2, 0.5), 6.0)
    np.testing.assert_allclose(s.xy, [[1.0, 0.55], [1.0, 0.05]], atol=1e-12)


def test_stopped_leader_leaves_the_slots() -> None:
    leader = PolylineLeader(L_PATH, speed=0.2, accel=0.1, turn_radius=0.5)
    end = leader.duration
    a, b = _slots(leader, trail(4, 0.6), end + 0.01), _slots(leader, trail(4, 0.6), end + 500.0)
    np.testing.assert_array_equal(a.xy, b.xy)
    np.testing.assert_allclose(b.vel, 0.0, atol=1e-15)
    np.testing.assert_allclose(b.acc, 0.0, atol=1e-15)
    # the last slot stands 2.4 m back along the path from the end (4, 4): on the leg
    np.testing.assert_allclose(b.xy[3], [4.0, 1.6], atol=1e-12)


@pytest.mark.parametrize("across", [0.0, 0.25, -0.3])
def test_velocity_and_acceleration_are_the_derivatives(across: float) -> None:
    leader = PolylineLeader(
        [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.5, 3.0]], speed=0.15, accel=0.1, turn_radius=0.6
    )
    offsets = np.array([[-0.6, across], [-1.3, across], [0.4, across]])
    h = 1e-4
    rng = np.random.default_rng(3)
    for t in rng.uniform(0.0, leader.duration + 5.0, 40):
        lo, mid, hi = (_slots(leader, offsets, t + d) for d in (-h, 0.0, h))
        np.testing.assert_allclose((hi.xy - lo.xy) / (2 * h), mid.vel, atol=2e-6)
        fd = (hi.vel - lo.vel) / (2 * h)
        # the acceleration jumps where a slot passes from a segment to the next (and on
        # the ramps' ends): skip the samples that straddle such a jump
        ok = np.all(np.abs(fd - mid.acc) < 1e-3, axis=1) | (
            np.abs(hi.acc - lo.acc).max(axis=1) > 1e-3
        )
        assert ok.all()
        np.testing.assert_allclose((hi.heading - lo.heading) / (2 * h), mid.rate, atol=1e-3)


def _point_to_polyline(p: np.ndarray, line: np.ndarray) -> float:
    a, b = line[:-1], line[1:]
    ab = b - a
    u = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum((ab**2).sum(1), 1e-30), 0, 1)
    return float(np.min(np.hypot(*(a + u[:, None] * ab - p).T)))


@settings(max_examples=25, deadline=None)
@given(
    turns=st.lists(st.floats(-2.5, 2.5), min_size=1, max_size=4),
    legs=st.lists(st.floats(0.8, 3.0), min_size=5, max_size=5),
    radius=st.one_of(st.just(0.0), st.floats(0.05, 0.8)),
    spacing=st.floats(0.2, 1.0),
    frac=st.floats(0.0, 1.2),
)
def test_trail_slots_lie_on_the_driven_path(turns, legs, radius, spacing, frac) -> None:
    pts, h = [np.zeros(2)], 0.3
    for k, turn in enumerate([0.0, *turns]):
        h += turn
        pts.append(pts[-1] + legs[k] * np.array([math.cos(h), math.sin(h)]))
    leader = PolylineLeader(np.array(pts), speed=0.2, accel=0.1, turn_radius=radius)
    t = frac * leader.duration
    # what the leader drove: its positions at fine times up to t, and before the start
    # the line back along its initial heading
    start = leader.sample(0.0)
    back = start.xy[0] - np.outer(
        np.linspace(10.0, 0.0, 50), [math.cos(start.heading[0]), math.sin(start.heading[0])]
    )
    driven = np.vstack([back, leader.sample(np.linspace(0.0, t, 4000)).xy])
    s = _slots(leader, trail(4, spacing), t)
    for p in s.xy:
        assert _point_to_polyline(p, driven) < 2e-3
    # and in order: each slot spacing (along the path) behind the one before
    gaps = np.hypot(*np.diff(np.vstack([leader.sample(t).xy, s.xy]), axis=0).T)
    assert np.all(gaps <= spacing + 1e-9)


# ------------------------------------------------------------------ robot leaders


def _track(depth: float = 0.0, **filt: float):
    from formation_control.formation.track import HeadingFilter, LeaderTrack

    return LeaderTrack((0,), (HeadingFilter(**filt),), (depth,), np.zeros((1, 2)), np.zeros(1))


def test_heading_is_held_at_rest() -> None:
    track = _track()
    rng = np.random.default_rng(0)
    for k in range(200):  # a standing leader whose measured heading shakes by 5 degrees
        theta = rng.normal(0.0, math.radians(5.0), 1)
        speed = rng.uniform(-0.009, 0.009, 1)  # under rest_speed (0.01 m/s)
        track.observe(0.05 * k, np.zeros((1, 2)), theta, speed)
        assert track.heading[0] == 0.0 and track.rate[0] == 0.0


def test_heading_filter_is_in_arc_length_not_time() -> None:
    # a step of 90 degrees in the measured heading: after driving d the filtered heading
    # has closed 1 - exp(-d / distance) of it, whatever the speed
    for speed, dt in ((0.05, 0.05), (0.2, 0.05), (0.2, 0.01)):
        track = _track(distance=0.1)
        steps = int(round(0.1 / (speed * dt)))  # drive 0.1 m
        for k in range(steps + 1):
            track.observe(k * dt, np.zeros((1, 2)), np.array([math.pi / 2]), np.array([speed]))
        closed = track.heading[0] / (math.pi / 2)
        assert closed == pytest.approx(1 - math.exp(-1.0), abs=1e-9)


def test_robot_led_trail_on_an_l_by_hand() -> None:
    # the leader robot drives (0, 0) -> (4, 0) -> (4, 0.8), 1 cm a tick, heading along
    # its path; its trail hangs 0.6 and 1.2 m back along what it drove (positions taken
    # raw, position_time 0: the filter's corner tick is tested on its own below)
    track = _track(depth=1.2, history_step=0.02, position_time=0.0)
    pts = [(0.01 * k, 0.0) for k in range(401)] + [(4.0, 0.01 * k) for k in range(1, 81)]
    for k, p in enumerate(pts):
        theta = 0.0 if p[1] == 0.0 else math.pi / 2
        track.observe(0.1 * k, np.array([p]), np.array([theta]), np.array([0.1]))
    xy, vel, tangent = track.path_slots(
        0, np.array([4.0, 0.8]), np.array([-0.6, -1.2, -1.2]), np.array([0.0, 0.0, 0.3]), 0.1
    )
    # the remembered points are history_step (2 cm) apart: the chord across the sharp
    # corner shortens the path by under a centimetre (a robot drives no sharp corner)
    np.testing.assert_allclose(xy, [[4.0, 0.2], [3.6, 0.0], [3.6, 0.3]], atol=0.01)
    np.testing.assert_allclose(xy[:, 1], [0.2, 0.0, 0.3], atol=1e-9)
    np.testing.assert_allclose(vel, [[0.0, 0.1], [0.1, 0.0], [0.1, 0.0]], atol=1e-9)
    np.testing.assert_allclose(tangent, [[0.0, 1.0], [1.0, 0.0], [1.0, 0.0]], atol=1e-9)


def test_robot_led_trail_at_the_start_extends_back() -> None:
    track = _track(depth=1.8)
    track.observe(0.0, np.zeros((1, 2)), np.zeros(1), np.zeros(1))
    xy, vel, _ = track.path_slots(0, np.zeros(2), np.array([-0.6, -1.8]), np.zeros(2), 0.0)
    np.testing.assert_allclose(xy, [[-0.6, 0.0], [-1.8, 0.0]], atol=1e-12)
    np.testing.assert_allclose(vel, 0.0, atol=1e-12)


def test_backing_up_does_not_turn_the_frame_round() -> None:
    track = _track(distance=0.1)
    for k in range(100):  # reversing at 0.05 m/s with the body at 0.2 rad
        track.observe(0.05 * k, np.zeros((1, 2)), np.array([0.2]), np.array([-0.05]))
    assert track.heading[0] == pytest.approx(0.2 * (1 - math.exp(-99 * 0.05 * 0.05 / 0.1)))


def test_batched_slalom_equals_the_python_loop() -> None:
    # the compiled batch computes trail slots in its own loop: bit for bit the same runs
    from formation_control.api import load
    from formation_control.sim.batch import batchable, simulate_batch
    from formation_control.sim.simulator import simulate_loop

    setups = [load("slalom_4", trial=k, duration=25.0)[1] for k in (0, 1)]
    params = load("slalom_4", duration=25.0)[2]
    assert batchable(setups) == ""
    runs = simulate_batch(setups, params, [0, 1])
    for setup, seed, run in zip(setups, (0, 1), runs, strict=True):
        alone = simulate_loop(setup, params, seed)
        for name, arr in run.arrays().items():
            assert np.array_equal(arr, alone.arrays()[name]), name
    # at 25 s the leader (2.93 m along) is in the first U-turn (1.2 to 3.09 m): robot 0's
    # slot (2.33 m) with it on the arc, robot 3's (0.53 m) still on the first leg x = 0
    assert runs[0].slot_xy[-1, 0, 0] > 0.05
    assert runs[0].slot_xy[-1, 3].tolist() == pytest.approx([0.0, 0.53], abs=0.01)


def test_filtered_position_by_hand() -> None:
    from formation_control.formation.track import filter_position

    # odometry: 0.1 m/s x 0.05 s along the mean heading 0.1 rad, then 1 - exp(-0.1) of
    # the way to the measurement
    out = filter_position(np.zeros(2), np.array([0.02, 0.01]), 0.0, 0.2, 0.1, 0.05, 0.5)
    pred = 0.005 * np.array([math.cos(0.1), math.sin(0.1)])
    expect = pred + (1 - math.exp(-0.1)) * (np.array([0.02, 0.01]) - pred)
    np.testing.assert_allclose(out, expect, rtol=0, atol=1e-15)
    raw = filter_position(np.zeros(2), np.array([0.02, 0.01]), 0.0, 0.2, 0.1, 0.05, 0.0)
    np.testing.assert_array_equal(raw, [0.02, 0.01])


@pytest.mark.parametrize("position_time", [0.0, 0.5])
def test_noisy_leader_positions_do_not_pull_the_trail_forward(position_time: float) -> None:
    # a leader driving straight on at 0.12 m/s, measured with 1 cm of white noise a tick
    # (the platform's): the zigzag of raw positions lengthens the remembered path, so
    # the slots 0.6 and 1.8 m back sit tens of mm ahead of where it drove; the filtered
    # position keeps them within a few mm
    worst, mean = [], []
    for seed in range(10):
        rng = np.random.default_rng(seed)
        track = _track(depth=1.8, position_time=position_time)
        x = 0.0
        for k in range(601):
            x = 0.12 * 0.05 * k
            z = np.array([[x, 0.0]]) + rng.normal(0.0, 0.01, (1, 2))
            track.observe(0.05 * k, z, rng.normal(0.0, 0.02, 1), np.array([0.12]))
        p, _, _ = track.path_slots(0, track.position[0], np.array([-0.6, -1.8]), np.zeros(2), 0.12)
        along = p[:, 0] - (x + np.array([-0.6, -1.8]))
        worst.append(np.abs(along).max())
        mean.append(along[1])
    if position_time > 0:
        assert max(worst) < 0.01 and abs(np.mean(mean)) < 0.003
    else:  # the raw measurement, for contrast: 1.8 m back, about 2 cm ahead on average
        assert np.mean(mean) > 0.012
