"""The runtime's numbers: launched runs (controller and robots as processes over Zenoh on
loopback, wall-clock 20 Hz) against ``formation run``, under message loss, a dead robot,
a dead controller, a restarted robot, and 50 robot processes.

Prints a Markdown report (``make bench-runtime`` writes docs/benchmarks/runtime.md).
Takes about 15 minutes: every run is in real time. ``--only NAME`` runs one part;
``--robots 50`` the many-robot part at those fleet sizes only (default 10, 25, 50).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from formation_control.bench.machine import describe_machine
from formation_control.runtime.launch import Faults, launch
from formation_control.runtime.report import latency_ms
from formation_control.scenario import dump_scenario, load, load_builtin
from formation_control.sim import metrics
from formation_control.sim.simulator import simulate

PARTS = ("agreement", "loss", "dead_robot", "dead_controller", "restart", "many")


def _file(folder: Path, name: str, scenario: Any) -> Path:
    path = folder / f"{name}.yaml"
    path.write_text(dump_scenario(scenario))
    return path


def _launch(path: Path, folder: Path, faults: Faults | None = None) -> tuple[Any, Any, Any]:
    _, setup, params, seed = load(path)
    done = launch(path, setup, params.dt, seed, folder / path.stem, faults=faults or Faults())
    return done, setup, seed


def _row(summary: dict[str, Any]) -> dict[str, Any]:
    errs = summary["tracking_error_mm"]
    rms = [v["rms"] for v in errs.values()]
    steady = [v["steady_mean"] for v in errs.values() if v["steady_mean"] is not None]
    return {
        "collisions": summary["collision_steps"]["robot_robot"]
        + summary["collision_steps"]["robot_obstacle"],
        "min_rr_m": summary["min_clearance_m"]["robot_robot"],
        "rms_mm": round(float(np.mean(rms)), 1),
        "steady_mm": round(float(np.mean(steady)), 1) if steady else None,
        "max_mm": max(v["max"] for v in errs.values()),
        "recovery_s": summary["recovery_s"],
    }


def _table(rows: list[tuple[str, dict[str, Any]]]) -> str:
    keys = list(rows[0][1])
    out = ["| run | " + " | ".join(keys) + " |", "|---" * (len(keys) + 1) + "|"]
    out += ["| " + name + " | " + " | ".join(str(r[k]) for k in keys) + " |" for name, r in rows]
    return "\n".join(out)


def agreement(folder: Path) -> str:
    lines = ["## Agreement with `formation run` (and 20 % message loss)", ""]
    rows = []
    for name in ("entity", "simulation"):
        sc, setup, params, seed = load_builtin(name)
        path = _file(folder, name, sc)
        ref = metrics.summarize(simulate(setup, params, seed), setup, name, "default", seed)
        done, _, _ = _launch(path, folder)
        net = metrics.summarize(done.result, setup, name, "default", seed)
        rows.append((f"{name}: formation run", _row(ref)))
        rows.append((f"{name}: formation launch", _row(net) | {}))
        lines.append(
            f"- {name} launched: command latency {latency_ms(done.robots)} ms, "
            f"missed ticks controller {done.controller.get('missed_ticks')}, "
            f"robots max {max(r.get('missed_ticks', 0) for r in done.robots)}"
        )
        if name == "entity":
            lossy, _, _ = _launch(path, folder / "loss", Faults(loss=0.2))
            s = metrics.summarize(lossy.result, setup, name, "default", seed)
            rows.append((f"{name}: launch, 20 % loss", _row(s)))
            lost = lossy.controller.get("states", {}).get("lost")
            cmd_lost = sum(r.get("commands", {}).get("lost", 0) for r in lossy.robots)
            lines.append(f"- entity with 20 % loss: {lost} states and {cmd_lost} commands dropped")
    return "\n".join([*lines, "", _table(rows), ""])


def dead_robot(folder: Path) -> str:
    sc, setup, params, seed = load_builtin("simulation")
    path = _file(folder, "simulation_dead", sc)
    done, setup, seed = _launch(path, folder, Faults(kill_robot=(2, 30.0)))
    res = done.result
    s = metrics.summarize(res, setup, "simulation", "default", seed)
    err = metrics.tracking_error(res)
    t = res.t
    others = [i for i in range(setup.n) if i != 2]
    late = (t >= 40.0) & (t <= 75.0)
    _, _, params, _ = load(path)
    ref = metrics.tracking_error(simulate(setup, params, seed))[late][:, others]
    return "\n".join([
        "## A robot killed at 30 s (simulation, robot 2 of 0-4)", "",
        f"- killed at run time {done.events.get('kill_robot')} s",
        f"- collisions (robot-robot, robot-obstacle, the dead robot included): "
        f"{s['collision_steps']}; min clearance {s['min_clearance_m']}",
        f"- the others' tracking error 40-75 s: mean {1e3 * err[late][:, others].mean():.1f} mm,"
        f" max {1e3 * err[late][:, others].max():.1f} mm (formation run, nobody killed: mean"
        f" {1e3 * ref.mean():.1f} mm, max {1e3 * ref.max():.1f} mm)",
        "",
    ])  # fmt: skip


def dead_controller(folder: Path) -> str:
    sc, setup, params, seed = load_builtin("entity")
    sc = sc.model_copy(update={"duration": 20.0})
    path = _file(folder, "entity_dead_controller", sc)
    done, setup, _ = _launch(path, folder, Faults(kill_controller=10.0))
    res = done.result
    t_kill = done.events["kill_controller"]
    moving = (np.abs(res.v) > 0) | (np.abs(res.omega) > 0)
    after = res.t > t_kill
    still = np.flatnonzero(after & ~moving.any(axis=1))
    stop = float(res.t[still[0]] - t_kill) if still.size else None
    stays = bool(still.size and not moving[still[0] :].any())
    return "\n".join([
        "## The controller killed at 10 s (entity, 3 robots)", "",
        f"- killed at run time {t_kill:.3f} s; every robot at rest (executed v = omega = 0) "
        f"{stop:.3f} s later and stayed so: {stays}" if stop is not None
        else "- the robots did not all stop",
        f"- watchdog ticks per robot: {[r['commands']['watchdog_ticks'] for r in done.robots]}",
        "",
    ])  # fmt: skip


def restart(folder: Path) -> str:
    sc, setup, params, seed = load_builtin("entity")
    sc = sc.model_copy(update={"duration": 25.0})
    path = _file(folder, "entity_restart", sc)
    done, setup, seed = _launch(path, folder, Faults(kill_robot=(1, 8.0), restart_robot=12.0))
    diag = np.load(folder / path.stem / "diagnostics.npz")
    steered = diag["steered"][:, 1]
    t = np.arange(steered.shape[0]) * params.dt
    t_restart = done.events["restart_robot"]
    back = np.flatnonzero(steered & (t > t_restart))
    s = metrics.summarize(done.result, setup, "entity", "default", seed)
    asked = done.events["restart_requested"]
    ready = t_restart  # the launcher's clock after the replacement said ready
    return "\n".join([
        "## A robot killed at 8 s and restarted at 12 s (entity, robot 1)", "",
        "The launcher's standby robot process (scenario and compiled code loaded before "
        "the run) is told to become robot 1 from its last seen pose.", "",
        f"- restart: asked at run time {asked:.2f} s, ready (node built, session open) at "
        f"{ready:.2f} s ({ready - asked:.2f} s); steered again at {t[back[0]]:.2f} s: "
        f"**rejoined {t[back[0]] - asked:.2f} s after the restart**, "
        f"{t[back[0]] - ready:.2f} s after ready" if back.size
        else "- never steered again",
        f"- out of the fleet from {t[np.flatnonzero(~steered & (t > 8.0))[0]]:.2f} s; "
        f"collisions {s['collision_steps']}",
        f"- load average (1 min) at the end: {os.getloadavg()[0]:.1f}",
        "",
    ])  # fmt: skip


def many(folder: Path, counts: tuple[int, ...] = (10, 25, 50)) -> str:
    lines = [
        "## Many robot processes at 20 Hz (circle of radius 4 m, no obstacle, 20 s)", "",
        "| robots | latency p50 ms | p99 ms | max ms | commands | controller tick p50 / p99 ms"
        " | missed ticks: controller / robots (sum) | CPU ms per tick: robot process median"
        " / max, controller process | collisions | truth samples lost | load before / after |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]  # fmt: skip
    sc, _, _, _ = load_builtin("entity")
    realtime: list[bool] = []
    for n in counts:
        data = yaml.safe_load(dump_scenario(sc))
        data["robots"]["count"] = n
        data["formation"] = {"type": "circle", "radius": 4.0}
        data["obstacles"] = []
        data["duration"] = 20.0
        data["metrics"] = {"steady_windows": [[5.0, 20.0]]}
        path = folder / f"many_{n}.yaml"
        path.write_text(yaml.safe_dump(data))
        load0 = os.getloadavg()[0]
        done, setup, seed = _launch(path, folder)
        load1 = os.getloadavg()[0]
        lat = latency_ms(done.robots)
        s = metrics.summarize(done.result, setup, "many", "default", seed)
        comp = np.asarray(done.controller.get("compute_s", [0.0])) * 1e3
        missed = [r.get("missed_ticks", 0) for r in done.robots]
        rcpu = [r.get("cpu_ms_per_tick", float("nan")) for r in done.robots]
        ccpu = done.controller.get("cpu_ms_per_tick", float("nan"))
        coll = s["collision_steps"]["robot_robot"] + s["collision_steps"]["robot_obstacle"]
        lines.append(
            f"| {n} | {lat['p50']} | {lat['p99']} | {lat['max']} | {lat['count']} | "
            f"{np.percentile(comp, 50):.1f} / {np.percentile(comp, 99):.1f} | "
            f"{done.controller.get('missed_ticks')} / {max(missed)} ({sum(missed)}) | "
            f"{np.median(rcpu):.2f} / {np.max(rcpu):.2f}, {ccpu:.2f} | {coll} | "
            f"{done.truth_missing} | "
            f"{load0:.1f} / {load1:.1f} |"
        )
        print(lines[-1], file=sys.stderr, flush=True)
        realtime.append(bool(done.controller.get("realtime")))
    policy = {True: "real-time (round-robin)", False: "ordinary"}
    lines += [
        "",
        "Controller process scheduling: "
        + ", ".join(f"{n} robots {policy[rt]}" for n, rt in zip(counts, realtime, strict=True))
        + "; robot processes at niceness 10.",
        "",
        "Latency: the controller's stamp (attachment) to the robot's receipt, over every",
        "command; a tick counts as missed when it ran more than one period late. Load: the",
        "machine's 1-minute load average (2 cores) before and after each launch. CPU ms per",
        "tick: a process's CPU time (all its threads, the transport's included) over its",
        "ticking loop, divided by the ticks; meaningful on a shared machine, where the wall",
        "figures are not. At 20 Hz, 2 cores offer 100 ms of CPU per tick to all processes.",
        "",
    ]
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--only", choices=PARTS, action="append")
    parser.add_argument(
        "--robots", type=int, action="append", help="fleet sizes of the many part (repeatable)"
    )
    args = parser.parse_args()
    counts = tuple(args.robots or (10, 25, 50))
    parts = args.only or list(PARTS)
    print("# Runtime benchmarks\n")
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"Machine: {describe_machine()}; load average {load} at the start. Every process of")
    print("a launch (1 controller, N robots, the recorder) shares these cores.")
    print("Command: `make bench-runtime` (`python benchmarks/runtime.py`).\n")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for name, fn in (("agreement", agreement), ("loss", None), ("dead_robot", dead_robot),
                         ("dead_controller", dead_controller), ("restart", restart),
                         ("many", lambda f: many(f, counts))):  # fmt: skip
            if fn is None or name not in parts:
                continue
            t0 = time.time()
            print(fn(folder))
            load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
            print(f"({time.time() - t0:.0f} s; load average {load} after)\n", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
