"""This project's step beside IR-SIM, navground and RVO2 (pyrvo) on one workload.

Run with the project's venv, after installing the peers (see README.md):
``.venv/bin/python benchmarks/peers/compare.py --n 1000,10000``.

For each fleet size it times ``FleetController.step`` + ``DiffDrivePlant.step``
(presets ``default`` and ``paper``), and the compiled ``SwarmController.step_and_drive``
(preset ``paper``, controller and ideal plant in one numba call) on the workload of
``workload.py``: every robot its own group (offsets zero, group = its index), its slot
fixed at its goal (zero velocity and acceleration), no obstacles, ideal sensing. Then it runs
``run_irsim.py``, ``run_navground.py`` and ``run_pyrvo.py`` with the peers'
interpreter (``--peers-python``, default ``/tmp/venv-peers/bin/python``), one process
per simulator and size, skipping any that is missing. It writes
``results/peers.csv`` (columns of ``workload.COLUMNS``) and ``results/peers.md``,
and prints the table. The ratios divide robot-steps per second: above 1 this
project is faster than the peer on that row.
"""

from __future__ import annotations

import os

# one thread everywhere, set before numpy loads its BLAS pool
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse
import csv
import datetime
import importlib.metadata
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import workload as wl

from formation_control import geometry
from formation_control.control.fleet import FleetController
from formation_control.params import RobotParams, preset
from formation_control.sim.noise import IDEAL
from formation_control.sim.plant import DiffDrivePlant
from formation_control.state import FleetState, SlotTargets
from formation_control.swarm.controller import SwarmController

HERE = Path(__file__).resolve().parent
PEERS = ("irsim", "navground", "pyrvo")
OURS = {
    "default": "formation-control default",
    "paper": "formation-control paper",
    "compiled": "formation-control paper (compiled)",
}
"""This project's rows: the numpy controller with each preset, and the compiled
SwarmController (paper preset) with the ideal plant in the same compiled call."""
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def time_ours(name: str, n: int, steps: int, warmup: int, seed: int) -> dict[str, object]:
    """One row for this project's controller preset ``name`` at fleet size ``n``."""
    w = wl.make_workload(n, seed)
    robot = RobotParams()
    compiled = name == "compiled"
    params = preset("paper" if compiled else name)
    cls = SwarmController if compiled else FleetController
    ctrl: SwarmController | FleetController = cls(
        params, robot, np.zeros((n, 2)), np.arange(n, dtype=np.intp)
    )
    plant = DiffDrivePlant(robot, IDEAL)
    slots = SlotTargets(
        w.goals.copy(), np.zeros((n, 2)), np.zeros((n, 2)), w.theta.copy(), np.zeros(n)
    )
    obstacles = geometry.empty_shapes()
    rng = np.random.default_rng(seed)
    box = {"state": FleetState.at_rest(w.xy, w.theta), "left": np.zeros(n), "right": np.zeros(n)}
    box["memory"] = ctrl.initial_memory(box["state"])

    def step() -> None:
        if isinstance(ctrl, SwarmController):  # controller and ideal plant, one call
            _, box["memory"], _, box["state"], box["left"], box["right"] = ctrl.step_and_drive(
                box["state"], slots, obstacles, box["memory"], rng, box["left"], box["right"]
            )
            return
        cmd, box["memory"], _ = ctrl.step(box["state"], slots, obstacles, box["memory"], rng)
        box["state"], box["left"], box["right"] = plant.step(
            box["state"], cmd.left, cmd.right, box["left"], box["right"], w.dt, rng
        )

    times = wl.time_steps(step, steps, warmup)
    moved = float(np.median(np.linalg.norm(box["state"].xy - w.xy, axis=1)))
    wl.report(f"{OURS[name]}: n={n} median distance moved {moved:.2f} m")
    return wl.row(OURS[name], importlib.metadata.version("formation-control"), n, times)


def run_peer(
    peer: str, python: Path, n: int, steps: int, warmup: int, seed: int, timeout: float
) -> tuple[list[dict[str, str]], str]:
    """Rows of one peer runner at size ``n`` and a note (empty when it ran)."""
    script = HERE / f"run_{peer}.py"
    with tempfile.TemporaryDirectory(prefix="peers-") as tmp:
        out = Path(tmp) / f"{peer}_{n}.csv"
        cmd = [str(python), str(script), "--n", str(n), "--steps", str(steps)]
        cmd += ["--warmup", str(warmup), "--seed", str(seed), "--out", str(out)]
        env = dict(os.environ, **{v: "1" for v in THREAD_VARS})
        wl.report("$ " + " ".join(cmd))
        try:
            proc = subprocess.run(
                cmd, env=env, capture_output=True, text=True, timeout=timeout, check=False
            )
        except subprocess.TimeoutExpired:
            return [], f"{peer}: n={n} did not finish within {timeout:.0f} s"
        sys.stderr.write(proc.stderr)
        if proc.returncode != 0:
            last = (proc.stderr.strip().splitlines() or ["no output"])[-1]
            return [], f"{peer}: n={n} failed (exit {proc.returncode}): {last}"
        rows = list(csv.DictReader(out.open())) if out.exists() else []
        if not rows:
            return [], proc.stdout.strip().splitlines()[0] if proc.stdout.strip() else peer
        return rows, ""


def ratio(ours: float, peer: float) -> str:
    return f"{ours / peer:.3g}" if peer > 0 else ""


