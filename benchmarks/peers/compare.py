"""This project's step beside IR-SIM, navground and RVO2 (pyrvo) on one workload.

Run with the project's venv, after installing the peers (see README.md):
``.venv/bin/python benchmarks/peers/compare.py --n 1000,10000``.

For each fleet size it times the compiled ``control.FleetController.step`` +
``DiffDrivePlant.step`` (presets ``default`` and ``paper``) on the workload of
``workload.py``: every robot its own group (offsets zero, group = its index), its slot
fixed at its goal (zero velocity and acceleration), no obstacles, ideal sensing. Then it
runs ``run_irsim.py``, ``run_navground.py`` and ``run_pyrvo.py`` with the peers'
interpreter (``--peers-python``, default ``/tmp/venv-peers/bin/python``), one process per
simulator and size, skipping any that is missing. Every runner also records its robots
after every step (outside the timed region) for the safety columns of
``crowd_safety.py``; this project's rows add the exact clearance of the 0.30 x 0.30 m
square footprints (:func:`square_safety`). It writes ``results/peers.csv`` (columns of
``workload.COLUMNS``) and ``results/peers.md``, and prints the tables. The ratios divide
robot-steps per second: above 1 this project is faster than the peer on that row.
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

import crowd_safety as cs
import numpy as np
import workload as wl

from formation_control import geometry
from formation_control.bench.machine import describe_machine
from formation_control.control.fleet import FleetController
from formation_control.control.heap import keep_freed_memory
from formation_control.model import RobotParams, preset
from formation_control.model.state import FleetState, SlotTargets
from formation_control.sim.noise import IDEAL
from formation_control.sim.plant import DiffDrivePlant

HERE = Path(__file__).resolve().parent
PEERS = ("irsim", "navground", "pyrvo")
OURS = {
    "default": "formation-control default (FleetController)",
    "paper": "formation-control paper (FleetController)",
}
"""This project's rows: the compiled one-controller step ``control.FleetController``
with each preset."""
SQUARE_COLUMNS = ("square_overlap_pairs", "square_overlap_pair_steps", "square_min_clearance_m")
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def square_safety(positions: np.ndarray, headings: np.ndarray, robot: RobotParams) -> dict:
    """The footprint figures of :data:`SQUARE_COLUMNS` over a run: (T, N, 2) ``positions``
    and (T, N) ``headings`` of footprints ``robot.length`` x ``robot.width``.

    Exact (``geometry.clearance`` of the rotated rectangles) on the pairs that can matter:
    a pair's footprint clearance lies between its centre distance d minus twice the
    enclosing radius and d minus twice the inscribed one, so at each step only pairs with
    d <= max(2 * enclosing, d_min + 2 * (enclosing - inscribed)) are evaluated (cKDTree).
    """
    outer = robot.half_diagonal
    inner = 0.5 * min(robot.length, robot.width) + robot.radius
    per_step, lowest = [], float("inf")
    for xy, theta in zip(positions, headings, strict=True):
        reach = max(2.0 * outer, cs.nearest_distance(xy) + 2.0 * (outer - inner))
        pairs = cs.close_pairs(xy, reach)
        i, j = pairs[:, 0], pairs[:, 1]
        va = geometry.rect_vertices(xy[i], theta[i], robot.length, robot.width)
        vb = geometry.rect_vertices(xy[j], theta[j], robot.length, robot.width)
        clear = geometry.clearance(va, robot.radius, vb, robot.radius)[0]
        per_step.append(pairs[geometry.overlaps(clear)])
        lowest = min(lowest, float(clear.min(initial=np.inf)))
    distinct, pair_steps = cs.count_pairs(per_step, positions.shape[1])
    return dict(zip(SQUARE_COLUMNS, (distinct, pair_steps, round(lowest, 4)), strict=True))


def time_ours(name: str, n: int, steps: int, warmup: int, run: int, seed: int) -> dict[str, object]:
    """One row for this project's controller ``name`` (a key of ``OURS``) at fleet size
    ``n``: the speed over the timed steps, the safety over the ``run`` steps."""
    w = wl.make_workload(n, seed)
    robot = RobotParams()
    ctrl = FleetController(preset(name), robot, np.zeros((n, 2)), np.arange(n, dtype=np.intp))
    plant = DiffDrivePlant(robot, IDEAL)
    slots = SlotTargets(
        w.goals.copy(), np.zeros((n, 2)), np.zeros((n, 2)), w.theta.copy(), np.zeros(n)
    )
    obstacles = geometry.empty_shapes()
    rng = np.random.default_rng(seed)
    box = {"state": FleetState.at_rest(w.xy, w.theta), "left": np.zeros(n), "right": np.zeros(n)}
    box["memory"] = ctrl.initial_memory(box["state"])
    rec = cs.Recorder(n, run, headings=True)

    def step() -> None:
        cmd, box["memory"], _ = ctrl.step(box["state"], slots, obstacles, box["memory"], rng)
        box["state"], box["left"], box["right"] = plant.step(
            box["state"], cmd.left, cmd.right, box["left"], box["right"], w.dt, rng
        )

    def record() -> None:
        rec(box["state"].xy, box["state"].theta)

    cpu: list[float] = []
    times = wl.time_steps(step, steps, warmup, record, run, cpu)
    safety = cs.disc_safety(rec.positions, w.radius)
    safety.update(cs.progress(rec.positions, w.goals, wl.GOAL_TOLERANCE))
    safety.update(square_safety(rec.positions, rec.headings, robot))
    moved = float(np.median(np.linalg.norm(box["state"].xy - w.xy, axis=1)))
    wl.report(
        f"{OURS[name]}: n={n} median distance moved {moved:.2f} m in {run} steps;"
        f" over the run {safety}"
    )
    version = importlib.metadata.version("formation-control")
    return dict(wl.row(OURS[name], version, n, times, cpu), **safety)


def run_peer(
    peer: str, python: Path, n: int, steps: int, warmup: int, run: int, seed: int, timeout: float
) -> tuple[list[dict[str, str]], str]:
    """Rows of one peer runner at size ``n`` and a note (empty when it ran)."""
    script = HERE / f"run_{peer}.py"
    with tempfile.TemporaryDirectory(prefix="peers-") as tmp:
        out = Path(tmp) / f"{peer}_{n}.csv"
        cmd = [str(python), str(script), "--n", str(n), "--steps", str(steps)]
        cmd += ["--warmup", str(warmup), "--safety-steps", str(run)]
        cmd += ["--seed", str(seed), "--out", str(out)]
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


def _cell(r: dict[str, object], key: str) -> str:
    """A safety cell: the number as written, empty when the row has none."""
    value = r.get(key, "")
    return "" if value is None else str(value)


def _cpu(r: dict[str, object]) -> float:
    """The row's median process CPU ms a step (0 when it has none)."""
    value = r.get("cpu_ms_per_step", "")
    return float(value) if value not in ("", None) else 0.0


