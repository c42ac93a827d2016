"""formation sweep without a cluster: parameters, designs, key paths, sources, the plan,
the in-process run, resume, atomic task files, the report and the CLI's errors.
(The dask engine is tested in test_sweep_engine.py.)"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pyarrow.parquet as pq
import pytest

from formation_control.cli.main import main
from formation_control.scenario import builtin_text
from formation_control.scenario.overrides import check_changed, key_path, load_changed
from formation_control.scenario.trap_families import FAMILIES
from formation_control.sweep import make_plan, parse_param, points, problems, resolve_all
from formation_control.sweep import results as res
from formation_control.sweep.runner import run_sweep
from formation_control.sweep.stats import bootstrap_mean, wilson
from sweep_tables import differences, load

# ---------------------------------------------------------------------- parameters


def test_param_specs():
    assert parse_param("controller.conflict.kp=0,1,2").values == (0, 1, 2)
    assert parse_param("a.b=0,1.5").values == (0.0, 1.5)  # one type: floats
    assert parse_param("controller.type=paper,default").values == ("paper", "default")
    assert parse_param("a=0.05:0.30:6").values == (0.05, 0.1, 0.15, 0.2, 0.25, 0.3)
    assert parse_param("robots.count=3:7:3").values == (3, 5, 7)  # integers stay integers
    rng = parse_param("a=0.5:2")
    assert rng.continuous and (rng.low, rng.high) == (0.5, 2.0)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("kp", "expected KEY=SPEC"),
        ("kp=", "expected KEY=SPEC"),
        ("a=2:1", "expected A < B"),
        ("a=0:1:1", "a count N >= 2"),
        ("a=0:x", "expected a number, got 'x'"),
        ("a=1,1", "distinct comma-separated values"),
        ("a=1:2:3:4", "expected A:B or A:B:N"),
    ],
)
def test_param_spec_errors(text, needle):
    with pytest.raises(ValueError, match=needle):
        parse_param(text)


def test_grid_order_and_errors():
    a, b = parse_param("a=1,2"), parse_param("b=x,y,z")
    pts = points([a, b], "grid")
    assert pts[:4] == [
        {"a": 1, "b": "x"},
        {"a": 1, "b": "y"},
        {"a": 1, "b": "z"},
        {"a": 2, "b": "x"},
    ]
    assert len(pts) == 6
    with pytest.raises(ValueError, match="a grid needs values or A:B:N"):
        points([parse_param("c=0:1")], "grid")
    with pytest.raises(ValueError, match="given twice"):
        points([a, a], "grid")
    with pytest.raises(ValueError, match="expected --samples N >= 1"):
        points([a], "lhs")


def test_random_and_lhs_designs_are_seeded_and_lhs_is_stratified():
    ps = [parse_param("x=0:1"), parse_param("y=10:20"), parse_param("k=a,b,c,d")]
    one = points(ps, "lhs", samples=8, seed=3)
    assert one == points(ps, "lhs", samples=8, seed=3)
    assert one != points(ps, "lhs", samples=8, seed=4)
    # one point in each eighth of every range; each of the 4 values twice
    assert sorted(int(p["x"] * 8) for p in one) == list(range(8))
    assert sorted(int((p["y"] - 10) / 10 * 8) for p in one) == list(range(8))
    assert sorted(p["k"] for p in one) == sorted("aabbccdd")
    rnd = points(ps, "random", samples=50, seed=1)
    assert rnd == points(ps, "random", samples=50, seed=1)
    xs = np.array([p["x"] for p in rnd])
    assert 0.0 <= xs.min() and xs.max() <= 1.0 and len(set(xs)) == 50
    assert all(10 <= p["y"] <= 20 for p in rnd)
    assert all(p["x"] == float(f"{p['x']:.6g}") for p in rnd)  # rounded: what ran is recorded


# ------------------------------------------------------------------------- key paths


def test_key_paths_set_and_validate_like_the_file():
    text = builtin_text("entity")
    assert key_path("obstacles.0.center") == ("obstacles", 0, "center")
    sc = load_changed(text, {"controller.conflict.kp": 0.5, "duration": 7})
    assert sc.controller.params().conflict.kp == 0.5 and sc.duration == 7
    got = {
        k: [p.format() for p in check_changed(text, {k: v}, "entity")]
        for k, v in [
            ("controller.conflict.kpp", 1.0),
            ("controller.conflict.kp", -1),
            ("robots.count", 5),
            ("noise.sigma", 2),
            ("obstacles.3.center", [1, 2]),
        ]
    }
    assert got == {
        "controller.conflict.kpp": [
            "entity:27: controller.conflict.kpp: unknown key 'kpp'; did you mean 'kp'?"
        ],
        "controller.conflict.kp": [
            "entity:27: controller.conflict.kp: expected a value >= 0, got -1"
        ],
        "robots.count": [
            "entity:13: formation: expected one slot per robot (5 robots), got 3 slots "
            "(a triangle has 3)"
        ],
        "noise.sigma": [
            "entity:28: noise: expected a mapping to set noise.sigma in, got 'platform'"
        ],
        "obstacles.3.center": ["entity:24: obstacles.3: expected a list index 0..0 here, got 3"],
    }


def test_validate_gives_the_same_message_for_the_same_mistake(tmp_path, capsys):
    """A misspelt key written in the file, and the same key given as a path: one message
    (on the line of the key in the file, or of its nearest ancestor there)."""
    text = builtin_text("entity")
    path = tmp_path / "bad.yaml"
    path.write_text(
        text.replace(
            "controller: {type: default}", "controller: {type: default, conflict: {kpp: 1}}"
        )
    )
    assert main(["validate", str(path)]) == 2
    written = capsys.readouterr().err.strip()
    given = check_changed(text, {"controller.conflict.kpp": 1}, str(path))[0].format()
    assert written == f"formation: error: {given}"


# --------------------------------------------------------------------------- sources


def test_sources_files_builtins_and_families(tmp_path):
    f = tmp_path / "mine.yaml"
    f.write_text(builtin_text("entity"))
    labels = [(s.label, s.family) for s in resolve_all([str(f), "entity", "door", "traps/door_3"])]
    assert labels == [
        (str(f), str(f)),
        ("entity", "entity"),
        ("door_3", "door"),
        ("door_5", "door"),
    ]
    every = resolve_all(["traps"])
    assert [s.label for s in every] == [n for ns in FAMILIES.values() for n in ns]
    with pytest.raises(ValueError, match="not a scenario file, built-in, trap family"):
        resolve_all(["enity"])
    with pytest.raises(ValueError, match="nope.yaml: cannot read the file: no such file"):
        resolve_all(["nope.yaml"])


def test_plan_tasks_batches_and_fingerprint():
    srcs = resolve_all(["entity", "door_3"])
    plan = make_plan(srcs, [parse_param("controller.conflict.kp=0,2")], range(5), batch=2)
    tasks = plan.tasks()
    assert len(tasks) == 2 * 2 * 3 and plan.trials == 20
    assert [t.seeds for t in tasks[:4]] == [(0, 1)] * 4  # the first seed batch of everything first
    assert tasks[-1].seeds == (4,)
    assert sorted(s for t in tasks for s in t.seeds) == sorted(list(range(5)) * 4)
    again = make_plan(srcs, [parse_param("controller.conflict.kp=0,2")], range(5), batch=2)
    assert again.fingerprint() == plan.fingerprint()
    other = make_plan(srcs, [parse_param("controller.conflict.kp=0,3")], range(5), batch=2)
    assert other.fingerprint() != plan.fingerprint()
    with pytest.raises(ValueError, match="given both as --param and as --set"):
        make_plan(srcs, [parse_param("duration=5,6")], range(2), fixed={"duration": 4})


def test_every_point_is_checked_before_anything_runs():
    srcs = resolve_all(["entity"])
    plan = make_plan(srcs, [parse_param("controller.conflict.kp=-1,0,2")], range(1))
    assert problems(plan) == ["entity:27: controller.conflict.kp: expected a value >= 0, got -1"]
    ok = make_plan(srcs, [parse_param("controller.conflict.kp=0,2")], range(1))
    assert problems(ok) == []


# ------------------------------------------------------------------------ statistics


def test_wilson_and_bootstrap():
    lo, hi = wilson(17, 20)
    p, n, z = 0.85, 20, 1.96  # the score interval written out
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    assert (lo, hi) == pytest.approx((100 * (centre - half), 100 * (centre + half)))
    assert wilson(0, 10)[0] == 0.0 and wilson(10, 10)[1] == 100.0
    x = np.random.default_rng(0).normal(5.0, 1.0, 400)
    m, a, b = bootstrap_mean(x)
    assert a < m < b and b - a == pytest.approx(2 * 1.96 / 20, rel=0.25)  # ~ 2 z sd / sqrt(n)
    assert bootstrap_mean(x) == (m, a, b)  # seeded: a summary is reproducible
    assert bootstrap_mean([3.0, 3.0]) == (3.0, 3.0, 3.0)
    assert all(math.isnan(v) for v in bootstrap_mean([math.nan]))


# ------------------------------------------------------------------ the in-process run

FIXED = {"duration": 4.0}


def _plan(params=("controller.conflict.kp=0,2",), seeds=range(3), batch=2, names=("entity",)):
    return make_plan(
        resolve_all(list(names)), [parse_param(p) for p in params], seeds, batch=batch, fixed=FIXED
    )


def test_in_process_sweep_writes_tasks_table_summary_and_plot(tmp_path):
    plan = _plan()
    run = run_sweep(plan, tmp_path, workers=0, progress=False)
    assert (run.tasks, run.run_tasks, run.run_trials, run.failed_tasks) == (4, 4, 6, 0)
    assert res.done_tasks(tmp_path) == {0, 1, 2, 3}
    table = pq.read_table(tmp_path / "results.parquet")
    assert table.num_rows == 6
    assert table["controller.conflict.kp"].to_pylist() == [0, 0, 0, 2, 2, 2]
    assert table["seed"].to_pylist() == [0, 1, 2] * 2
    rows = table.to_pylist()
    assert all(r["error"] == "" and not r["collision"] and r["wall_s"] > 0 for r in rows)
    assert all(0 < r["error_mean_mm"] <= r["error_rms_mm"] <= r["error_max_mm"] for r in rows)
    assert all(r["min_clearance_m"] > 0 for r in rows)
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["fingerprint"] == plan.fingerprint() and manifest["tasks"] == 4
    assert manifest["code"]["package"]
    md = (tmp_path / "summary.md").read_text()
    assert "## Best settings" in md and "| 0 | 0 | 3 |" in md and "| 1 | 2 | 3 |" in md
    assert (tmp_path / "response_controller.conflict.kp.png").read_bytes()[:4] == b"\x89PNG"


def test_resume_keeps_finished_tasks_and_refuses_another_design(tmp_path):
    plan = _plan()
    run_sweep(plan, tmp_path, workers=0, progress=False, report=False)
    (tmp_path / "tasks" / "task-000002.parquet").unlink()
    before = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "tasks").iterdir()}
    again = run_sweep(plan, tmp_path, workers=0, progress=False, resume=True)
    assert (again.kept_tasks, again.run_tasks, again.run_trials) == (3, 1, 1)  # seed 2 of kp 0
    after = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "tasks").iterdir()}
    assert {k: v for k, v in after.items() if k in before} == before  # not rewritten
    assert "3 tasks kept from an earlier run (--resume)" in (tmp_path / "summary.md").read_text()
    with pytest.raises(res.ManifestMismatch, match="another design \\(its params differ\\)"):
        run_sweep(_plan(("controller.conflict.kp=0,3",)), tmp_path, workers=0, resume=True)
    fresh = run_sweep(plan, tmp_path, workers=0, progress=False, report=False)
    assert fresh.kept_tasks == 0 and fresh.run_tasks == 4  # without --resume: from scratch


def test_two_parameters_give_a_heatmap_and_a_family_table(tmp_path):
    plan = _plan(
        ("controller.conflict.kp=0,2", "controller.conflict.tau=0,0.02"),
        seeds=range(1),
        names=("collinear_3", "door_3"),
    )
    run_sweep(plan, tmp_path, workers=0, progress=False)
    names = {p.name for p in tmp_path.iterdir()}
    assert {
        "heatmap_controller.conflict.kp__controller.conflict.tau.png",
        "heatmap_success_by_family.png",
        "response_controller.conflict.tau.png",
    } <= names
    md = (tmp_path / "summary.md").read_text()
    assert "## Success rate (%) per family" in md and "| point | controller.conflict.kp" in md


# ------------------------------------------------------------- a kill during a write

DRIVER = textwrap.dedent(
    """
    import io, os, signal, sys
    import pyarrow.parquet as pq
    real = pq.write_table
    calls = []
    def cut(table, where, **kw):
        calls.append(1)
        if len(calls) == 3:  # the third task file: half of it, then SIGKILL
            buf = io.BytesIO()
            real(table, buf, **kw)
            where.write(buf.getvalue()[: len(buf.getvalue()) // 2])
            where.flush()
            os.kill(os.getpid(), signal.SIGKILL)
        return real(table, where, **kw)
    pq.write_table = cut
    from formation_control.cli.main import main
    sys.exit(main(sys.argv[1:]))
    """
)

ARGS = ["sweep", "entity", "--param", "controller.conflict.kp=0,2", "--set", "duration=4",
        "--seeds", "3", "--batch", "2", "--workers", "0", "--quiet"]  # fmt: skip


def test_a_kill_during_a_write_leaves_every_file_whole(tmp_path):
    ref = tmp_path / "ref"
    assert main([*ARGS, "--out", str(ref)]) == 0
    out = tmp_path / "cut"
    driver = tmp_path / "driver.py"
    driver.write_text(DRIVER)
    env = {**os.environ, "MPLBACKEND": "Agg"}
    done = subprocess.run([sys.executable, str(driver), *ARGS, "--out", str(out)], env=env)
    assert done.returncode == -9
    files = sorted((out / "tasks").iterdir())
    whole = [f for f in files if f.suffix == ".parquet"]
    assert len(whole) == 2 and len([f for f in files if f.suffix == ".tmp"]) == 1
    for f in whole:  # every file under a final name reads, and holds its task's rows
        assert differences(load(f), load(ref / "tasks" / f.name)) == []
    assert main([*ARGS, "--out", str(out), "--resume"]) == 0
    assert not list((out / "tasks").glob("*.tmp"))
    assert differences(load(out / "results.parquet"), load(ref / "results.parquet")) == []


# ---------------------------------------------------------------------------- CLI


def _err(capsys):
    return capsys.readouterr().err.strip().splitlines()


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["entity", "--param", "controller.conflict.kpp=0,1"],
         "entity:27: controller.conflict.kpp: unknown key 'kpp'; did you mean 'kp'?"),
        (["entity", "--param", "controller.conflict.kp=-1,1"],
         "formation: error: entity:27: controller.conflict.kp: expected a value >= 0, got -1"),
        (["enity", "--param", "a=1,2"], "formation: error: enity: not a scenario file, built-in"),
        (["entity", "--param", "kp"], "formation: error: --param: expected KEY=SPEC"),
        (["entity", "--param", "controller.conflict.kp=0:1"], "a grid needs values or A:B:N"),
        (["entity", "--seeds", "3:3"], "expected A:B with 0 <= A < B, got '3:3'"),
        (["entity", "--workers", "1", "--scheduler", "tcp://x:1"], "not allowed with argument"),
    ],
)  # fmt: skip
def test_cli_errors_before_anything_runs(tmp_path, capsys, argv, needle):
    out = tmp_path / "out"
    assert main(["sweep", *argv, "--out", str(out)]) == 2
    lines = _err(capsys)
    assert len(lines) == 1 and needle in lines[0], lines
    assert not out.exists()


def test_cli_resume_of_another_design_is_one_line(tmp_path, capsys):
    argv = [*ARGS, "--out", str(tmp_path)]
    assert main(argv) == 0
    capsys.readouterr()
    argv[argv.index("controller.conflict.kp=0,2")] = "controller.conflict.kp=0,1"
    assert main([*argv, "--resume"]) == 2
    lines = _err(capsys)
    assert len(lines) == 1 and "another design (its params differ)" in lines[0]
