"""The trap benchmark: the controller registry, ORCA through pyrvo, the runner and its CLI.

The runner is tested against a stub trap module written by this file (so it does not
depend on the trap scenarios), and, when ``formation_control.scenario.trap_families`` exists, on a
reduced real benchmark.
"""

from __future__ import annotations

import csv
import importlib
import importlib.util
import io
import sys
import textwrap

import numpy as np
import pytest

from formation_control import geometry
from formation_control.bench import controllers as registry
from formation_control.bench import trap_runner as runner
from formation_control.cli.main import main
from formation_control.formation.leader import PolylineLeader
from formation_control.model import RobotParams, preset
from formation_control.model.state import FleetState
from formation_control.sim import metrics
from formation_control.sim.noise import IDEAL
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import simulate

HAVE_TRAPS = importlib.util.find_spec("formation_control.scenario.trap_families") is not None
REQUIRED = {
    "family", "scenario", "controller", "trial", "success", "collision", "deadlock",
    "time_s", "min_clearance_m",
}  # fmt: skip

STUB = '''
"""A stand-in for formation_control.scenario.trap_families: two robots follow a short
straight leader."""
from dataclasses import dataclass

import numpy as np

from formation_control.geometry import circle, empty_shapes
from formation_control.model import RobotParams, preset
from formation_control.formation.leader import PolylineLeader
from formation_control.sim import metrics
from formation_control.sim.noise import IDEAL
from formation_control.sim.setup import Setup
from formation_control.model.state import FleetState

FAMILIES = {"line": ("line_a", "line_b"), "pair": ("pair_a",), "broken": ("broken_a",)}


@dataclass(frozen=True)
class TrialOutcome:
    success: bool
    collision: bool
    deadlock: bool
    time_s: float | None
    min_clearance_m: float


def trial_setup(name, trial):
    if name.startswith("broken"):
        raise RuntimeError("this scenario is broken on purpose")
    rng = np.random.default_rng(trial)
    offsets = np.array([[0.0, 0.35], [0.0, -0.35]])
    start = offsets + rng.uniform(-0.08, 0.08, size=(2, 2))
    obstacles = circle([0.9, 1.2], 0.1) if name == "pair_a" else empty_shapes()
    setup = Setup(
        name=name, description="stub", robot=RobotParams(), offsets=offsets,
        group=np.zeros(2, dtype=np.intp),
        leaders=[PolylineLeader([[0.0, 0.0], [0.6, 0.0]], 0.2, accel=0.2)],
        obstacles=obstacles, initial=FleetState.at_rest(start, np.zeros(2)),
        duration=8.0, noise=IDEAL,
    )
    return setup, preset("default")


def evaluate(setup, result):
    rr, ro = metrics.body_clearances(result, setup)
    clear = float(min(rr.min(), ro.min()))
    near = np.all(result.error < 0.05, axis=1)
    bad = np.flatnonzero(~near)
    settled = bad.size == 0 or bad[-1] < len(near) - 1
    t = 0.0 if bad.size == 0 else float(result.t[min(bad[-1] + 1, len(near) - 1)])
    collision = clear <= 0.0
    ok = bool(settled and not collision)
    return TrialOutcome(ok, collision, False, t if ok else None, clear)
'''


@pytest.fixture(scope="session")
def stub_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("trapstub")
    (d / "trap_stub.py").write_text(textwrap.dedent(STUB))
    return d


@pytest.fixture
def stub(stub_dir, monkeypatch):
    """The stub's module name, importable here and in spawned workers."""
    monkeypatch.syspath_prepend(str(stub_dir))
    return "trap_stub"


def _rows(path):
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        return reader.fieldnames, list(reader)


# ------------------------------------------------------------------------- registry


def test_registry_rejects_unknown_names():
    with pytest.raises(ValueError) as err:
        registry.check(["default", "nope"])
    msg = str(err.value)
    assert "'nope'" in msg
    for name in ("paper-no-escape", "paper", "default", "orca"):
        assert name in msg
    with pytest.raises(ValueError, match="known controllers"):
        registry.make("nope", None, preset("default"))  # type: ignore[arg-type]
    assert registry.check(["paper", "paper", "default"]) == ["paper", "default"]


