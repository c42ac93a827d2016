"""A robot killed during a launched run is replaced by the launcher's standby process,
which becomes that robot from its last seen pose and is steered again."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("zenoh")


@pytest.mark.slow
def test_a_killed_robot_is_replaced_by_the_standby_and_rejoins(tmp_path):
    from formation_control.cli.main import main
    from formation_control.runtime.launch import Faults, launch
    from formation_control.scenario import load

    path = tmp_path / "sim.yaml"
    assert main(["init", "simulation", str(path)]) == 0
    path.write_text(path.read_text().replace("seed: 0", "seed: 0\nduration: 8.0"))
    _, setup, params, seed = load(path)
    done = launch(path, setup, params.dt, seed, tmp_path / "out",
                  faults=Faults(kill_robot=(1, 2.0), restart_robot=4.0))  # fmt: skip
    asked, ready = done.events["restart_requested"], done.events["restart_robot"]
    assert 4.0 <= asked < ready
    steered = np.load(tmp_path / "out" / "diagnostics.npz")["steered"][:, 1]
    t = np.arange(steered.shape[0]) * params.dt
    assert not steered[(t > 2.5) & (t < 4.0)].any()  # out of the fleet while dead
    back = t[steered & (t > asked)]
    assert back.size and back[0] - asked < 2.0
    replaced = done.robots[1]
    assert replaced["robot"] == 1 and replaced["first_tick"] * params.dt >= asked - 0.1
    assert replaced["commands"]["accepted"] > 0


def test_a_standby_needs_the_launchers_stdin(tmp_path, capsys):
    from formation_control.cli.main import main

    path = tmp_path / "entity.yaml"
    assert main(["init", "entity", str(path)]) == 0
    capsys.readouterr()
    assert main(["robot", str(path), "--standby"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--standby" in err[0]