def _cpu_cell(r: dict[str, object]) -> str:
    return f"{_cpu(r):.2f}" if _cpu(r) > 0 else ""


def headline(rows: list[dict[str, object]]) -> list[str]:
    """Markdown lines: this project's rows against the fastest peer of the same run at each
    size (whole user-facing steps; pyrvo's bare ``do_step`` row left out)."""
    lines = []
    for n in sorted({int(r["n"]) for r in rows}):
        at_n = [r for r in rows if int(r["n"]) == n]
        peers = [
            (float(r["robot_steps_per_s"]), str(r["simulator"]), _cpu(r))
            for r in at_n
            if str(r["simulator"]) not in OURS.values()
            and not str(r["simulator"]).endswith("do_step")
        ]
        if not peers:
            continue
        best, who, best_cpu = max(peers)
        for r in at_n:
            if str(r["simulator"]) in (OURS["default"], OURS["paper"]):
                rate = float(r["robot_steps_per_s"])
                lines.append(
                    f"| {n} | {r['simulator']} | {rate:,.0f} | {who} | {best:,.0f}"
                    f" | **{ratio(rate, best)}** | {ratio(best_cpu, _cpu(r))} |"
                )
    if not lines:
        return []
    return [
        "Headline: this project's rows against the fastest peer of the same run (whole"
        " user-facing step; pyrvo's bare `do_step` row left out):",
        "",
        "| n | this project | robot-steps/s | fastest peer | its robot-steps/s | ratio "
        "| ratio of CPU time per step |",
        "|---:|---|---:|---|---:|---:|---:|",
        *lines,
        "",
    ]


