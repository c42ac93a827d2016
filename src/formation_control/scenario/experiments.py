"""The paper's two experiments, as the built-in scenario files that describe them.

``entity`` (Table 1, section 4.3; ``scenario/builtin/entity.yaml``): three robots in a
triangle of side 0.40 m (robots 1 and 2 in front at lateral +-0.20 m, robot 3 behind
on the axis, the leader at the triangle's centroid); the virtual leader starts from
rest at the origin and moves along +x at 0.10 m/s (reached after a 1 s ramp) for 80 s;
one 0.30 m (along the path) x 0.40 m (across) rectangle centred on the path at
x = 4.0 m; noise model ``platform``. The paper does not say where its obstacle
stood; ours blocks the path, a harder case than the paper's small errors suggest, so
Table 1's rows near the obstacle (40-60 s) are not comparable with the paper's, while
the rows before and after it are.

``simulation`` (Fig. 1, section 4.2; ``scenario/builtin/simulation.yaml``): five robots
in the quadrilateral formation (corners of a 0.80 m square plus its centre); the
leader drives 3 m along +x, turns left through a 1 m radius arc and drives 5 m along
+y at 0.12 m/s; a circular obstacle of radius 0.25 m stands on the second leg at
(3.0, 2.5); noise model ``ideal``.

Both go through the same path as any user's file (:func:`formation_control.scenario.load`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from formation_control.sim.setup import Setup


def _builtin(name: str) -> Setup:
    from formation_control.scenario import load_builtin

    return load_builtin(name)[1]


def entity() -> Setup:
    """The robot entity experiment of Table 1 (see the module docstring)."""
    return _builtin("entity")


def simulation() -> Setup:
    """The simulation experiment of Fig. 1 (see the module docstring)."""
    return _builtin("simulation")


EXPERIMENTS: dict[str, Callable[[], Setup]] = {"entity": entity, "simulation": simulation}


def __getattr__(name: str) -> Any:
    # PAPER_TABLE1: Table 1 of the paper, tracking error (mm) of robots 1-3 at
    # 10, 20, ..., 80 s; declared once, in entity.yaml (metrics.paper_table).
    if name == "PAPER_TABLE1":
        return entity().paper_table
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
