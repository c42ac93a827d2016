"""Whether a run arrived (formation_control.sim.arrival) and what summary.json, the one-line
report and ``formation run --check`` say of it."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import formation_control as fc
from formation_control.cli.main import main
from formation_control.scenario import problems
from formation_control.sim import arrival, metrics


def _slots_and_robots(nt: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Slots moving at 0.1 m per sample along x (robot i at y = i), robots on them."""
    k = np.arange(nt, dtype=float)[:, None]
    slot = np.zeros((nt, n, 2))
    slot[:, :, 0] = 0.1 * k
    slot[:, :, 1] = np.arange(n, dtype=float)[None, :]
    return slot, slot.copy()


def test_final_error_arrival_time_and_tolerance(make_setup, make_result) -> None:
    # 2 robots, 11 samples at 0.1 s; robot 2 is 0.20 m off until sample 6, then 0.03 m off.
    slot, xy = _slots_and_robots(11, 2)
    xy[:6, 1, 1] += 0.20
    xy[6:, 1, 1] += 0.03
    setup = make_setup(2)
    res = make_result(xy, slot_xy=slot)
    end = arrival.arrival(res, setup)
    np.testing.assert_allclose(end.final_error, [0.0, 0.03], atol=1e-12)
    assert end.arrived and end.arrival_s == pytest.approx(0.6)
    assert not end.stalled.any()
    # a tolerance under 0.03 m: not arrived, no arrival time
    tight = arrival.arrival(res, replace(setup, arrival_tolerance=0.02))
    assert not tight.arrived and tight.arrival_s is None
    # robot 1 leaves by 0.06 m at sample 8 and comes back at 9: arrival restarts at 0.9 s
    xy[8, 0, 0] += 0.06
    late = arrival.arrival(make_result(xy, slot_xy=slot), setup)
    assert late.arrived and late.arrival_s == pytest.approx(0.9)


def test_a_run_that_never_leaves_its_slots_arrives_at_zero(make_setup, make_result) -> None:
    slot, xy = _slots_and_robots(5, 3)
    end = arrival.arrival(make_result(xy, slot_xy=slot), make_setup(3))
    assert end.arrived and end.arrival_s == 0.0
    np.testing.assert_array_equal(end.final_error, [0.0, 0.0, 0.0])


def test_stalled_needs_ten_seconds_away_and_still(make_setup, make_result) -> None:
    # 12 s at 0.5 s (25 samples). Robot 1 follows its slot; robot 2 sits at its start while
    # its slot drives off; robot 3 stays 0.3 m behind its moving slot (away but moving);
    # robot 4 jiggles 0.09 m round a fixed point (still); robot 5 jiggles 0.11 m (moving).
    nt, dt = 25, 0.5
    k = np.arange(nt, dtype=float)
    slot = np.zeros((nt, 5, 2))
    slot[:, :, 0] = 0.1 * k[:, None]
    slot[:, :, 1] = np.arange(5, dtype=float)[None, :]
    xy = slot.copy()
    xy[:, 1, 0] = 0.0
    xy[:, 2, 0] -= 0.3
    xy[:, 3] = [5.0, 3.0]
    xy[1::2, 3, 0] += 0.09
    xy[:, 4] = [5.0, 4.0]
    xy[1::2, 4, 0] += 0.11
    res = make_result(xy, slot_xy=slot, dt=dt)
    end = arrival.arrival(res, make_setup(5))
    np.testing.assert_array_equal(end.stalled, [False, True, False, True, False])
    assert not end.arrived and end.arrival_s is None
    summary = metrics.summarize(res, make_setup(5), "stall", "default", 0)
    assert summary["stalled_robots"] == [1, 3]
    final = summary["final_error_mm"]
    assert final[0] == 0.0 and final[1] == pytest.approx(2400.0)
    assert final[2] == pytest.approx(300.0) and final[4] == pytest.approx(2600.0)
    assert summary["verdict"] == (
        "did not arrive: robots 1, 3 stalled; robots 2, 4 ended over 50 mm from their slots"
    )
    assert "arrived_share" not in summary  # one formation
    json.dumps(summary, allow_nan=False)


def test_robot_that_came_back_less_than_ten_seconds_ago_is_not_stalled(
    make_setup, make_result
) -> None:
    # 25 samples at 0.5 s (12 s): the robot sits on its slot, is pushed 0.5 m off at
    # t = 3.0 s and stays there: still and away for the last 9 s only.
    nt = 25
    slot = np.zeros((nt, 1, 2))
    xy = slot.copy()
    xy[6:, 0, 0] = 0.5
    res = make_result(xy, slot_xy=slot, dt=0.5)
    assert not arrival.arrival(res, make_setup(1)).stalled[0]
    xy[4:, 0, 0] = 0.5  # away from t = 2.0 s: the whole last 10 s
    assert arrival.arrival(make_result(xy, slot_xy=slot, dt=0.5), make_setup(1)).stalled[0]
    # a run shorter than the window stalls nobody
    short = make_result(xy[:15], slot_xy=slot[:15], dt=0.5)
    assert not arrival.arrival(short, make_setup(1)).stalled[0]


