"""Robot leaders: the formation rides on the leading robot's filtered path heading,
held at rest, so a standing leader's heading noise no longer moves the far slots and
the recovery time no longer grows with the length of the run."""

from __future__ import annotations

import numpy as np
import pytest

from formation_control.model.state import FleetState
from formation_control.scenario import load
from formation_control.sim.metrics import summarize
from formation_control.sim.simulator import simulate

WEDGE = """\
name: robot_wedge
description: a wedge of 5 led by its tip robot past a post, platform noise
robots: {count: 5, initial: {type: on_slots}}
formation: {type: wedge, spacing: 0.6}
leader: {type: robot, robot: 0, waypoints: [[0.0, 0.0], [5.0, 0.0]], speed: 0.12, accel: 0.10}
obstacles: [{type: circle, center: [2.5, 1.15], radius: 0.15}]
noise: platform
seed: 0
"""


def test_standing_leader_with_a_shaking_heading_leaves_the_slots() -> None:
    _, setup, _, _ = load(WEDGE)
    track = setup.new_track()
    assert track is not None
    rng = np.random.default_rng(1)
    first = None
    raw = []
    for k in range(400):  # 20 s at rest, the measured heading shaking by +-6 degrees
        theta = setup.initial.theta + rng.uniform(-0.1, 0.1, setup.n)
        state = FleetState(setup.initial.xy, theta, np.zeros(setup.n), np.zeros(setup.n))
        slots = setup.slots(0.05 * k, state, track).xy[1:]  # robot 0 tracks the path
        first = slots if first is None else first
        np.testing.assert_array_equal(slots, first)
        raw.append(setup.slots(0.05 * k, state).xy)  # no track: the raw heading
    # without the filter the far slots (0.85 m from the leader) swing by up to 10 cm
    swing = np.ptp(np.array(raw)[:, 3:, :], axis=0).max()
    assert swing > 0.05


@pytest.mark.slow
def test_recovery_does_not_depend_on_the_run_length() -> None:
    out = {}
    for duration in (None, 600.0):
        extra = {} if duration is None else {"duration": duration}
        _, setup, params, seed = load(WEDGE, **extra)
        result = simulate(setup, params, seed)
        out[duration] = summarize(result, setup, "robot_wedge", "default", seed)["recovery_s"]
    # before the filter: 0.0 s at the normal length (53 s) and 464.4 s over 600 s
    assert out[None] is not None and out[600.0] is not None
    assert out[None] < 5.0
    assert out[600.0] == pytest.approx(out[None], abs=1.0)