def test_registry_presets_keep_the_scenario_dt():
    scen = preset("default").replace(dt=0.04)
    p, ctrl = registry.make("paper-no-escape", None, scen)  # type: ignore[arg-type]
    assert ctrl is None and p.conflict.tau == 0 and p.conflict.kp == 0 and p.dt == 0.04
    paper = preset("paper")
    assert p.replace(conflict=paper.conflict) == paper.replace(dt=0.04)
    p, _ = registry.make("paper", None, scen)  # type: ignore[arg-type]
    assert p == preset("paper").replace(dt=0.04)
    p, _ = registry.make("default", None, scen)  # type: ignore[arg-type]
    assert p == scen


# ------------------------------------------------------------------------------ ORCA


def _swap_setup(obstacles: geometry.Shapes | None = None) -> Setup:
    """Two robots at rest on each other's slot (2 m apart), a stationary leader."""
    offsets = np.array([[-1.0, 0.0], [1.0, 0.0]])
    start = offsets[::-1] + np.array([[0.0, 0.05], [0.0, 0.0]])
    return Setup(
        name="swap",
        description="two robots swap places",
        robot=RobotParams(),
        offsets=offsets,
        group=np.zeros(2, dtype=np.intp),
        leaders=[PolylineLeader([[0.0, 0.0], [1.0, 0.0]], 0.1, start_time=1e3)],
        obstacles=geometry.empty_shapes() if obstacles is None else obstacles,
        initial=FleetState.at_rest(start, np.zeros(2)),
        duration=16.0,
        noise=IDEAL,
    )


@pytest.mark.parametrize("obstacle", [False, True], ids=["free", "circle"])
def test_orca_swaps_two_robots_within_limits(obstacle):
    pytest.importorskip("pyrvo")
    setup = _swap_setup(geometry.circle([0.0, 0.0], 0.15) if obstacle else None)
    params, ctrl = registry.make("orca", setup, preset("default"))
    assert ctrl is not None
    result = simulate(setup, params, seed=0, controller=ctrl)
    rb, dt = setup.robot, params.dt
    cmds = np.stack([result.left, result.right])
    assert np.all(np.isfinite(cmds))
    assert np.abs(cmds).max() <= rb.wheel_speed_max + 1e-9
    assert np.abs(0.5 * (result.left + result.right)).max() <= rb.speed_max + 1e-9
    assert np.abs(np.diff(cmds, axis=1)).max() <= rb.accel_max * dt + 1e-9
    assert metrics.limit_violations(result, setup, dt) == {
        k: 0 for k in metrics.limit_violations(result, setup, dt)
    }
    assert np.all(result.error[-1] < 0.05), result.error[-1]
    rr, ro = metrics.body_clearances(result, setup)
    assert rr.min() > 0.0
    if obstacle:
        assert ro.min() > 0.0
    assert np.all(result.f_total == 0) and not result.deadlocked.any()


def test_orca_obstacle_outlines_contain_the_shapes():
    from formation_control.bench.orca import obstacle_polygons

    shapes = geometry.concat(
        geometry.circle([1.0, 2.0], 0.25),
        geometry.wall([0.0, 0.0], [2.0, 1.0], 0.1),
        geometry.rectangle([3.0, 0.0], 0.4, 0.2, 0.3),
    )
    polys = obstacle_polygons(shapes, 16)
    assert [len(p) for p in polys][0] == 16 and len(polys[2]) == 4
    for k, poly in enumerate(polys):
        x, y = poly[:, 0], poly[:, 1]
        assert np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0  # counter-clockwise
        # the polygon's vertices lie on or outside the true shape (it contains it)
        c = geometry.clearance(
            poly[:, None, :], np.zeros(len(poly)), shapes.vertices[[k] * len(poly)],
            shapes.radius[[k] * len(poly)],
        )[0]  # fmt: skip
        assert c.min() >= -1e-9