def markdown(rows: list[dict[str, object]], notes: list[str], context: list[str]) -> str:
    """The Markdown tables: speed (every row with this project's two rows divided by
    it), then safety over the run."""
    lines = [
        "# Peer comparison: robot-steps per second (one thread) and safety over the run",
        "",
        "Workload: `benchmarks/peers/workload.py`. Ratios divide robot-steps per second"
        " (above 1: formation-control is faster).",
        "",
        *headline(rows),
        "| n | simulator | version | timed steps | ms/step | CPU ms/step | robot-steps/s "
        "| ratio (default / peer) | (paper / peer) |",
        "|---:|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    sizes = sorted({int(r["n"]) for r in rows})
    for n in sizes:
        at_n = [r for r in rows if int(r["n"]) == n]
        mine = {r["simulator"]: float(r["robot_steps_per_s"]) for r in at_n}
        default = mine.get(OURS["default"], float("nan"))
        paper = mine.get(OURS["paper"], float("nan"))
        for r in at_n:
            rate = float(r["robot_steps_per_s"])
            lines.append(
                f"| {n} | {r['simulator']} | {r['version']} | {r.get('steps', '')} "
                f"| {float(r['ms_per_step']):.2f} | {_cpu_cell(r)} | {rate:,.0f} "
                f"| {ratio(default, rate)} | {ratio(paper, rate)} |"
            )
    lines += [
        "",
        "Safety over the whole run (every step, warm-up and timed included): robot pairs"
        " whose footprints overlapped or touched at some step, the pair-steps summed over"
        " steps, and the minimum clearance (negative: the deepest overlap). Disc: radius"
        f" {wl.RADIUS} m for everyone; square: this project's exact 0.30 x 0.30 m"
        " footprints. Arrived: robots within"
        f" {wl.GOAL_TOLERANCE} m of their goal (5 m away) at the last step; to go: the"
        " median distance left.",
        "",
        "| n | simulator | run steps | overlapping pairs (disc) | pair-steps (disc) "
        "| min clearance (disc), m | arrived | to go, m | overlapping pairs (square) "
        "| pair-steps (square) | min clearance (square), m |",
        "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for n in sizes:
        for r in rows:
            if int(r["n"]) != n or str(r["simulator"]).endswith("do_step"):
                continue
            keys = (*cs.SAFETY_COLUMNS, *cs.PROGRESS_COLUMNS, *SQUARE_COLUMNS)
            cells = [_cell(r, k) for k in keys]
            lines.append(f"| {n} | {r['simulator']} | " + " | ".join(cells) + " |")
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
    ap.add_argument(
        "--safety-steps",
        type=int,
        default=wl.SAFETY_STEPS,
        help="steps of the whole run over which the safety columns count (warm-up, timed,"
        f" then untimed; default {wl.SAFETY_STEPS}; 0: warm-up + timed only)",
    )
    ap.add_argument("--seed", type=int, default=wl.SEED)
    ap.add_argument("--peers-python", type=Path, default=Path("/tmp/venv-peers/bin/python"))
    ap.add_argument("--peers", default=",".join(PEERS), help="which peer runners to call")
    ap.add_argument("--timeout", type=float, default=3600.0, help="seconds per peer process")
    ap.add_argument("--results", type=Path, default=HERE / "results")
    args = ap.parse_args()
    sizes = [int(x) for x in args.n.split(",") if x.strip()]
    peer_steps = parse_steps_at(args.peer_steps_at)
    peers = [p for p in args.peers.split(",") if p]
    started = datetime.datetime.now().astimezone()
    load_before = os.getloadavg()
    keep_freed_memory()  # as the formation command does (control.heap)

    rows: list[dict[str, object]] = []
    notes: list[str] = []
    for n in sizes:
        run = max(args.warmup + args.steps, args.safety_steps)
        for name in OURS:
            got = time_ours(name, n, args.steps, args.warmup, run, args.seed)
            rows.append(dict(got, steps=args.steps))
        for peer in peers:
            if not args.peers_python.exists():
                note = f"{peer}: no peers interpreter at {args.peers_python} (see README.md)"
                if note not in notes:
                    notes.append(note)
                continue
            steps = peer_steps.get(n, args.steps)
            t0 = time.perf_counter()
            got, note = run_peer(
                peer, args.peers_python, n, steps, args.warmup, run, args.seed, args.timeout
            )
            wl.report(f"{peer}: n={n} took {time.perf_counter() - t0:.0f} s")
            rows += [dict(r, steps=steps) for r in got]
            if note and note not in notes:
                notes.append(note)

    args.results.mkdir(parents=True, exist_ok=True)
    wl.write_rows(args.results / "peers.csv", rows)
    peers_version = ""
    if args.peers_python.exists():
        peers_version = subprocess.run(
            [str(args.peers_python), "--version"], capture_output=True, text=True, check=False
        ).stdout.strip()
    context = [
        f"machine: {describe_machine()}",
        f"{started:%Y-%m-%d %H:%M %Z}, {platform.machine()}, {os.cpu_count()} cores, "
        f"{platform.python_implementation()} {platform.python_version()} (this project)"
        + (f", {peers_version} (peers)" if peers_version else ""),
        f"numpy {np.__version__}; one thread ({', '.join(f'{v}=1' for v in THREAD_VARS)})",
        f"load average before {load_before[0]:.2f}, after {os.getloadavg()[0]:.2f}"
        " (other work on the machine inflates every figure)",
        f"`{' '.join([os.path.relpath(sys.executable), *sys.argv])}`",
        f"median of the timed steps (wall time; CPU: the process's CPU time) after"
        f" {args.warmup} warm-up steps; safety over"
        f" max(warm-up + timed, {args.safety_steps}) steps",
    ]
    text = markdown(rows, notes, context)
    (args.results / "peers.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
