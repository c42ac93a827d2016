"""The figures: the close-up's scale, titles, and a palette colour-blind readers can separate."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from matplotlib.colors import to_rgba

from formation_control.viz import drawing, plots


def _run(make_setup, make_result, stuck: float | None):
    """3 robots over 20 s at 0.1 s, steady window 5-20 s: robots 1-2 settle at 10 and 20 mm
    after 2 s; robot 3 too, or (``stuck`` m) stays that far from its slot to the end."""
    n_t = 201
    t = np.arange(n_t) * 0.1
    slot = np.zeros((n_t, 3, 2))
    slot[:, :, 0] = 0.05 * t[:, None]
    slot[:, :, 1] = [0.0, 1.0, 2.0]
    err = np.where(t[:, None] < 2.0, 0.2, [0.010, 0.020, 0.020])
    if stuck is not None:
        err[:, 2] = stuck
    xy = slot.copy()
    xy[:, :, 1] += err
    setup = make_setup(3, steady_windows=((5.0, 20.0),), duration=20.0)
    return setup, make_result(xy, slot_xy=slot)


def test_the_close_up_keeps_its_scale_when_a_robot_never_recovers(make_setup, make_result):
    setup, good = _run(make_setup, make_result, None)
    fig = plots.errors_figure(setup, good)
    close_up = fig.axes[1]
    # 2.5 x the 50 mm threshold (3 x the settled robots' 20 mm p95 is 60 mm)
    assert close_up.get_ylim() == pytest.approx((0.0, 125.0))
    assert not [t for t in close_up.texts if t.get_text().startswith("above this scale")]
    _, bad = _run(make_setup, make_result, 2.0)  # robot 3 stays 2 m off
    fig = plots.errors_figure(setup, bad)
    assert fig.axes[1].get_ylim() == pytest.approx((0.0, 125.0))
    assert fig.axes[0].get_ylim()[1] >= 2000.0  # the full range still shows it
    notes = [t.get_text() for t in fig.axes[1].texts]
    assert "above this scale at the end: robot 3" in notes
    # under a 22 mm threshold robots 1 and 2 still settle (p95 10 and 20 mm): 3 x 20 mm
    # beats 2.5 x 22 mm
    tight = replace(setup, recovery_threshold=0.022)
    assert plots.close_up_top(bad.error * 1000.0, bad.t, tight) == pytest.approx(60.0)
    # the paper's values widen it
    assert plots.close_up_top(bad.error * 1000.0, bad.t, setup, 200.0) == pytest.approx(250.0)


def test_titles_with_and_without_a_description(make_setup, make_result):
    setup, result = _run(make_setup, make_result, None)
    assert drawing.run_title(setup, "noise ideal") == "tiny: hand-made test set-up (noise ideal)"
    bare = replace(setup, description="")
    assert drawing.run_title(bare, "noise ideal") == "tiny (noise ideal)"
    assert drawing.run_title(replace(setup, description="  "), "x") == "tiny (x)"
    fig = plots.trajectory_figure(bare, result)
    assert fig.get_suptitle().startswith("tiny (noise ideal; faded snapshots every ")


def test_robot_colours_are_okabe_ito_then_cividis(make_setup, make_result):
    setup, result = _run(make_setup, make_result, None)
    fig = plots.errors_figure(setup, result)
    lines = {ln.get_label(): ln.get_color() for ln in fig.axes[0].get_lines()}
    assert [to_rgba(lines[f"robot {i}"]) for i in (1, 2, 3)] == [
        to_rgba("#E69F00"),
        to_rgba("#56B4E9"),
        to_rgba("#009E73"),
    ]
    seven = drawing.robot_colours(7)
    assert len(set(seven)) == 7 and to_rgba("black") not in seven
    many = np.array(drawing.robot_colours(40))[:, :3]
    # cividis: lightness (here the channel mean) rises steadily from robot to robot
    assert np.all(np.diff(many.mean(axis=1)) > 0)


def test_a_large_fleet_gets_one_legend_entry(make_setup, make_result):
    n = 20
    xy = np.zeros((11, n, 2))
    xy[:, :, 0] = np.linspace(0.0, 1.0, 11)[:, None]
    xy[:, :, 1] = np.arange(n)[None, :]
    setup, result = make_setup(n), make_result(xy)
    for fig in (plots.errors_figure(setup, result), plots.trajectory_figure(setup, result)):
        names = [t.get_text() for t in fig.legends[0].get_texts()]
        assert names.count("robots 1-20 (colour by number, dark to light)") == 1
        assert not [x for x in names if x.startswith("robot ")]


def test_a_large_fleet_s_close_ups_follow_the_robot_closest_to_an_obstacle(
    make_setup, make_result
) -> None:
    from formation_control import geometry

    # 60 robots in a 6 x 10 grid, 1 m apart, drifting +x by 0.5 m; a disc beside
    # robot 17 (row 1, column 7) at the end of the run (gap 0.3 m): the close-ups follow it
    n, n_t = 60, 11
    grid = np.stack(np.meshgrid(np.arange(10.0), np.arange(6.0)), axis=-1).reshape(-1, 2)
    xy = grid[None] + np.linspace(0.0, 0.5, n_t)[:, None, None] * np.array([1.0, 0.0])
    setup = make_setup(n, obstacles=geometry.circle((7.65, 1.45), 0.05))
    setup = replace(setup, group=np.arange(n, dtype=np.intp) // 4)
    ks, labels, focus = plots.panel_times(setup, make_result(xy))
    assert ks[1] == n_t - 1 and focus == 17
    fig = plots.trajectory_figure(setup, make_result(xy))
    for ax, k in zip(fig.axes[1:4], ks, strict=True):
        x0, x1 = ax.get_xlim()
        y0, y1 = ax.get_ylim()
        assert x1 - x0 < plots.CLOSE_UP_SIDE + 1.0 and y1 - y0 < plots.CLOSE_UP_SIDE + 1.0
        assert x0 < xy[k, 17, 0] < x1 and y0 < xy[k, 17, 1] < y1