def test_orca_skipped_without_pyrvo(stub, tmp_path, monkeypatch):
    monkeypatch.setattr(registry, "pyrvo_available", lambda: False)
    err = io.StringIO()
    out = runner.run_traps(
        ["pair"], ["default", "orca"], 1, tmp_path, workers=0, progress=False, module=stub,
        stream=err,
    )  # fmt: skip
    line = "orca: pyrvo is not installed (pip install 'formation-control[orca]'); skipped"
    assert line in err.getvalue()
    _, rows = _rows(out / "results.csv")
    assert {r["controller"] for r in rows} == {"default"}
    assert line in (out / "summary.md").read_text()


# ---------------------------------------------------------------------------- runner


def test_runner_writes_results_summary_and_plot(stub, tmp_path):
    ctrls = ["paper-no-escape", "default"]
    err = io.StringIO()
    out = runner.run_traps(
        ["line", "pair"], ctrls, 2, tmp_path / "b", workers=2, progress=True, module=stub,
        stream=err,
    )  # fmt: skip
    header, rows = _rows(out / "results.csv")
    assert REQUIRED <= set(header or ())
    assert len(rows) == (2 + 1) * len(ctrls) * 2  # scenarios x controllers x trials
    keys = {(r["scenario"], r["controller"], r["trial"]) for r in rows}
    assert len(keys) == len(rows)
    assert all(r["error"] == "" for r in rows)
    default = [r for r in rows if r["controller"] == "default"]
    assert all(r["success"] == "1" for r in default), default
    md = (out / "summary.md").read_text()
    assert "| line | default | 4 |" in md and "| pair | paper-no-escape | 2 |" in md
    assert "## Success rate (%) per scenario" in md
    png = (out / "summary.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert "12/12 trials" in err.getvalue()


def test_runner_keeps_going_after_a_broken_trial_and_resumes(stub, tmp_path):
    out = runner.run_traps(
        ["pair", "broken"], ["default"], 1, tmp_path, workers=0, progress=False, module=stub
    )
    _, rows = _rows(out / "results.csv")
    assert len(rows) == 2
    broken = [r for r in rows if r["family"] == "broken"][0]
    assert broken["success"] == "0" and "broken on purpose" in broken["error"]
    assert "1 errors" in (out / "summary.md").read_text()
    # resume: the finished trial is kept (same wall time), trial 1 is added, the error re-run
    first = [r for r in rows if r["family"] == "pair"][0]
    runner.run_traps(
        ["pair", "broken"], ["default"], 2, tmp_path, workers=0, progress=False, module=stub,
        resume=True,
    )  # fmt: skip
    _, again = _rows(out / "results.csv")
    assert len(again) == 4
    # 1 pair trial kept: the summary says so (the errored one is re-run, not kept)
    assert "1 trials were kept from an earlier run (--resume)" in (out / "summary.md").read_text()
    assert "that of the 3 run now" in (out / "summary.md").read_text()
    assert [r for r in again if r["family"] == "pair" and r["trial"] == "0"] == [first]


def test_runner_runs_a_range_of_trials(stub, tmp_path):
    """range(3, 5): a test set of seeds apart from the tuning seeds; trial = seed."""
    out = runner.run_traps(
        ["pair"], ["default"], range(3, 5), tmp_path, workers=0, progress=False, module=stub
    )
    _, rows = _rows(out / "results.csv")
    assert sorted(int(r["trial"]) for r in rows) == [3, 4]
    assert sorted(int(r["seed"]) for r in rows) == [3, 4]
    assert (
        "2 of 2 trials: 2 per scenario and controller (seeds 3-4)"
        in (out / "summary.md").read_text()
    )


@pytest.mark.parametrize("bad", [range(0), range(-1, 2), range(0, 4, 2)])
def test_runner_rejects_bad_trial_ranges(stub, tmp_path, bad):
    with pytest.raises(ValueError, match="trials: expected N >= 1 or a range A:B"):
        runner.run_traps(["pair"], ["default"], bad, tmp_path, progress=False, module=stub)


def test_runner_rejects_unknown_family(stub, tmp_path):
    with pytest.raises(ValueError, match="known families: line, pair, broken"):
        runner.run_traps(["nope"], ["default"], 1, tmp_path, progress=False, module=stub)


# ------------------------------------------------------------------------------- CLI


def _one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("formation: error: ")
    return lines[0]


@pytest.fixture
def stub_as_traps(stub, monkeypatch):
    """The stub installed as formation_control.scenario.trap_families (this process only)."""
    monkeypatch.setitem(
        sys.modules, "formation_control.scenario.trap_families", importlib.import_module(stub)
    )


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--controllers", "default,bogus"], "known controllers: paper-no-escape, paper"),
        (["--families", "nope"], "known families: line, pair, broken"),
        (["--trials", "0"], "expected a positive integer"),
        (["--trials", "5:5"], "expected A:B with 0 <= A < B, got '5:5'"),
        (["--trials", "a:9"], "expected N or A:B with integers, got 'a:9'"),
        (["--workers", "x"], "expected a non-negative integer"),
    ],
)
def test_cli_errors(stub_as_traps, tmp_path, capsys, argv, needle):
    assert main(["bench", "traps", "--out", str(tmp_path), *argv]) == 2
    assert needle in _one_error_line(capsys.readouterr().err)


