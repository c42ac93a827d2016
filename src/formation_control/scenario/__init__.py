"""Scenario files: a YAML description of a fleet, its formation, leader, world,
controller, sensors, noise, timing and outputs, validated strictly and built into
what the simulator runs.

>>> from formation_control.scenario import build, load_scenario
>>> setup, params, seed = build(load_scenario("my_fleet.yaml"))  # doctest: +SKIP
>>> jittered = build(load_scenario("my_fleet.yaml"), trial=3)  # doctest: +SKIP

Modules: :mod:`.schema` (the model), :mod:`.registry` (``type:`` names), :mod:`.fields`
(fields generated from the core dataclasses), one module per section (:mod:`.robots`,
:mod:`.formations`, :mod:`.leaders`, :mod:`.obstacles`, :mod:`.controllers`,
:mod:`.sensing`, :mod:`.noise`), :mod:`.loader` (files, line numbers, messages),
:mod:`.checks` and :mod:`.build` (consistency, Setup), :mod:`.jitter` (per-trial
perturbations), :mod:`.library` (built-ins, the trap files included),
:mod:`.hazards` (warnings about the world: narrow gaps, goal slots in obstacles,
paths through obstacles), :mod:`.errors`, :mod:`.yamlread` (the strict YAML reading:
YAML 1.2 core scalars, no aliases, bounded size and depth), :mod:`.limits` (what a run
may allocate, checked at validation).
"""

from __future__ import annotations

from formation_control.scenario.build import build
from formation_control.scenario.errors import Problem, ScenarioError
from formation_control.scenario.library import (
    builtin_names,
    builtin_text,
    describe_builtins,
    load_builtin,
)
from formation_control.scenario.loader import (
    dump_scenario,
    load,
    load_scenario,
    problems,
    review,
    warnings_of,
)
from formation_control.scenario.schema import Scenario, json_schema

__all__ = [
    "Problem",
    "Scenario",
    "ScenarioError",
    "build",
    "builtin_names",
    "builtin_text",
    "describe_builtins",
    "dump_scenario",
    "json_schema",
    "load",
    "load_builtin",
    "load_scenario",
    "problems",
    "review",
    "warnings_of",
]
