"""The documentation's long command lines run, scaled down: the same verb and options as
the page shows, with fewer trials, seeds, robots and design values, and a launched run
faster than real time, so that what a reader types works and not only parses.

``control`` and ``robot`` alone wait for each other (a page starts them in separate
terminals); the runtime tests start them together with the same options
(test_runtime_zenoh, test_runtime_ros2_bridge). A command over ROS 2 runs only where
rclpy is installed (``make test-ros2``)."""

from __future__ import annotations

import importlib.util
import re

import pytest

from formation_control.cli.main import main
from test_docs import LONG, _commands

SCALED = {"bench", "sweep", "launch"}
"""The long verbs run here; the rest of LONG (control, robot) by the runtime tests."""


def scaled(argv: list[str]) -> list[str]:
    """``argv`` with its sizes cut: ``--trials`` 1, ``--seeds`` 1, ``--n`` 60 with 3
    steps, each ``--param`` to its first value, ``--scheduler`` to one local worker, and
    ``launch`` at 20x real time; every other word as the page has it."""
    out: list[str] = []
    words = iter(argv)
    for word in words:
        if word in {"--trials", "--seeds"}:
            next(words)
            out += [word, "1"]
        elif word == "--n":
            next(words)
            out += ["--n", "60", "--steps", "3"]
        elif word == "--param":
            key, values = next(words).split("=", 1)
            out += [word, f"{key}={re.split(r'[,:]', values)[0]}"]
        elif word == "--scheduler":
            next(words)
            out += ["--workers", "1"]
        else:
            out.append(word)
    if argv[0] == "launch":
        out += ["--rate", "20"]
    return out


WRITES = {
    "bench traps": "results.csv",
    "bench scale": "scale.csv",
    "sweep": "summary.md",
    "launch": "summary.json",
}
"""A file each verb writes into its ``--out``."""

LONG_COMMANDS = [(page, argv) for page, argv in _commands() if argv[0] in SCALED]


def test_scaling_keeps_the_verb_and_cuts_the_sizes() -> None:
    argv = "sweep traps --param a.b=0,1,2 --param c.d=0.05:0.30:6 --seeds 3 --out s/".split()
    assert scaled(argv) == "sweep traps --param a.b=0 --param c.d=0.05 --seeds 1 --out s/".split()
    assert scaled("sweep x --scheduler tcp://h:8786 --out s/".split())[2:4] == ["--workers", "1"]
    assert scaled("bench scale --n 1000,10000 --out s/".split())[2:6] == [
        "--n", "60", "--steps", "3"
    ]  # fmt: skip
    assert scaled("launch f.yaml --out o/".split())[-2:] == ["--rate", "20"]
    assert {argv[0] for _, argv in LONG_COMMANDS} == SCALED and SCALED <= LONG


@pytest.mark.parametrize(
    "page,argv", LONG_COMMANDS, ids=[f"{p}:{' '.join(a[:2])}" for p, a in LONG_COMMANDS]
)
def test_long_command_lines_in_the_docs_run_scaled_down(page, argv, tmp_path, monkeypatch):
    if "ros2" in argv and importlib.util.find_spec("rclpy") is None:
        pytest.skip("needs rclpy (make test-ros2)")
    monkeypatch.chdir(tmp_path)
    if any(w.endswith(".yaml") for w in argv):  # the page's own file, as its reader made it
        assert main(["init", "simulation", "my_fleet.yaml"]) == 0
    run = [*scaled(argv), "--quiet"]
    assert main(run) == 0, f"{page}: `formation {' '.join(run)}` failed"
    written = {p.name for p in (tmp_path / argv[argv.index("--out") + 1]).iterdir()}
    name = WRITES.get(" ".join(argv[:2]), WRITES.get(argv[0]))
    assert name in written, f"{page}: `formation {' '.join(run)}` wrote {sorted(written)}"
