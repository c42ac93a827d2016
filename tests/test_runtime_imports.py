"""A robot process stays light: parsing its command line, loading its scenario and
building its node import neither the controller's compiled step nor the sweep's, the
benchmarks' or the plots' stacks (each of which costs a restarted robot start-up time)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytest.importorskip("zenoh")

HEAVY = [
    "formation_control.control.fleet",
    "formation_control.runtime.controller",
    "formation_control.sweep",
    "formation_control.bench",
    "scipy.spatial",
    "scipy.optimize",
    "dask",
    "pyarrow",
    "matplotlib",
]

PROBE = """
import json, sys
from formation_control.cli.main import build_parser
args = build_parser("robot").parse_args(["robot", sys.argv[1], "--id", "1"])
from formation_control.cli import runtime_cmd
from formation_control.runtime.clock import ManualClock
from formation_control.runtime.process import serve_robot  # noqa: F401
from formation_control.runtime.robot import RobotNode
from formation_control.runtime.transport import LocalBus
_, setup, params, seed = runtime_cmd._load(args)
clock = ManualClock(0.0)
node = RobotNode(setup, 1, params.dt, seed, LocalBus(clock), clock, 0.0)
node.warm_up()
node.tick(0)
print(json.dumps({m: m in sys.modules for m in json.loads(sys.argv[2])}))
"""


def test_a_robot_process_imports_nothing_of_the_controller_or_the_sweep(tmp_path):
    from formation_control.scenario import dump_scenario, load_builtin

    scenario, *_ = load_builtin("entity")
    path = tmp_path / "entity.yaml"
    path.write_text(dump_scenario(scenario))
    out = subprocess.run(
        [sys.executable, "-c", PROBE, str(path), json.dumps(HEAVY)],
        capture_output=True,
        text=True,
        check=True,
        timeout=300,
    )
    loaded = json.loads(out.stdout.strip().splitlines()[-1])
    assert loaded == dict.fromkeys(HEAVY, False)


def test_the_full_parser_still_has_every_verb():
    from formation_control.cli.main import VERB_MODULES, build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(sub.choices) == set(VERB_MODULES)
    only = build_parser("robot")
    sub = next(a for a in only._actions if a.dest == "command")
    assert set(sub.choices) == {"control", "robot", "launch"}
