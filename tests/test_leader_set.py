"""LeaderSet samples many leaders at once, bit for bit like each leader alone."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from formation_control.formation.leader import LeaderSet, PolylineLeader, slot_targets


def _leaders() -> list[PolylineLeader]:
    return [
        PolylineLeader([[0, 0], [3, 0], [3, 3]], 0.2, turn_radius=0.8),
        PolylineLeader([[1, 1], [1.2, 1]], 0.3, accel=0.1),  # triangular profile
        PolylineLeader([[0, 0], [10, 0]], 0.1, stop_at_end=False, start_time=2.0),
        PolylineLeader([[0, 0], [2, 2], [4, 0], [6, 2]], 0.15, turn_radius=0.3, start_time=1.0),
    ]


@settings(max_examples=60, deadline=None)
@given(t=st.floats(0.0, 80.0), seed=st.integers(0, 2**16))
def test_leader_set_equals_sampling_each_leader(t: float, seed: int) -> None:
    leaders = _leaders()
    group = np.array([0, 0, 1, 2, 3, 3])
    offsets = np.random.default_rng(seed).normal(size=(6, 2))
    a = slot_targets(leaders, group, offsets, t)
    b = slot_targets(LeaderSet(leaders), group, offsets, t)
    for name in ("xy", "vel", "acc", "heading", "rate"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_leader_set_sample_shapes_and_end_of_path() -> None:
    s = LeaderSet(_leaders()).sample(500.0)
    assert s.xy.shape == (4, 2) and s.speed.shape == (4,)
    np.testing.assert_allclose(s.xy[0], [3.0, 3.0], atol=1e-12)  # stopped on its last point
    assert s.speed[0] == 0.0 and s.accel[0] == 0.0