def test_cli_runs_a_range_of_trials(stub_as_traps, tmp_path, capsys):
    argv = ["bench", "traps", "--families", "pair", "--controllers", "default"]
    argv += ["--trials", "7:9", "--workers", "0", "--quiet"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    _, rows = _rows(tmp_path / "results.csv")
    assert sorted(int(r["trial"]) for r in rows) == [7, 8]
    assert "(seeds 7-8)" in capsys.readouterr().out


def test_cli_needs_a_benchmark(capsys):
    assert main(["bench"]) == 2
    assert "a benchmark is required (traps or scale)" in _one_error_line(capsys.readouterr().err)


def test_cli_runs_the_stub(stub_as_traps, tmp_path, capsys):
    argv = ["bench", "traps", "--families", "pair", "--controllers", "default", "--trials"]
    assert main([*argv, "1", "--workers", "0", "--out", str(tmp_path), "--quiet"]) == 0
    cap = capsys.readouterr()
    assert cap.err == ""
    assert "| pair | 100 |" in cap.out
    assert {p.name for p in tmp_path.iterdir()} >= {"results.csv", "summary.md", "summary.png"}


# ----------------------------------------------------------------- the real trap scenarios


NO_TRAPS = "formation_control.scenario.trap_families is not written yet"


@pytest.mark.skipif(not HAVE_TRAPS, reason=NO_TRAPS)
def test_real_reduced_benchmark(tmp_path):
    """collinear and door, every controller, 2 trials cut to 4 s of simulated time."""
    from formation_control.scenario import trap_families as traps

    fams = ["collinear", "door"]
    ctrls = list(registry.DEFAULT_CONTROLLERS)
    if importlib.util.find_spec("pyrvo") is None:
        ctrls.remove("orca")
    out = runner.run_traps(fams, ctrls, 2, tmp_path, workers=2, progress=False, duration=4.0)
    header, rows = _rows(out / "results.csv")
    assert REQUIRED <= set(header or ())
    n_scen = sum(len(traps.FAMILIES[f]) for f in fams)
    assert len(rows) == n_scen * len(ctrls) * 2
    assert all(r["error"] == "" for r in rows), [r["error"] for r in rows if r["error"]]
    assert {r["controller"] for r in rows} == set(ctrls)
    assert all(r["success"] == "0" for r in rows)  # 4 s is too short to arrive
    md = (out / "summary.md").read_text()
    for f in fams:
        for c in ctrls:
            assert f"| {f} | {c} | {2 * len(traps.FAMILIES[f])} |" in md
    assert (out / "summary.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.skipif(not HAVE_TRAPS, reason=NO_TRAPS)
def test_default_success_floor_on_collinear(tmp_path):
    """The default controller gets through the collinear traps in at least half of the
    reduced trials (measured over the full 90 s: 10 of 10 with 5 trials per scenario,
    arriving at 67.9 s, when the leader stops; the runs are cut at 75 s to save time)."""
    out = runner.run_traps(
        ["collinear"], ["default"], 2, tmp_path, workers=2, progress=False, duration=75.0
    )
    _, rows = _rows(out / "results.csv")
    ok = [int(r["success"]) for r in rows]
    assert len(ok) == 4 and sum(ok) >= 0.5 * len(ok), rows


@pytest.mark.skipif(not HAVE_TRAPS, reason=NO_TRAPS)
def test_default_floor_on_the_hard_traps(tmp_path):
    """The default controller escapes the U, reaches a goal beside an obstacle and swaps
    formations head-on, without a collision (trial 0 of each scenario; the full benchmark
    runs 50 trials per scenario, see docs/benchmarks.md)."""
    out = runner.run_traps(
        ["u_trap", "gnron", "head_on"], ["default"], 1, tmp_path, workers=2, progress=False
    )
    _, rows = _rows(out / "results.csv")
    assert len(rows) == 6
    assert all(r["collision"] == "0" and r["error"] == "" for r in rows), rows
    assert sum(int(r["success"]) for r in rows) >= 5, rows


@pytest.mark.skipif(not HAVE_TRAPS, reason=NO_TRAPS)
def test_default_floor_on_the_antipodal_swaps(tmp_path):
    """8 and 16 single robots swap across a circle (trial 0; the knot back-off and the
    ORCA rows at work) without a collision, both arriving."""
    out = runner.run_traps(["antipodal"], ["default"], 1, tmp_path, workers=2, progress=False)
    _, rows = _rows(out / "results.csv")
    small = [r for r in rows if r["scenario"] in ("antipodal_8", "antipodal_16")]
    assert len(rows) == 3 and len(small) == 2
    assert all(r["collision"] == "0" and r["error"] == "" for r in rows), rows
    assert all(r["success"] == "1" for r in small), small


def test_resume_drops_a_torn_last_row_and_reruns_it(stub, tmp_path, capsys):
    out = runner.run_traps(
        ["pair"], ["default"], 2, tmp_path, workers=0, progress=False, module=stub
    )
    path = out / "results.csv"
    whole = path.read_bytes()
    fields, rows = _rows(path)
    assert len(rows) == 2 and whole.endswith(b"\n")
    # a kill while the last row was written: half of it, no line end
    last = whole[whole.rstrip(b"\n").rfind(b"\n") + 1 :]
    path.write_bytes(whole[: len(whole) - len(last)] + last[: len(last) // 2])
    kept, dropped = runner.read_results(path)
    assert dropped == 1 and kept == rows[:1]
    err = io.StringIO()
    runner.run_traps(
        ["pair"], ["default"], 2, tmp_path, workers=0, progress=False, module=stub, resume=True,
        stream=err,
    )  # fmt: skip
    assert "dropped 1 incomplete row" in err.getvalue()
    _, again = _rows(path)
    assert len(again) == 2 and again[0] == rows[0]
    assert sorted(r["trial"] for r in again) == ["0", "1"]
    assert all(runner._whole(r) for r in again)
    # a resume that has nothing to do leaves the rows as they were
    runner.run_traps(
        ["pair"], ["default"], 2, tmp_path, workers=0, progress=False, module=stub, resume=True
    )
    assert _rows(path)[1] == again


def test_a_row_with_a_bad_value_is_not_a_finished_trial(tmp_path):
    path = tmp_path / "results.csv"
    head = ",".join(runner.COLUMNS)
    good = "pair,pair_a,default,0,0,1,0,0,1.250,0.1000,0.50,"
    path.write_text(
        f"{head}\n{good}\npair,pair_a,default,1,1,1,0\npair,pair_a,default,2,2,yes,0,0,,,1.0,\n"
    )
    rows, dropped = runner.read_results(path)
    assert dropped == 2 and [r["trial"] for r in rows] == ["0"]


def test_resume_replaces_the_file_and_never_truncates_it_in_place(stub, tmp_path, monkeypatch):
    out = runner.run_traps(
        ["pair"], ["default"], 2, tmp_path, workers=0, progress=False, module=stub
    )
    path = out / "results.csv"
    before = path.read_bytes()
    # a kill just before the new file is renamed onto the old one
    from formation_control.outputs import atomic

    def killed(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(atomic.os, "replace", killed)
    with pytest.raises(KeyboardInterrupt):
        runner.run_traps(
            ["pair"], ["default"], 3, tmp_path, workers=0, progress=False, module=stub, resume=True
        )
    assert path.read_bytes() == before  # every finished row is still there
    assert not list(tmp_path.glob(".results.csv.tmp-*"))  # and no temporary file is left
