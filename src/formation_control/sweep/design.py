"""What a sweep varies: parameters (``KEY=SPEC``) and the design that picks their points.

A parameter is a scenario key path and a SPEC:

``a,b,c``
    these values (YAML scalars: ``0``, ``0.5``, ``true``, ``paper``);
``A:B:N``
    N values evenly spaced from A to B, both included (integers when A, B and the step
    are integers);
``A:B``
    a continuous range, for the ``random`` and ``lhs`` designs only.

Designs (:func:`points`):

``grid``
    every combination, the first parameter varying slowest;
``random``
    ``samples`` points, each parameter drawn independently (uniform in a range, a value
    of a list picked with equal probability) from ``numpy.random.default_rng(seed)``;
``lhs``
    ``samples`` points of a Latin hypercube (``scipy.stats.qmc.LatinHypercube`` with
    ``seed``): each parameter's range, or its list's values, split into ``samples``
    equal strata, one point in each.

Drawn values are rounded to 6 significant digits, so the value in the results is the
value the scenario ran with.  All values of a parameter share one type (int, float,
bool or str) so that every result file has the same columns.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

__all__ = ["DESIGNS", "Param", "parse_param", "parse_value", "points"]

DESIGNS = ("grid", "random", "lhs")


@dataclass(frozen=True)
class Param:
    """One swept key: its listed ``values``, or the continuous range ``low``..``high``."""

    key: str
    spec: str
    values: tuple[Any, ...] | None = None
    low: float | None = None
    high: float | None = None

    @property
    def continuous(self) -> bool:
        return self.values is None


def parse_value(text: str) -> Any:
    """A YAML scalar (``1`` -> 1, ``0.5``, ``true``, ``[1, 2]``, ``paper``)."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def _number(text: str, what: str) -> float | int:
    value = parse_value(text)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{what}: expected a number, got {text!r}")
    return value


def parse_param(text: str) -> Param:
    """``KEY=SPEC`` (see the module docstring); ValueError with a one-line reason."""
    key, eq, spec = text.partition("=")
    key, spec = key.strip(), spec.strip()
    if not eq or not key or not spec:
        raise ValueError(
            f"--param: expected KEY=SPEC (e.g. controller.conflict.kp=0,1,2), got {text!r}"
        )
    where = f"--param {key}"
    if ":" in spec and "," not in spec and not spec.startswith(("[", "{", "'", '"')):
        parts = spec.split(":")
        if len(parts) not in (2, 3):
            raise ValueError(f"{where}: expected A:B or A:B:N, got {spec!r}")
        lo, hi = _number(parts[0], where), _number(parts[1], where)
        if not lo < hi:
            raise ValueError(f"{where}: expected A < B in A:B, got {spec!r}")
        if len(parts) == 2:
            return Param(key, spec, low=float(lo), high=float(hi))
        n = _number(parts[2], where)
        if not isinstance(n, int) or n < 2:
            raise ValueError(f"{where}: expected a count N >= 2 in A:B:N, got {parts[2]!r}")
        return Param(key, spec, values=_linspace(lo, hi, n))
    values = tuple(parse_value(t.strip()) for t in spec.split(","))
    if any(isinstance(v, str) and not v for v in values) or len(set(map(repr, values))) < len(
        values
    ):
        raise ValueError(f"{where}: expected distinct comma-separated values, got {spec!r}")
    return Param(key, spec, values=_one_type(values))


def _linspace(lo: float, hi: float, n: int) -> tuple[Any, ...]:
    step = (hi - lo) / (n - 1)
    if isinstance(lo, int) and isinstance(hi, int) and float(step).is_integer():
        return tuple(int(lo + k * int(step)) for k in range(n))
    return tuple(_round(lo + k * step) for k in range(n))


def _round(x: float) -> float:
    return float(f"{float(x):.6g}")


def _one_type(values: tuple[Any, ...]) -> tuple[Any, ...]:
    """Numbers mixing int and float become floats; anything else mixed becomes text."""
    kinds = {type(v) for v in values}
    if len(kinds) <= 1:
        return values
    if kinds <= {int, float}:
        return tuple(float(v) for v in values)
    return tuple(v if isinstance(v, str) else yaml.safe_dump(v).strip() for v in values)


def points(
    params: list[Param], design: str = "grid", samples: int | None = None, seed: int = 0
) -> list[dict[str, Any]]:
    """The design's points, each ``{key: value}`` in the order of ``params``.

    ValueError (one line) on an unknown design, a continuous range in a grid, a missing
    or non-positive ``samples`` for random/lhs, or a key given twice."""
    keys = [p.key for p in params]
    if len(set(keys)) < len(keys):
        twice = next(k for k in keys if keys.count(k) > 1)
        raise ValueError(f"--param {twice}: given twice")
    if design not in DESIGNS:
        raise ValueError(f"--design: expected one of {', '.join(DESIGNS)}, got {design!r}")
    if design == "grid":
        cont = [p for p in params if p.continuous]
        if cont:
            raise ValueError(
                f"--param {cont[0].key}={cont[0].spec}: a grid needs values or A:B:N "
                "(a continuous range A:B is for --design random or lhs)"
            )
        combos = itertools.product(*(p.values or () for p in params))
        return [dict(zip(keys, c, strict=True)) for c in combos]
    if samples is None or samples < 1:
        raise ValueError(f"--design {design}: expected --samples N >= 1")
    if not params:
        return [{}]
    if design == "random":
        rng = np.random.default_rng(seed)
        u = rng.random((samples, len(params)))
    else:
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=len(params), seed=np.random.default_rng(seed)).random(samples)
    return [
        {p.key: _from_unit(p, float(u[i, j])) for j, p in enumerate(params)} for i in range(samples)
    ]


def _from_unit(p: Param, u: float) -> Any:
    """The parameter's value at ``u`` in [0, 1): a point of its range or one of its values
    (stratum ``floor(u * len)``)."""
    if p.values is not None:
        return p.values[min(int(u * len(p.values)), len(p.values) - 1)]
    assert p.low is not None and p.high is not None
    return _round(p.low + u * (p.high - p.low))
