"""Noise models of the simulated platform.

``ideal``: no noise, no latency.

``platform``: our stated assumption for the paper's robots (the paper publishes
none). Position measurement noise sigma 10 mm per axis, heading 0.5 deg,
wheel-speed execution noise 2 % (multiplicative, per wheel per tick), and one
control tick (50 ms) of latency between a command's computation and its
execution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from formation_control.model import check_bounds, param


@dataclass(frozen=True)
class NoiseModel:
    """Sensing and actuation imperfections of the simulated robots."""

    name: str = "ideal"
    position_sigma: float = param(0.0, "m", "std of measured x and y", ge=0)
    heading_sigma: float = param(0.0, "rad", "std of the measured heading", ge=0)
    wheel_sigma: float = param(0.0, "1", "relative std of each executed wheel speed", ge=0)
    latency_ticks: int = param(
        0, "ticks", "control ticks between computing and executing", ge=0, le=1000
    )

    def __post_init__(self) -> None:
        check_bounds(self)


IDEAL = NoiseModel("ideal")
PLATFORM = NoiseModel(
    "platform",
    position_sigma=0.010,
    heading_sigma=math.radians(0.5),
    wheel_sigma=0.02,
    latency_ticks=1,
)
NOISE_MODELS = {"ideal": IDEAL, "platform": PLATFORM}


def noise_model(name: str) -> NoiseModel:
    try:
        return NOISE_MODELS[name]
    except KeyError:
        known = ", ".join(sorted(NOISE_MODELS))
        raise ValueError(f"unknown noise model {name!r}; expected one of: {known}") from None
