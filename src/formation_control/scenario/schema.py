"""The scenario file's model: every top-level key, validated strictly.

A scenario describes one simulation: the fleet (``robots``), the shape it holds
(``formation``), what it follows (``leader``), the world (``obstacles``), the
controller, the sensors, the noise, the timing and the outputs.  Further formations,
each with its own robot count, shape and leader, are listed under ``groups:``: the
top-level ``formation`` and ``leader`` are group 0 and take the first robots (those the
groups leave of ``robots.count``), group k + 1 is ``groups[k]`` and takes the robots after.
An optional ``jitter:`` section perturbs start poses and obstacles per trial
(:mod:`formation_control.scenario.jitter`).  Every component with
a ``type:`` key comes from a registry (:mod:`formation_control.scenario.registry`);
the parameter fields shared with the core are generated from its dataclasses
(:mod:`formation_control.scenario.fields`).  ``Scenario.model_json_schema()`` is what
``formation schema`` prints.
"""

from __future__ import annotations

import dataclasses
import re
from typing import TYPE_CHECKING, Any

from pydantic import Field, field_validator

from formation_control.model import MIN_DT
from formation_control.scenario.base import Spec
from formation_control.scenario.controllers import CONTROLLERS, ControllerBase, controller_spec
from formation_control.scenario.fields import field
from formation_control.scenario.formations import FORMATIONS, FormationBase
from formation_control.scenario.jitter import Jitter
from formation_control.scenario.leaders import LEADERS, LeaderBase
from formation_control.scenario.limits import MAX_COORD, MAX_OBSTACLES, MAX_ROBOTS, MAX_TIME
from formation_control.scenario.noise import NoiseSpec
from formation_control.scenario.obstacles import OBSTACLES, ObstacleBase
from formation_control.scenario.robots import RobotsSpec
from formation_control.scenario.sensing import SENSORS, GroundTruthSensors, SensorsBase
from formation_control.sim.setup import Setup

if TYPE_CHECKING:
    FormationSpec = FormationBase
    LeaderSpec = LeaderBase
    ObstacleSpec = ObstacleBase
    ControllerSpec = ControllerBase
    SensorsSpec = SensorsBase
else:
    FormationSpec = FORMATIONS.union()
    LeaderSpec = LEADERS.union()
    ObstacleSpec = OBSTACLES.union()
    ControllerSpec = CONTROLLERS.union()
    SensorsSpec = SENSORS.union()

_SETUP_DEFAULTS = {f.name: f.default for f in dataclasses.fields(Setup)}


class Metrics(Spec):
    """How the run is scored (see :mod:`formation_control.sim.metrics`)."""

    steady_windows: list[list[float]] = Field(
        default_factory=list,
        description="[start, end] windows over which the steady-state error is averaged [s]",
    )
    recovery_threshold: float = field(
        _SETUP_DEFAULTS["recovery_threshold"],
        "m",
        "error under which the formation counts as restored after the obstacles",
        gt=0,
        le=MAX_COORD,
    )
    passing_radius: float = field(
        _SETUP_DEFAULTS["passing_radius"],
        "m",
        "obstacles a robot came this close to count for the recovery time",
        gt=0,
        le=MAX_COORD,
    )
    arrival_tolerance: float = field(
        _SETUP_DEFAULTS["arrival_tolerance"],
        "m",
        "a robot this close to its slot at the end has arrived (summary.json's arrived, "
        "arrival_s, arrived_share)",
        gt=0,
        le=MAX_COORD,
    )
    table_times: list[float] | None = field(
        None, "s", "times of the Table 1 rows (null: every 10 s to the end)"
    )
    paper_table: dict[str, list[float]] = Field(
        default_factory=dict,
        description="reference values printed beside ours: {E1: [mm at each table time], ...}",
    )

    @field_validator("steady_windows")
    @classmethod
    def _windows(cls, windows: list[list[float]]) -> list[list[float]]:
        for w in windows:
            if len(w) != 2 or not 0 <= w[0] < w[1]:
                raise ValueError(f"expected [start, end] with 0 <= start < end, got {w}")
        return windows

    @field_validator("paper_table")
    @classmethod
    def _columns(cls, table: dict[str, list[float]]) -> dict[str, list[float]]:
        for key in table:
            if not re.fullmatch(r"E[1-9][0-9]*", key):
                raise ValueError(f"expected columns named E1, E2, ..., got {key!r}")
        return table