def markdown(rows: list[dict[str, object]], notes: list[str], context: list[str]) -> str:
    """The Markdown table: every row with this project's two presets divided by it."""
    head = (
        "| n | simulator | version | steps | ms/step | robot-steps/s "
        "| ratio (formation-control default / peer) | (paper / peer) | (paper compiled / peer) |"
    )
    lines = [
        "# Peer comparison: robot-steps per second, one thread",
        "",
        "Workload: `benchmarks/peers/workload.py`. Ratios divide robot-steps per second"
        " (above 1: formation-control is faster).",
        "",
    ]
    sizes = sorted({int(r["n"]) for r in rows})
    headline = []
    for n in sizes:
        at_n = [r for r in rows if int(r["n"]) == n]
        mine = {r["simulator"]: float(r["robot_steps_per_s"]) for r in at_n}
        peer_rates = [
            (float(r["robot_steps_per_s"]), str(r["simulator"]))
            for r in at_n
            if str(r["simulator"]) not in OURS.values()
            and not str(r["simulator"]).endswith("do_step")
        ]
        compiled = mine.get(OURS["compiled"], float("nan"))
        if peer_rates:
            best, who = max(peer_rates)
            headline.append(
                f"| {n} | {compiled:,.0f} | {who} | {best:,.0f} | **{ratio(compiled, best)}** |"
            )
    if headline:
        lines += [
            "Headline: the compiled controller (paper preset) against the fastest peer of the"
            " same run (whole user-facing step; pyrvo's bare `do_step` row left out):",
            "",
            "| n | paper compiled, robot-steps/s | fastest peer | its robot-steps/s | ratio |",
            "|---:|---:|---|---:|---:|",
            *headline,
            "",
        ]
    lines += [head, "|---:|---|---|---:|---:|---:|---:|---:|---:|"]
    for n in sizes:
        at_n = [r for r in rows if int(r["n"]) == n]
        mine = {r["simulator"]: float(r["robot_steps_per_s"]) for r in at_n}
        default = mine.get(OURS["default"], float("nan"))
        paper = mine.get(OURS["paper"], float("nan"))
        compiled = mine.get(OURS["compiled"], float("nan"))
        for r in at_n:
            rate = float(r["robot_steps_per_s"])
            lines.append(
                f"| {n} | {r['simulator']} | {r['version']} | {r.get('steps', '')} "
                f"| {float(r['ms_per_step']):.2f} | {rate:,.0f} "
                f"| {ratio(default, rate)} | {ratio(paper, rate)} | {ratio(compiled, rate)} |"
            )
    if notes:
        lines += ["", "Not measured:", ""] + [f"- {note}" for note in notes]
    lines += ["", "Run:", ""] + [f"- {c}" for c in context]
    return "\n".join(lines) + "\n"


def parse_steps_at(text: str) -> dict[int, int]:
    """``"10000=20,30000=5"`` -> {10000: 20, 30000: 5}."""
    out = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        n, steps = part.split("=")
        out[int(n)] = int(steps)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--n", default="1000,10000", help="comma-separated fleet sizes")
    ap.add_argument("--steps", type=int, default=wl.STEPS, help="timed steps per size")
    ap.add_argument("--warmup", type=int, default=wl.WARMUP, help="untimed steps first")
    ap.add_argument(
        "--peer-steps-at",
        default="",
        help="fewer timed peer steps at some sizes, e.g. 10000=20 (this project keeps --steps)",
    )
    ap.add_argument("--seed", type=int, default=wl.SEED)
    ap.add_argument("--peers-python", type=Path, default=Path("/tmp/venv-peers/bin/python"))
    ap.add_argument("--peers", default=",".join(PEERS), help="which peer runners to call")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per peer process")
    ap.add_argument("--results", type=Path, default=HERE / "results")
    args = ap.parse_args()
    sizes = [int(x) for x in args.n.split(",") if x.strip()]
    peer_steps = parse_steps_at(args.peer_steps_at)
    peers = [p for p in args.peers.split(",") if p]
    started = datetime.datetime.now().astimezone()
    load_before = os.getloadavg()

    rows: list[dict[str, object]] = []
    notes: list[str] = []
    for n in sizes:
        for name in OURS:
            rows.append(
                dict(time_ours(name, n, args.steps, args.warmup, args.seed), steps=args.steps)
            )
        for peer in peers:
            if not args.peers_python.exists():
                note = f"{peer}: no peers interpreter at {args.peers_python} (see README.md)"
                if note not in notes:
                    notes.append(note)
                continue
            steps = peer_steps.get(n, args.steps)
            t0 = time.perf_counter()
            got, note = run_peer(
                peer, args.peers_python, n, steps, args.warmup, args.seed, args.timeout
            )
            wl.report(f"{peer}: n={n} took {time.perf_counter() - t0:.0f} s")
            rows += [dict(r, steps=steps) for r in got]
            if note and note not in notes:
                notes.append(note)

    args.results.mkdir(parents=True, exist_ok=True)
    wl.write_rows(args.results / "peers.csv", ({k: r[k] for k in wl.COLUMNS} for r in rows))
    peers_version = ""
    if args.peers_python.exists():
        peers_version = subprocess.run(
            [str(args.peers_python), "--version"], capture_output=True, text=True, check=False
        ).stdout.strip()
    context = [
        f"{started:%Y-%m-%d %H:%M %Z}, {platform.machine()}, {os.cpu_count()} cores, "
        f"{platform.python_implementation()} {platform.python_version()} (this project)"
        + (f", {peers_version} (peers)" if peers_version else ""),
        f"numpy {np.__version__}; one thread ({', '.join(f'{v}=1' for v in THREAD_VARS)})",
        f"load average before {load_before[0]:.2f}, after {os.getloadavg()[0]:.2f}"
        " (other work on the machine inflates every figure)",
        f"`{' '.join([os.path.relpath(sys.executable), *sys.argv])}`",
        f"median of the timed steps after {args.warmup} warm-up steps",
    ]
    text = markdown(rows, notes, context)
    (args.results / "peers.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