def test_arrived_share_counts_formations(make_setup, make_result) -> None:
    # 3 formations of 2 robots; robot 4 (formation 1) ends 0.08 m off, robot 6 lost (NaN).
    slot, xy = _slots_and_robots(4, 6)
    xy[-1, 3, 0] += 0.08
    setup = replace(make_setup(6), group=np.array([0, 0, 1, 1, 2, 2], dtype=np.intp))
    end = arrival.arrival(make_result(xy, slot_xy=slot), setup)
    np.testing.assert_array_equal(end.formations, [True, False, True])
    assert end.share == pytest.approx(2 / 3)
    xy[-1, 5] = np.nan
    res = make_result(xy, slot_xy=slot)
    end = arrival.arrival(res, setup)
    np.testing.assert_array_equal(end.formations, [True, False, False])
    summary = metrics.summarize(res, setup, "share", "default", 0)
    assert summary["arrived_share"] == pytest.approx(0.3333)
    assert summary["arrived"] is False and summary["final_error_mm"][5] is None
    assert summary["final_error_mm"][3] == pytest.approx(80.0)
    assert summary["verdict"] == (
        "did not arrive: robots 3, 5 ended over 50 mm from their slots; "
        "33.3 % of the formations arrived"
    )
    json.dumps(summary, allow_nan=False)


def test_verdict_lists_few_robots_then_counts() -> None:
    errs = [100.0] * 12
    text = arrival.verdict(False, list(range(10)), errs, 50.0)
    assert text == (
        "did not arrive: robots 0, 1, 2, 3, 4, 5, 6, 7, ... (10 in all) stalled; "
        "robots 10, 11 ended over 50 mm from their slots"
    )
    assert arrival.verdict(True, [], [1.0], 50.0) == "arrived"
    assert arrival.verdict(False, [], [10.0, 70.0], 50.0) == (
        "did not arrive: robot 1 ended over 50 mm from its slot"
    )


# ------------------------------------------------------------------- scenario and CLI

SMALL = """\
name: small
robots: {count: 3}
formation: {type: triangle, side: 0.5}
leader: {type: waypoints, waypoints: [[0, 0], [0.6, 0]], speed: 0.1}
duration: 4.0
noise: platform
seed: 1
"""


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        ("-0.1", "metrics.arrival_tolerance: expected a value > 0 m, got -0.1"),
        ("0", "metrics.arrival_tolerance: expected a value > 0 m, got 0"),
        ("'x'", "metrics.arrival_tolerance: expected a number, got 'x'"),
    ],
)
def test_arrival_tolerance_bad_values_are_one_line(value: str, expected: str) -> None:
    found = problems(SMALL + f"metrics: {{arrival_tolerance: {value}}}\n")
    assert [p.format() for p in found] == [f"line 8: {expected}"]


def _run(path: Path, out: Path, *extra: str) -> int:
    return main(["run", str(path), "--out", str(out), "--quiet", "--check", *extra])


def test_run_check_passes_and_fails_on_arrival(tmp_path, capsys) -> None:
    good = tmp_path / "good.yaml"
    good.write_text(SMALL)
    assert _run(good, tmp_path / "a") == 0
    stdout, stderr = capsys.readouterr()
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert summary["arrived"] is True and summary["arrival_tolerance_mm"] == 50.0
    assert summary["arrival_s"] is not None and 0.0 <= summary["arrival_s"] <= 4.0
    assert f" Arrived at {summary['arrival_s']:.2f} s. " in stdout and stderr == ""
    worst = max(summary["final_error_mm"])
    assert 0.0 < worst < 50.0
    # the same run with a tolerance under its worst final error does not arrive
    tight = tmp_path / "tight.yaml"
    tight.write_text(SMALL + f"metrics: {{arrival_tolerance: {worst / 2000.0}}}\n")
    assert _run(tight, tmp_path / "b") == 1
    stdout, stderr = capsys.readouterr()
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert summary["arrived"] is False and summary["arrival_s"] is None
    assert " Did not arrive: robot" in stdout
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("formation: check failed: did not arrive: ")
    # without --check the same run exits 0
    assert main(["run", str(tight), "--out", str(tmp_path / "c"), "--quiet"]) == 0
    # the Python API's summary holds the same
    api = fc.run(tight).summary
    assert api.arrived is False and api.arrival_s is None and api.stalled_robots == []
    assert api.final_error_mm == summary["final_error_mm"] and api.arrived_share is None


def test_check_failure_names_collisions_and_arrival() -> None:
    from formation_control.cli.reproduce import check_failure

    base = {"collision_steps": {"robot_robot": 0, "robot_obstacle": 0}, "arrived": True}
    assert check_failure(base) is None
    hit = {**base, "collision_steps": {"robot_robot": 2, "robot_obstacle": 1}}
    assert check_failure(hit) == "2 robot-robot and 1 robot-obstacle collision steps"
    lost = {**hit, "arrived": False, "verdict": "did not arrive: robot 1 stalled"}
    assert check_failure(lost) == (
        "2 robot-robot and 1 robot-obstacle collision steps; did not arrive: robot 1 stalled"
    )
