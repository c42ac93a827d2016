"""Comparing sweep result tables bit for bit (the wall time, the one column that is not
reproducible, left out)."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

NOT_REPRODUCIBLE = ("wall_s",)


def load(path) -> pa.Table:
    table = pq.read_table(path)
    return table.drop_columns([c for c in NOT_REPRODUCIBLE if c in table.column_names])


def differences(a: pa.Table, b: pa.Table) -> list[str]:
    """Columns where two tables differ (floats compared by their bits, so NaN == NaN
    and 0.0 != -0.0); [] when they are the same."""
    if a.schema != b.schema:
        return [f"schema: {a.schema} != {b.schema}"]
    if a.num_rows != b.num_rows:
        return [f"rows: {a.num_rows} != {b.num_rows}"]
    out = []
    for name in a.column_names:
        x, y = a[name], b[name]
        if pa.types.is_floating(x.type):
            xa = np.asarray(x.to_numpy(), dtype=np.float64).view(np.uint64)
            ya = np.asarray(y.to_numpy(), dtype=np.float64).view(np.uint64)
            if not np.array_equal(xa, ya):
                out.append(name)
        elif x.to_pylist() != y.to_pylist():
            out.append(name)
    return out
