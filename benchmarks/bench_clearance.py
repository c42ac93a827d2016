"""Cost of one ``geometry.polygon_distance`` / ``geometry.clearance`` call (not a unit test).

Run: ``.venv/bin/python benchmarks/bench_clearance.py [--k 5,50,500] [--repeat 7]``.
Rows pair rotated 0.30 m x 0.30 m robot footprints (4 vertices) with other footprints,
circles, walls and 6-gons (padded to 6 vertices), half of them overlapping.  Prints the
first-call time (importing the compiled kernels: compiled, or loaded from numba's on-disk
cache) and the median microseconds per call for the numpy reference
(``polygon_distance_numpy``) and the compiled kernel, and the speed-up.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from functools import partial

import numpy as np

from formation_control import geometry


def rows(k: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``k`` row pairs: a (k, 4, 2) footprints, b (k, 6, 2) mixed obstacles/footprints, m."""
    rng = np.random.default_rng(seed)
    a = geometry.rect_vertices(rng.uniform(-1, 1, (k, 2)), rng.uniform(-np.pi, np.pi, k), 0.3, 0.3)
    centres = a.mean(axis=1) + rng.uniform(-0.5, 0.5, (k, 2))
    parts = [
        geometry.Shapes(
            geometry.rect_vertices(centres[i : i + 1], rng.uniform(-np.pi, np.pi, 1), 0.3, 0.3),
            np.zeros(1),
            ("rectangle",),
        )
        if i % 4 == 0
        else geometry.circle(centres[i], 0.2)
        if i % 4 == 1
        else geometry.wall(centres[i] - 0.5, centres[i] + 0.5, 0.1)
        if i % 4 == 2
        else geometry.polygon(centres[i] + 0.2 * _hexagon())
        for i in range(k)
    ]
    return a, geometry.concat(*parts).vertices


def _hexagon() -> np.ndarray:
    t = np.arange(6) * np.pi / 3
    return np.stack([np.cos(t), np.sin(t)], axis=1)


def per_call_us(fn: Callable[[], object], repeat: int) -> float:
    """Median over ``repeat`` batches of the microseconds per call (batches of >= 20 ms)."""
    number = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        dt = time.perf_counter() - t0
        if dt >= 0.02:
            break
        number *= 2
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return float(np.median(times)) * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--k", default="5,50,500", help="comma-separated row counts")
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    a1, b1 = rows(1)
    t0 = time.perf_counter()
    geometry.polygon_distance(a1, b1)
    print(f"first call (import + compile or cache load): {time.perf_counter() - t0:.3f} s")
    print(f"{'K':>6} {'function':>17} {'numpy us':>10} {'compiled us':>12} {'speed-up':>9}")
    for k in (int(x) for x in args.k.split(",")):
        a, b = rows(k)
        r = np.full(k, 0.05)
        ref = geometry.polygon_distance_numpy(a, b)
        got = geometry.polygon_distance(a, b)
        assert all(np.array_equal(x, y) for x, y in zip(ref, got, strict=True))
        cases = [
            (
                "polygon_distance",
                partial(geometry.polygon_distance_numpy, a, b),
                partial(geometry.polygon_distance, a, b),
            ),
            (
                "clearance",
                partial(_clearance_numpy, a, r, b, r),
                partial(geometry.clearance, a, r, b, r),
            ),
        ]
        for name, ref_fn, fast_fn in cases:
            t_ref = per_call_us(ref_fn, args.repeat)
            t_fast = per_call_us(fast_fn, args.repeat)
            print(f"{k:>6} {name:>17} {t_ref:>10.1f} {t_fast:>12.1f} {t_ref / t_fast:>8.1f}x")


def _clearance_numpy(
    a: np.ndarray, ra: np.ndarray, b: np.ndarray, rb: np.ndarray
) -> tuple[np.ndarray, ...]:
    """``geometry.clearance`` as it was before the kernel: numpy distance, then radii."""
    dist, ca, cb, normal = geometry.polygon_distance_numpy(a, b)
    return dist - ra - rb, normal, ca - ra[:, None] * normal, cb + rb[:, None] * normal


if __name__ == "__main__":
    main()
