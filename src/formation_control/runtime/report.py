"""The runtime's own figures of a launched run: message counts, command latency, ticks
missed (``runtime.json`` beside a launched run's summary.json)."""

from __future__ import annotations

import json
from typing import Any

import numpy as np


def latency_ms(robots: list[dict[str, Any]]) -> dict[str, float | int | None]:
    """p50 / p99 / max of the command latency over every robot, ms (stamp to receipt)."""
    lat = np.concatenate(
        [np.asarray(r.get("latency_s", []), dtype=float) for r in robots] or [np.zeros(0)]
    )
    if lat.size == 0:
        return {"count": 0, "p50": None, "p99": None, "max": None}
    p50, p99 = np.percentile(lat, [50, 99]) * 1e3
    return {
        "count": int(lat.size),
        "p50": round(float(p50), 3),
        "p99": round(float(p99), 3),
        "max": round(float(lat.max() * 1e3), 3),
    }


def runtime_summary(done: Any) -> str:
    """JSON text of a :class:`~formation_control.runtime.launch.Launched` run's figures."""
    robots, ctl = done.robots, done.controller
    totals: dict[str, int] = {}
    for r in robots:
        for key, val in r.get("commands", {}).items():
            totals[key] = totals.get(key, 0) + int(val)
    comp = np.asarray(ctl.get("compute_s", []), dtype=float)
    data = {
        "command_latency_ms": latency_ms(robots),
        "commands": totals,
        "states": ctl.get("states", {}),
        "controller_tick_ms": {
            "p50": round(float(np.percentile(comp, 50) * 1e3), 3) if comp.size else None,
            "max": round(float(comp.max() * 1e3), 3) if comp.size else None,
        },
        "missed_ticks": {
            "controller": ctl.get("missed_ticks"),
            "robots_max": max((int(r.get("missed_ticks", 0)) for r in robots), default=0),
        },
        "robots_reporting": sum(1 for r in robots if r),
        "ground_truth_samples_missing": done.truth_missing,
        "events_s": done.events,
    }
    return json.dumps(data, indent=2) + "\n"
