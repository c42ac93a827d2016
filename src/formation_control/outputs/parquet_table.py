"""A run as one tidy table: one row per robot per recorded tick, written as Parquet.

Columns (units in each Arrow field's metadata ``unit``):

=================================  =======  ===========================================
column                             unit     content
=================================  =======  ===========================================
t                                  s        sample time
robot                              1        robot index, 0-based (Table 1's E1 is 0)
x, y                               m        true body-centre position
theta                              rad      true heading
v, omega                           m/s,     executed linear speed and turn rate
                                   rad/s
wheel_left, wheel_right            m/s      commanded wheel speeds
slot_x, slot_y                     m        the robot's slot (virtual robot)
error                              m        tracking error ``||p - p*||``
f_<name>_x, f_<name>_y             N        force components: attraction, neighbour,
                                            obstacle, disturbance, feedback, total
=================================  =======  ===========================================

Rows are ordered by time, then robot: N * (T+1) rows.

Writing Parquet needs pyarrow, the optional ``parquet`` dependencies
(``pip install 'formation-control[parquet]'``): :func:`available` tells whether it is
installed, and :func:`write_parquet` without it raises :class:`ParquetUnavailable`
with that one line.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from formation_control.outputs import atomic
from formation_control.sim.simulator import SimResult

FORCES = ("attraction", "neighbour", "obstacle", "disturbance", "feedback", "total")

MISSING = (
    "trajectory.parquet needs the optional 'parquet' dependencies (pyarrow): "
    "pip install 'formation-control[parquet]'"
)


class ParquetUnavailable(ImportError):
    """pyarrow is not installed (the message says how to install it)."""


def available() -> bool:
    """Whether pyarrow (the ``parquet`` extra) is installed."""
    return importlib.util.find_spec("pyarrow") is not None


def columns(result: SimResult) -> dict[str, tuple[np.ndarray, str]]:
    """``{column: (values (N*(T+1),), unit)}`` of a run, in table order."""
    nt, n = result.theta.shape
    cols: dict[str, tuple[np.ndarray, str]] = {
        "t": (np.repeat(result.t, n), "s"),
        "robot": (np.tile(np.arange(n, dtype=np.int32), nt), "1"),
        "x": (result.xy[..., 0].ravel(), "m"),
        "y": (result.xy[..., 1].ravel(), "m"),
        "theta": (result.theta.ravel(), "rad"),
        "v": (result.v.ravel(), "m/s"),
        "omega": (result.omega.ravel(), "rad/s"),
        "wheel_left": (result.left.ravel(), "m/s"),
        "wheel_right": (result.right.ravel(), "m/s"),
        "slot_x": (result.slot_xy[..., 0].ravel(), "m"),
        "slot_y": (result.slot_xy[..., 1].ravel(), "m"),
        "error": (result.error.ravel(), "m"),
    }
    for name in FORCES:
        f = getattr(result, f"f_{name}")
        cols[f"f_{name}_x"] = (f[..., 0].ravel(), "N")
        cols[f"f_{name}_y"] = (f[..., 1].ravel(), "N")
    return cols


def write_parquet(path: str | Path, result: SimResult) -> Path:
    """Write the tidy table of ``result`` to ``path`` (Parquet, zstd); returns the path.
    :class:`ParquetUnavailable` without pyarrow."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ParquetUnavailable(MISSING) from None

    fields, arrays = [], []
    for name, (values, unit) in columns(result).items():
        arr = pa.array(values)
        fields.append(pa.field(name, arr.type, nullable=False, metadata={"unit": unit}))
        arrays.append(arr)
    table = pa.Table.from_arrays(arrays, schema=pa.schema(fields))
    out = Path(path)
    with atomic.replacing(out) as tmp:
        pq.write_table(table, tmp, compression="zstd")
    return out
