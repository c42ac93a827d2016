"""The ``crossing`` scenarios: formations of 3-5 robots in four streams crossing a square
with obstacles in it (the built-ins ``crossing`` with 10,000 robots and ``crossing_400``).

Layout (m, s; :func:`crossing_scenario`):

* **lanes**: ``m`` horizontal and ``m`` vertical lanes, :data:`PITCH` apart, cover the
  square ``[-m P / 2, m P / 2]^2``. Horizontal lanes alternate west-to-east and
  east-to-west (from the south), vertical lanes south-to-north and north-to-south (from
  the west): four streams, neighbouring lanes opposed, each lane one way.
* **formations**: along each horizontal lane a formation starts midway between two
  vertical lanes, every :data:`PITCH`; along each vertical lane at every crossing with a
  horizontal lane. Each start is moved along its lane by up to :data:`SHIFT` (seeded),
  so the crossings are not timed: some formations reach a crossing together. Sizes cycle
  3, 4, 5, 4 (a triangle, a square, a ring of five: neighbouring slots 0.5 m apart) until ``n``
  robots are placed; starts whose formation would come within :data:`KEEP` of an
  obstacle, at the start or the goal, stay empty.
* **leaders**: every leader drives :data:`TRAVEL` straight along its lane at
  :data:`SPEED` (ramps of :data:`ACCEL`), all starting at once; the duration is twice
  that straight-line travel time.
* **obstacles**: :data:`OBSTACLES` discs and rectangles (seeded), on lanes in the middle
  half of the square, so the formations of those lanes must leave them to pass.

A formation arrives when every robot ends within 0.05 m of its slot (summary.json's
``arrived_share``). The obstacle count is what the validation limits allow at 10,000
robots over this duration (robots x obstacles x samples of the summary's clearances).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from formation_control import geometry

__all__ = ["crossing_scenario", "crossing_text"]

PITCH = 3.0  # m between neighbouring lanes, and between formations along a lane
SHIFT = 0.2  # m, largest seeded shift of a start along its lane
TRAVEL = 6.0  # m each leader drives
SPEED = 0.3  # m/s, leader cruise speed
ACCEL = 0.3  # m/s^2, leader ramps
SIDE = 0.5  # m between neighbouring slots of a formation
SIZES = (3, 4, 5, 4)  # robots per formation, cycled
OBSTACLES = 8
KEEP = 0.3  # m kept between an obstacle and a formation's circle at its start and goal
DT = 0.05


def _formation(size: int) -> dict[str, Any]:
    if size == 3:
        return {"type": "triangle", "side": SIDE}
    radius = round(SIDE / (2.0 * math.sin(math.pi / size)), 4)
    return {"type": "circle", "radius": radius}


def _reach(size: int) -> float:
    """Radius (m) of a circle about the leader holding a formation of ``size`` robots and
    their bodies (0.30 m squares)."""
    slots = SIDE / math.sqrt(3.0) if size == 3 else SIDE / (2.0 * math.sin(math.pi / size))
    return slots + 0.5 * math.hypot(0.30, 0.30)


def travel_time() -> float:
    """Time a leader needs for :data:`TRAVEL` (trapezoid profile), s."""
    ramp = SPEED / ACCEL
    return 2.0 * ramp + (TRAVEL - ACCEL * ramp**2) / SPEED


def _obstacles(half: float, rng: np.random.Generator) -> list[dict[str, Any]]:
    """Discs (radius 0.4-0.7 m) and rectangles (0.6-1.4 m sides) centred on lanes, in the
    middle half of the square, at least 2 m apart."""
    out: list[dict[str, Any]] = []
    centres: list[tuple[float, float]] = []
    lanes = np.arange(-half + 0.5 * PITCH, half, PITCH)
    inner = lanes[np.abs(lanes) <= 0.5 * half]
    for _ in range(10_000):
        if len(out) == OBSTACLES:
            break
        on = float(rng.choice(inner))
        along = round(float(rng.uniform(-0.5 * half, 0.5 * half)), 3)
        c = [along, on] if rng.uniform() < 0.5 else [on, along]
        if any(math.dist(c, o) < 2.0 + 2.0 * 1.0 for o in centres):
            continue
        if rng.uniform() < 0.5:
            out.append(
                {"type": "circle", "center": c, "radius": round(float(rng.uniform(0.4, 0.7)), 3)}
            )
        else:
            out.append(
                {
                    "type": "rectangle",
                    "center": c,
                    "length": round(float(rng.uniform(0.6, 1.4)), 3),
                    "width": round(float(rng.uniform(0.6, 1.4)), 3),
                    "angle_deg": round(float(rng.uniform(-90.0, 90.0)), 1),
                }
            )
        centres.append((c[0], c[1]))
    return out


def _shapes(entries: list[dict[str, Any]]) -> geometry.Shapes:
    parts = []
    for e in entries:
        if e["type"] == "circle":
            parts.append(geometry.circle(e["center"], e["radius"]))
        else:
            ang = math.radians(e["angle_deg"])
            parts.append(geometry.rectangle(e["center"], e["length"], e["width"], ang))
    return geometry.concat(*parts)


def crossing_scenario(n: int, seed: int = 0) -> dict[str, Any]:
    """The ``crossing`` scenario of ``n`` robots (a multiple of 16, >= 32) as a mapping
    of scenario keys (see the module docstring); ``seed`` draws the shifts and obstacles.
    """
    if n < 32 or n % 16:
        raise ValueError(f"expected a robot count that is a multiple of 16, >= 32, got {n}")
    rng = np.random.default_rng(seed)
    formations = n // 4
    m = math.ceil(math.sqrt(0.5 * formations * 1.2))  # lanes per direction, 20 % spare
    half = 0.5 * m * PITCH
    obstacles = _obstacles(half, rng)
    shapes = _shapes(obstacles)
    lanes = -half + (np.arange(m) + 0.5) * PITCH
    stops = -half + np.arange(m) * PITCH  # row starts: midway between vertical lanes
    starts = []  # (x, y, heading in degrees)
    for j in range(m):
        for i in range(m):
            starts.append((float(stops[i]), float(lanes[j]), 0.0 if j % 2 == 0 else 180.0))
            starts.append((float(lanes[i]), float(lanes[j]), 90.0 if i % 2 == 0 else -90.0))
    order = rng.permutation(len(starts))  # which starts fill first: spread over the square
    groups: list[dict[str, Any]] = []
    placed = 0
    for k in order:
        if placed == n:
            break
        x, y, deg = starts[k]
        size = SIZES[len(groups) % len(SIZES)]
        h = math.radians(deg)
        ux, uy = round(math.cos(h)), round(math.sin(h))
        s = float(rng.uniform(-SHIFT, SHIFT))
        a = [round(x + s * ux, 4) + 0.0, round(y + s * uy, 4) + 0.0]
        b = [round(a[0] + TRAVEL * ux, 4) + 0.0, round(a[1] + TRAVEL * uy, 4) + 0.0]
        if len(shapes):
            ends = geometry.concat(
                geometry.circle(a, _reach(size)), geometry.circle(b, _reach(size))
            )
            i2, k2 = np.meshgrid(np.arange(2), np.arange(len(shapes)), indexing="ij")
            clear = geometry.pairwise_clearance(ends, shapes, i2.ravel(), k2.ravel())[0]
            if np.min(clear) < KEEP:
                continue
        groups.append(
            {
                "count": size,
                "formation": _formation(size),
                "leader": {
                    "type": "waypoints",
                    "waypoints": [a, b],
                    "speed": SPEED,
                    "accel": ACCEL,
                },
            }
        )
        placed += size
    if placed != n:
        raise ValueError(f"crossing: room for {placed} robots only, expected {n}")
    first = groups[0]
    return {
        "name": "crossing" if n == 10_000 else f"crossing_{n}",
        "description": f"{n} robots in formations of 3-5, four streams crossing a "
        f"{2 * half:g} m square with {len(obstacles)} obstacles",
        "robots": {"count": n, "footprint": {"type": "rectangle", "length": 0.30, "width": 0.30}},
        "formation": first["formation"],
        "leader": first["leader"],
        "groups": groups[1:],
        "obstacles": obstacles,
        "controller": {"type": "default"},
        "noise": "platform",
        "duration": round(2.0 * travel_time(), 4),
        "dt": DT,
        "seed": 0,
        "metrics": {"arrival_tolerance": 0.05},
        "outputs": {"arrays": False, "parquet": False},
    }


def crossing_text(n: int, seed: int = 0) -> str:
    """The built-in file of :func:`crossing_scenario`: a comment header, then YAML with one
    line per formation."""
    import json

    data = crossing_scenario(n, seed)

    def flow(value: Any) -> str:
        return json.dumps(value, separators=(", ", ": "))

    lines = [
        f"# {data['description']}.",
        "# Generated by formation_control.scenario.crossing.crossing_text"
        f"({n}, seed={seed}); see that module for the layout.",
    ]
    for key, value in data.items():
        if key == "groups":
            lines.append("groups:")
            lines += [f"  - {flow(g)}" for g in value]
        elif key == "obstacles":
            lines.append("obstacles:")
            lines += [f"  - {flow(o)}" for o in value]
        else:
            lines.append(f"{key}: {flow(value)}")
    return "\n".join(lines) + "\n"
