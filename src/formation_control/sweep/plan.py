"""A sweep's plan: scenarios x design points x seeds, cut into tasks, and its fingerprint.

The trials are every (scenario, point, seed).  A task holds up to ``batch`` seeds of one
scenario at one point; the tasks are ordered seed-batch first (the first batch of
seeds of every scenario and point, then the second, ...), so a sweep stopped early
holds a balanced sample.  The cut depends only on the design, never on the number of
workers, so a sweep can be resumed on another cluster.

:meth:`Plan.design` is everything that determines the results (the scenarios' texts
by their sha256, the parameters, the design and its seed, the seeds, the batch size,
the fixed changes); :meth:`Plan.fingerprint` hashes it, and ``--resume`` refuses an
output directory whose manifest has another fingerprint.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Any

from formation_control.sweep.design import Param, points
from formation_control.sweep.sources import ScenarioSource
from formation_control.sweep.trial import TaskSpec

__all__ = ["DEFAULT_BATCH", "Plan", "make_plan"]

DEFAULT_BATCH = 10


@dataclass(frozen=True)
class Plan:
    """What a sweep runs (see the module docstring)."""

    sources: tuple[ScenarioSource, ...]
    params: tuple[Param, ...]
    design_name: str
    samples: int | None
    design_seed: int
    seeds: range
    batch: int
    fixed: tuple[tuple[str, Any], ...] = ()
    points: tuple[dict[str, Any], ...] = field(default=())

    @property
    def keys(self) -> list[str]:
        return [p.key for p in self.params]

    @property
    def trials(self) -> int:
        return len(self.sources) * len(self.points) * len(self.seeds)

    def tasks(self) -> list[TaskSpec]:
        """Every task, seed-batch first (see the module docstring)."""
        seeds = list(self.seeds)
        chunks = [tuple(seeds[k : k + self.batch]) for k in range(0, len(seeds), self.batch)]
        out: list[TaskSpec] = []
        for chunk in chunks:
            for src in self.sources:
                for i, point in enumerate(self.points):
                    changes = (*self.fixed, *point.items())
                    out.append(
                        TaskSpec(len(out), src.label, src.family, src.text, i, changes, chunk)
                    )
        return out

    def design(self) -> dict[str, Any]:
        """JSON-ready record of everything that determines the results."""
        return {
            "scenarios": [
                {"label": s.label, "family": s.family, "sha256": s.digest} for s in self.sources
            ],
            "params": [{"key": p.key, "spec": p.spec} for p in self.params],
            "design": self.design_name,
            "samples": self.samples,
            "design_seed": self.design_seed,
            "seeds": [self.seeds.start, self.seeds.stop],
            "batch": self.batch,
            "set": [[k, v] for k, v in self.fixed],
            "points": [dict(p) for p in self.points],
        }

    def fingerprint(self) -> str:
        text = json.dumps(self.design(), sort_keys=True, default=str)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()


def make_plan(
    sources: list[ScenarioSource],
    params: list[Param],
    seeds: range,
    design: str = "grid",
    samples: int | None = None,
    design_seed: int = 0,
    batch: int = DEFAULT_BATCH,
    fixed: dict[str, Any] | None = None,
) -> Plan:
    """The plan of a sweep; ValueError (one line) on an empty scenario list, a bad seed
    range, a batch < 1, a key both swept and fixed, or a bad design (see
    :func:`.design.points`)."""
    if not sources:
        raise ValueError("expected at least one scenario")
    if len(seeds) < 1 or seeds.start < 0 or seeds.step != 1:
        raise ValueError(f"--seeds: expected N >= 1 or A:B with 0 <= A < B, got {seeds}")
    if batch < 1:
        raise ValueError(f"--batch: expected >= 1, got {batch}")
    fixed = dict(fixed or {})
    both = [p.key for p in params if p.key in fixed]
    if both:
        raise ValueError(f"{both[0]}: given both as --param and as --set")
    pts = points(list(params), design, samples, design_seed)
    return Plan(
        tuple(sources),
        tuple(params),
        design,
        samples if design != "grid" else None,
        design_seed,
        seeds,
        batch,
        tuple(fixed.items()),
        tuple(pts),
    )


FULL_CHECK_LIMIT = 400
"""Up to this many (scenario, point) pairs every pair is checked before a sweep runs;
above it, each scenario with each value of each parameter alone, and the first point."""


def problems(plan: Plan, limit: int = FULL_CHECK_LIMIT) -> list[str]:
    """Every distinct problem of the plan's changed scenarios, one line each in the form
    of ``formation validate`` (``FILE:LINE: key.path: expected ..., got ...``); [] when
    every scenario builds at every point (see :data:`FULL_CHECK_LIMIT`)."""
    from formation_control.scenario.overrides import check_changed

    fixed = dict(plan.fixed)
    if len(plan.sources) * len(plan.points) <= limit:
        changes = [dict(p) for p in plan.points]
    else:
        alone = {(k, repr(v)): {k: v} for p in plan.points for k, v in p.items()}
        changes = [dict(plan.points[0]), *alone.values()]
    out: dict[str, None] = {}
    for src in plan.sources:
        for change in changes:
            for problem in check_changed(src.text, {**fixed, **change}, src.label):
                out.setdefault(problem.format())
    return list(out)
