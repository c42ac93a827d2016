"""The sweep on dask.distributed: the same table bit for bit in one process, on one and on
two local workers and on a real scheduler with two workers over loopback; nothing lost
when the sweep is SIGKILLed half way and resumed, or when a worker is killed mid-task.

Small sweeps (entity and door_3 cut to a few seconds of simulated time) keep this file
to a few minutes on two cores."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from formation_control.sweep import make_plan, parse_param, resolve_all
from formation_control.sweep.design import parse_value
from formation_control.sweep.results import done_tasks
from formation_control.sweep.runner import run_sweep
from sweep_tables import differences, load

SMALL = ["entity", "door_3", "--param", "controller.conflict.kp=0,2", "--set", "duration=5",
         "--seeds", "4", "--batch", "2"]  # fmt: skip
# 16 tasks of 3 trials of 40 s of entity (about a second a task): long enough to be
# caught half way
LONG = ["entity", "--param", "controller.conflict.kp=0,1,2,3", "--set", "duration=40",
        "--seeds", "12", "--batch", "3"]  # fmt: skip
LONG_TASKS = 16
TIMEOUT = 600  # s, for anything to happen on a loaded machine

ENV = {**os.environ, "MPLBACKEND": "Agg"}
TASK_LINE = re.compile(r"task (\d+): (start|done)")


def _cli(args: list[str], out: Path, *extra: str) -> subprocess.Popen:
    """``formation sweep ARGS --out OUT --quiet EXTRA`` in its own process group, its
    output in a log file beside OUT."""
    cmd = [sys.executable, "-m", "formation_control.cli.main", "sweep", *args, "--out", str(out)]
    name = out.parent / f"{out.name}.{len(list(out.parent.iterdir()))}.log"
    with open(name, "w") as log:  # the child keeps its own copy of the descriptor
        return subprocess.Popen(
            [*cmd, "--quiet", *extra], env=ENV, stdout=log, stderr=subprocess.STDOUT,
            start_new_session=True,
        )  # fmt: skip


def _wait(proc: subprocess.Popen) -> int:
    try:
        return proc.wait(timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise


def _plan(args: list[str]):
    files = args[: args.index("--param")]
    it = iter(args[len(files) :])
    opts: dict[str, list[str]] = {}
    for flag in it:
        opts.setdefault(flag, []).append(next(it))
    key, _, value = opts["--set"][0].partition("=")
    return make_plan(
        resolve_all(files),
        [parse_param(p) for p in opts["--param"]],
        range(int(opts["--seeds"][0])),
        batch=int(opts["--batch"][0]),
        fixed={key: parse_value(value)},
    )


@pytest.fixture(scope="module")
def small_ref(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("small_ref")
    run_sweep(_plan(SMALL), out, workers=0, progress=False)
    return out / "results.parquet"


@pytest.fixture(scope="module")
def long_ref(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("long_ref")
    run_sweep(_plan(LONG), out, workers=0, progress=False)
    return out / "results.parquet"


def _task_lines(logs: list[Path]) -> list[tuple[str, int, str]]:
    """(log file, task, start|done) of every task line in the worker logs."""
    out = []
    for f in logs:
        for m in TASK_LINE.finditer(f.read_text()):
            out.append((f.name, int(m.group(1)), m.group(2)))
    return out


def test_one_and_two_local_workers_give_the_in_process_table(small_ref, tmp_path):
    plan = _plan(SMALL)
    for n in (1, 2):
        out = tmp_path / f"w{n}"
        run = run_sweep(plan, out, workers=n, progress=False, dashboard_address=None)
        assert run.failed_tasks == 0 and run.run_trials == plan.trials == 16
        assert differences(load(out / "results.parquet"), load(small_ref)) == []
        logs = sorted((out / "logs").glob("worker-*.log"))
        assert len(logs) == n
        done = [t for _, t, what in _task_lines(logs) if what == "done"]
        assert sorted(done) == list(range(8))  # every task once


def test_sigkill_half_way_then_resume(long_ref, tmp_path):
    out = tmp_path / "sweep"
    out.mkdir()
    proc = _cli(LONG, out, "--workers", "2")
    deadline = time.monotonic() + TIMEOUT
    while len(done_tasks(out)) < 4 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the sweep, its workers: the whole group
    assert proc.wait(timeout=60) == -signal.SIGKILL
    kept = done_tasks(out)
    assert 4 <= len(kept) < LONG_TASKS, kept  # caught half way
    files = {i: (out / "tasks" / f"task-{i:06d}.parquet") for i in kept}
    before = {i: (f.stat().st_mtime_ns, f.read_bytes()) for i, f in files.items()}
    old_logs = set((out / "logs").glob("worker-*.log"))

    assert _wait(_cli(LONG, out, "--workers", "2", "--resume")) == 0
    assert differences(load(out / "results.parquet"), load(long_ref)) == []
    assert {i: (f.stat().st_mtime_ns, f.read_bytes()) for i, f in files.items()} == before
    new_logs = sorted(set((out / "logs").glob("worker-*.log")) - old_logs)
    started = [t for _, t, what in _task_lines(new_logs) if what == "start"]
    assert sorted(started) == sorted(set(range(LONG_TASKS)) - kept)  # each missing one once
    md = (out / "summary.md").read_text()
    assert f"{len(kept)} tasks kept from an earlier run (--resume)" in md


def test_a_worker_killed_mid_task_and_the_sweep_completes(long_ref, tmp_path):
    out = tmp_path / "sweep"
    out.mkdir()
    proc = _cli(LONG, out, "--workers", "2")
    victim: tuple[int, int] | None = None  # (pid, task)
    deadline = time.monotonic() + TIMEOUT
    while victim is None and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
        for f in (out / "logs").glob("worker-*.log") if (out / "logs").is_dir() else []:
            lines = _task_lines([f])
            running = {t for _, t, w in lines if w == "start"} - {
                t for _, t, w in lines if w == "done"
            }
            if running and any(w == "done" for _, _, w in lines):  # warm, and mid-task
                victim = (int(f.stem.rsplit("-", 1)[1]), running.pop())
                os.kill(victim[0], signal.SIGKILL)
                break
    assert victim is not None, "no worker was caught mid-task"
    assert _wait(proc) == 0
    assert differences(load(out / "results.parquet"), load(long_ref)) == []
    lines = _task_lines(sorted((out / "logs").glob("worker-*.log")))
    redone = [f for f, t, w in lines if t == victim[1] and w == "done"]
    assert len(redone) == 1 and not redone[0].endswith(f"-{victim[0]}.log")  # elsewhere
    # every task done (one that had finished on the victim but not yet reached the client
    # is recomputed by the scheduler: it may show twice; its row is written once)
    assert {t for _, t, w in lines if w == "done"} == set(range(LONG_TASKS))


def _dask() -> Path:
    exe = Path(sys.executable).parent / "dask"
    if not exe.exists():
        pytest.skip("the dask command is not installed next to this Python")
    return exe


def test_a_real_scheduler_and_two_workers_on_loopback(small_ref, tmp_path):
    dask = _dask()
    started: list[subprocess.Popen] = []

    def start(*args: str, name: str) -> subprocess.Popen:
        with open(tmp_path / f"{name}.log", "w") as log:
            p = subprocess.Popen([str(dask), *args], env=ENV, stdout=log,
                                 stderr=subprocess.STDOUT, start_new_session=True)  # fmt: skip
        started.append(p)
        return p

    info = tmp_path / "scheduler.json"
    try:
        start("scheduler", "--host", "127.0.0.1", "--port", "0", "--scheduler-file", str(info),
              "--dashboard-address", "127.0.0.1:0", name="scheduler")  # fmt: skip
        deadline = time.monotonic() + TIMEOUT
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for k in range(2):
            start("worker", address, "--nworkers", "1", "--nthreads", "1", "--host",
                  "127.0.0.1", "--no-dashboard", "--name", f"w{k}", name=f"worker{k}")  # fmt: skip
        log = tmp_path / "scheduler.log"
        while log.read_text().count("Register worker") < 2 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert log.read_text().count("Register worker") == 2
        out = tmp_path / "sweep"
        out.mkdir()
        assert _wait(_cli(SMALL, out, "--scheduler", address)) == 0
        assert differences(load(out / "results.parquet"), load(small_ref)) == []
        logs = sorted((out / "logs").glob("worker-*.log"))
        assert {f.name.split("-")[1] for f in logs} == {"w0", "w1"}
        done = [t for _, t, w in _task_lines(logs) if w == "done"]
        assert sorted(done) == list(range(8))
        assert not (out / "logs" / "scheduler.log").exists()  # not ours: not in this process
    finally:
        for p in reversed(started):
            p.terminate()
        for p in reversed(started):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_a_busy_dashboard_port_is_seen_before_the_cluster_starts():
    import socket

    from formation_control.sweep.engine import _port_free

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as held:
        held.bind(("", 0))
        held.listen()
        port = held.getsockname()[1]
        assert not _port_free(f":{port}")
    assert _port_free(f":{port}")
    assert _port_free(":0")


def test_local_workers_keep_glibcs_own_malloc_trimming(monkeypatch):
    # dask's nannies set MALLOC_TRIM_THRESHOLD_=65536 (trials ran 15-22 % slower under
    # it); the embedded cluster's workers start without it
    from formation_control.sweep.engine import engine

    for name in ("MALLOC_TRIM_THRESHOLD_", "OMP_NUM_THREADS"):
        monkeypatch.delenv(name, raising=False)
    names = ["MALLOC_TRIM_THRESHOLD_", "OMP_NUM_THREADS"]
    with engine(workers=1, dashboard_address=None) as eng:
        got = {name: (value, error) for name, value, error in eng.run(os.getenv, names)}
    # the other settings of dask's nannies stay (OMP_NUM_THREADS=1)
    assert got == {"MALLOC_TRIM_THRESHOLD_": (None, None), "OMP_NUM_THREADS": ("1", None)}


def _profiling(_item):
    from distributed import get_worker

    worker = get_worker()
    return sorted(k for k in worker.periodic_callbacks if k.startswith("profile"))


def test_local_workers_run_without_dasks_statistical_profiler():
    # the profiler takes the GIL from the task thread every 10 ms; the embedded cluster's
    # workers start without its periodic callbacks, and this process's config is as before
    import dask
    import distributed  # noqa: F401  (loads its config defaults)

    from formation_control.sweep.engine import engine

    before = dask.config.get("distributed.worker.profile.enabled")
    with engine(workers=1, dashboard_address=None) as eng:
        got = list(eng.run(_profiling, [0]))
    assert got == [(0, [], None)]
    assert dask.config.get("distributed.worker.profile.enabled") == before