class Outputs(Spec):
    """Which files ``formation run`` writes besides summary.json."""

    table: bool = Field(default=True, description="table1.csv and table1.md")
    plots: bool = Field(default=True, description="trajectory.png and errors.png")
    arrays: bool = Field(default=True, description="trajectory.npz (every recorded array)")
    parquet: bool | None = Field(
        default=None,
        description="trajectory.parquet (one row per robot per tick; needs the parquet extra, "
        "pyarrow): true writes it, false does not, null (the default) writes it when pyarrow "
        "is installed",
    )


class Group(Spec):
    """A further formation (``groups:`` entry): its robots (the next ``count`` robot
    indices), its shape and its own leader."""

    count: int = Field(ge=1, le=MAX_ROBOTS, description="number of robots in this formation")
    formation: FormationSpec = Field(description="slots in the leader's frame")
    leader: LeaderSpec = Field(
        description="the path this formation follows (type robot: robot is the index "
        "within the group, 0-based)"
    )


class Scenario(Spec):
    """A simulation scenario (one YAML file)."""

    name: str | None = Field(
        default=None, description="name of the run in outputs (default: the file's stem)"
    )
    description: str = Field(default="", description="one line shown by formation scenarios")
    robots: RobotsSpec = Field(description="the fleet")
    formation: FormationSpec = Field(description="slots in the leader's frame")
    leader: LeaderSpec = Field(description="the path the formation follows")
    groups: list[Group] = Field(
        default_factory=list,
        max_length=MAX_ROBOTS,
        description="further formations, each with its own robots, shape and leader: "
        "formation and leader above are group 0 with the first robots, groups[k] is group "
        "k + 1 with the robots after",
    )
    obstacles: list[ObstacleSpec] = Field(
        default_factory=list, max_length=MAX_OBSTACLES, description="static obstacles"
    )
    jitter: Jitter | None = Field(
        default=None,
        description="per-trial perturbation of start poses and obstacles (used by "
        "build(scenario, trial=k); null: none)",
    )
    controller: ControllerSpec = Field(
        default_factory=lambda: controller_spec("default"),
        description="controller preset and overrides",
    )
    sensors: SensorsSpec = Field(
        default_factory=lambda: GroundTruthSensors(type="ground_truth"),
        description="what the controller sees",
    )
    noise: NoiseSpec = Field(default="ideal", description="a named noise model or its fields")
    duration: float | None = field(
        None, "s", "simulated time (null: until the leader stops, plus 10 s)", gt=0, le=MAX_TIME
    )
    dt: float | None = field(
        None, "s", "control period; overrides controller.dt (null: keep it)", ge=MIN_DT, le=1.0
    )
    seed: int = Field(
        default=0, ge=0, description="random seed of the run (formation run --seed wins)"
    )
    metrics: Metrics = Field(default_factory=Metrics, description="how the run is scored")
    outputs: Outputs = Field(default_factory=Outputs, description="which files to write")

    def formation_groups(self) -> list[tuple[int, FormationBase, LeaderBase]]:
        """``[(count, formation, leader), ...]``, one entry per formation, group 0 first:
        its count is what the groups leave of ``robots.count`` (< 1 when they take more:
        a consistency problem reported by the build)."""
        rest = self.robots.n - sum(g.count for g in self.groups)
        first = (rest, self.formation, self.leader)
        return [first, *((g.count, g.formation, g.leader) for g in self.groups)]


def json_schema() -> dict[str, Any]:
    """The JSON Schema of a scenario file (draft 2020-12), for editors and checkers."""
    schema = Scenario.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "formation-control scenario"
    return schema
