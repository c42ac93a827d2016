"""Monte-Carlo trials and parameter sweeps on dask.distributed.

``formation sweep FILE... --param KEY=SPEC ...`` runs every scenario (:mod:`.sources`) at
every point of a design (:mod:`.design`) over a range of seeds, in tasks of a batch of
trials (:mod:`.plan`, :mod:`.trial`) on a dask cluster (:mod:`.engine`), writing one
Parquet file per finished task and a manifest (:mod:`.results`), then a summary and
plots (:mod:`.report`, :mod:`.plots`).  :func:`run_sweep` (:mod:`.runner`) is the entry
point.
"""

from formation_control.sweep.design import Param, parse_param, points
from formation_control.sweep.plan import Plan, make_plan, problems
from formation_control.sweep.runner import SweepRun, run_sweep
from formation_control.sweep.sources import ScenarioSource, resolve, resolve_all

__all__ = [
    "Param",
    "Plan",
    "ScenarioSource",
    "SweepRun",
    "make_plan",
    "parse_param",
    "points",
    "problems",
    "resolve",
    "resolve_all",
    "run_sweep",
]
