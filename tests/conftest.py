"""Shared test set-up: a headless matplotlib backend and tiny hand-made runs."""

from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")

from collections.abc import Callable  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

from formation_control.geometry import Shapes, empty_shapes  # noqa: E402
from formation_control.model import RobotParams  # noqa: E402
from formation_control.model.state import FleetState  # noqa: E402
from formation_control.sim.noise import IDEAL  # noqa: E402
from formation_control.sim.setup import Setup  # noqa: E402
from formation_control.sim.simulator import SimResult  # noqa: E402

# Property tests draw the same examples on every run (a seed per test), so a run of the
# suite passes or fails for the code alone; HYPOTHESIS_PROFILE=explore draws fresh ones.
settings.register_profile("derandomized", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "derandomized"))

SERIAL_MODULES = {
    # controller and robot processes that keep 20 Hz on the wall clock
    "test_runtime_zenoh", "test_runtime_restart", "test_runtime_ros2_bridge",
    # local dask clusters on the dashboard's fixed port (two at once race for it, and
    # dask's fallback then leaves a socket open)
    "test_sweep", "test_sweep_engine", "test_bench", "test_docs_long",
}  # fmt: skip
"""Test modules marked ``serial``: ``make test`` runs them on their own after the
parallel run of the rest."""


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if item.path.stem in SERIAL_MODULES:
            item.add_marker(pytest.mark.serial)


def tiny_setup(
    n: int,
    obstacles: Shapes | None = None,
    robot: RobotParams | None = None,
    **kw: Any,
) -> Setup:
    """A hand-made Setup of n robots (no leader; the slots come from the SimResult)."""
    offsets = np.stack([np.arange(n, dtype=float) * 0.5, np.zeros(n)], axis=1)
    return Setup(
        name=kw.pop("name", "tiny"),
        description=kw.pop("description", "hand-made test set-up"),
        robot=robot or RobotParams(length=0.30, width=0.20),
        offsets=offsets,
        group=np.zeros(n, dtype=np.intp),
        leaders=[],
        obstacles=empty_shapes() if obstacles is None else obstacles,
        initial=FleetState.at_rest(offsets, np.zeros(n)),
        duration=kw.pop("duration", 1.0),
        noise=IDEAL,
        **kw,
    )


def tiny_result(
    xy: Any,
    theta: Any | None = None,
    slot_xy: Any | None = None,
    left: Any | None = None,
    right: Any | None = None,
    dt: float = 0.1,
) -> SimResult:
    """A hand-made SimResult from positions (T+1, N, 2); everything else defaults to 0."""
    xy = np.asarray(xy, dtype=float)
    nt, n = xy.shape[:2]
    z = np.zeros((nt, n))
    z2 = np.zeros((nt, n, 2))
    b = np.zeros((nt, n), dtype=bool)
    return SimResult(
        t=np.arange(nt) * dt,
        xy=xy,
        theta=z.copy() if theta is None else np.asarray(theta, dtype=float),
        v=z.copy(),
        omega=z.copy(),
        left=z.copy() if left is None else np.asarray(left, dtype=float),
        right=z.copy() if right is None else np.asarray(right, dtype=float),
        slot_xy=xy.copy() if slot_xy is None else np.asarray(slot_xy, dtype=float),
        f_attraction=z2.copy(),
        f_neighbour=z2.copy(),
        f_obstacle=z2.copy(),
        f_disturbance=z2.copy(),
        f_feedback=z2.copy(),
        f_total=z2.copy(),
        deadlocked=b.copy(),
        new_deadlocks=b.copy(),
        feedback_active=b.copy(),
        governed=b.copy(),
    )


@pytest.fixture
def make_setup() -> Callable[..., Setup]:
    return tiny_setup


@pytest.fixture
def make_result() -> Callable[..., SimResult]:
    return tiny_result
