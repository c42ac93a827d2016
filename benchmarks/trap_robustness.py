"""Do the default's trap success rates hang on the exact trajectories they were tuned on?

    python benchmarks/trap_robustness.py run VARIANT [--trials 0:50] [--jobs 2] --out DIR
    python benchmarks/trap_robustness.py report DIR > docs/benchmarks/trap_robustness.md

``run`` simulates every trap scenario with the ``default`` controller under one
variant and writes ``DIR/VARIANT.csv`` (the columns of the trap benchmark's
results.csv):

``base``
    the trials exactly as ``formation bench traps`` runs them;
``nudge``
    every start moved a further 1 mm in a random direction
    (:func:`formation_control.scenario.jitter.nudge`);
``generic``
    numba compiled for a generic x86-64 CPU (``NUMBA_CPU_NAME=generic``) and numpy's
    AVX2 / AVX-512 loops switched off (``NPY_DISABLE_CPU_FEATURES``), so the last bits
    of the arithmetic round as on an older CPU (the script re-executes itself with those
    variables set).

The trajectories are chaotic, so single trials flip; ``report`` says, per family,
whether each variant's success rate stays inside the 95 % Wilson interval of ``base``
and how many trials changed outcome. Make targets: ``bench-robustness`` (trials 0-49).
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

GENERIC_ENV = {
    "NUMBA_CPU_NAME": "generic",
    "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR",
}
NUDGE_M = 0.001
VARIANTS = ("base", "nudge", "generic")


def _trial(args: tuple[str, str, int, float]) -> dict:
    from formation_control.bench import controllers as registry
    from formation_control.scenario import trap_families as traps
    from formation_control.sim.simulator import simulate

    family, scenario, trial, nudge = args
    setup, params = traps.trial_setup(scenario, trial, nudge=nudge)
    cparams, controller = registry.make("default", setup, params)
    start = time.perf_counter()
    result = simulate(setup, cparams, seed=trial, controller=controller)
    out = traps.evaluate(setup, result)
    return {
        "family": family,
        "scenario": scenario,
        "trial": trial,
        "success": int(out.success),
        "collision": int(out.collision),
        "min_clearance_m": f"{out.min_clearance_m:.4f}",
        "wall_s": f"{time.perf_counter() - start:.2f}",
    }


def run(variant: str, trials: range, jobs: int, out: Path) -> None:
    if variant == "generic" and any(os.environ.get(k) != v for k, v in GENERIC_ENV.items()):
        os.execve(sys.executable, [sys.executable, *sys.argv], {**os.environ, **GENERIC_ENV})
    from formation_control.bench.machine import describe_machine
    from formation_control.scenario import trap_families as traps

    nudge = NUDGE_M if variant == "nudge" else 0.0
    jobs_list = [
        (fam, sc, k, nudge) for fam, scs in traps.FAMILIES.items() for sc in scs for k in trials
    ]
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{variant}.csv"
    start = time.perf_counter()
    with ProcessPoolExecutor(jobs, mp_context=get_context("spawn")) as pool:
        rows = list(pool.map(_trial, jobs_list, chunksize=4))
    wall = time.perf_counter() - start
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (out / f"{variant}.txt").write_text(
        f"{variant}: {len(rows)} trials in {wall:.0f} s wall on {jobs} processes; "
        f"{describe_machine()}; NUMBA_CPU_NAME={os.environ.get('NUMBA_CPU_NAME', '')!r}\n"
    )
    print(f"{path}: {len(rows)} trials, {wall:.0f} s", file=sys.stderr)


def report(out: Path) -> None:
    from formation_control.sweep.stats import wilson

    tables = {}
    for v in VARIANTS:
        p = out / f"{v}.csv"
        if p.exists():
            with p.open() as fh:
                tables[v] = {(r["scenario"], int(r["trial"])): r for r in csv.DictReader(fh)}
    if "base" not in tables:
        raise SystemExit(f"{out}/base.csv: missing (run the base variant first)")
    base = tables["base"]
    trials = sorted({k for _, k in base})
    print("# Trap success rates under small perturbations (default controller)\n")
    print(
        f"Trials {trials[0]}-{trials[-1]} of every trap scenario, by "
        "`make bench-robustness` (`benchmarks/trap_robustness.py`). Variants: `nudge` "
        f"moves every start a further {NUDGE_M * 1000:.0f} mm; `generic` compiles numba for "
        "a generic x86-64 CPU and switches off numpy's AVX2/AVX-512 loops. A rate "
        "'holds' when it lies inside the 95 % Wilson interval of `base`; 'flipped' "
        "counts trials whose success changed.\n"
    )
    for v in VARIANTS:
        note = out / f"{v}.txt"
        if note.exists():
            print(f"- {note.read_text().strip()}")
    others = [v for v in VARIANTS if v != "base" and v in tables]
    head = " | ".join(f"{v} % (flipped, holds)" for v in others)
    print(f"\n| family | trials | base % [95 % CI] | {head} | collisions (all variants) |")
    print("|---|---:|---:|" + "---:|" * len(others) + "---:|")
    families = list(dict.fromkeys(r["family"] for r in base.values()))
    for fam in families:
        keys = [k for k, r in base.items() if r["family"] == fam]
        n = len(keys)
        k_base = sum(int(base[k]["success"]) for k in keys)
        lo, hi = wilson(k_base, n)
        cells = []
        collisions = sum(int(base[k]["collision"]) for k in keys)
        for v in others:
            rows = tables[v]
            have = [k for k in keys if k in rows]
            ok = sum(int(rows[k]["success"]) for k in have)
            flipped = sum(int(rows[k]["success"]) != int(base[k]["success"]) for k in have)
            collisions += sum(int(rows[k]["collision"]) for k in have)
            rate = 100.0 * ok / len(have) if have else float("nan")
            holds = "yes" if lo - 1e-6 <= rate <= hi + 1e-6 else "no"  # printed bounds are rounded
            cells.append(f"{rate:.0f} ({flipped}, {holds})")
        print(
            f"| {fam} | {n} | {100.0 * k_base / n:.0f} [{lo:.0f}-{hi:.0f}] | "
            + " | ".join(cells)
            + f" | {collisions} |"
        )


def _range(text: str) -> range:
    a, _, b = text.partition(":")
    return range(int(a), int(b)) if b else range(int(a))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("variant", choices=VARIANTS)
    r.add_argument("--trials", type=_range, default=range(50), metavar="A:B")
    r.add_argument("--jobs", type=int, default=2)
    r.add_argument("--out", type=Path, required=True)
    p = sub.add_parser("report")
    p.add_argument("out", type=Path)
    args = ap.parse_args()
    if args.cmd == "run":
        run(args.variant, args.trials, args.jobs, args.out)
    else:
        report(args.out)


if __name__ == "__main__":
    main()
