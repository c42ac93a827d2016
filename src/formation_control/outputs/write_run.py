"""One run from set-up to files: simulate, score, write.

The single path behind ``formation run FILE``, ``formation reproduce`` and (from a
recorded run, :func:`write_run`) ``formation launch``: the same
summary.json (:func:`formation_control.sim.metrics.summarize`), tables and figures
(:func:`formation_control.outputs.run_files.write_outputs`), plus ``trajectory.parquet``
(:mod:`formation_control.outputs.parquet_table`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from formation_control.model import ControllerParams
from formation_control.sim.setup import Setup
from formation_control.sim.simulator import SimResult


class Reporter(Protocol):
    """Progress of a run: ``begin()``, then ``reporter(k, steps)`` after each tick, then
    ``finish()`` once the simulation is over (before the files are written)."""

    def begin(self) -> None: ...

    def __call__(self, k: int, steps: int) -> None: ...

    def finish(self) -> None: ...


@dataclass(frozen=True)
class Outputs:
    """Which files to write besides summary.json (the scenario's ``outputs:``)."""

    table: bool = True
    plots: bool = True
    arrays: bool = True
    parquet: bool | None = None  # None: when pyarrow is installed (parquet_table.available())


@dataclass(frozen=True)
class Run:
    """A finished run: what was simulated, its result, its summary and the files written."""

    setup: Setup
    params: ControllerParams
    seed: int
    result: SimResult
    summary: dict[str, Any]
    files: list[Path] = field(default_factory=list)


def simulate_and_write(
    setup: Setup,
    params: ControllerParams,
    seed: int,
    outdir: str | Path,
    *,
    controller: str,
    outputs: Outputs | None = None,
    progress: Reporter | None = None,
) -> Run:
    """Simulate ``setup`` with ``params`` and ``seed`` and write its outputs into ``outdir``.

    ``controller`` is the preset name recorded in summary.json; ``progress`` sees the
    simulation (see :class:`Reporter`).  OSError from writing propagates.
    """
    from formation_control.sim.simulator import simulate

    if progress is not None:
        progress.begin()
    try:
        result = simulate(setup, params, seed, progress=progress)
    finally:
        if progress is not None:
            progress.finish()
    return write_run(setup, params, seed, result, outdir, controller=controller, outputs=outputs)


def write_run(
    setup: Setup,
    params: ControllerParams,
    seed: int,
    result: SimResult,
    outdir: str | Path,
    *,
    controller: str,
    outputs: Outputs | None = None,
) -> Run:
    """Score ``result`` (a run of ``setup``, simulated or recorded) and write its outputs
    into ``outdir``. OSError from writing propagates."""
    from formation_control.outputs import parquet_table, run_files
    from formation_control.sim import metrics

    want = outputs or Outputs()
    summary = metrics.summarize(result, setup, setup.name, controller, seed)
    rows = metrics.table1(result.error, result.t, setup.table_times, setup.paper_table)
    out = Path(outdir)
    files = run_files.write_outputs(
        out, setup, result, summary, rows, tables=want.table, arrays=want.arrays, plots=want.plots
    )
    if want.parquet or (want.parquet is None and parquet_table.available()):
        files.append(parquet_table.write_parquet(out / "trajectory.parquet", result))
    return Run(setup, params, seed, result, summary, files)
