"""A sweep's output directory: one Parquet file per finished task, and the manifest.

``DIR/tasks/task-000042.parquet``
    the rows of task 42, one per trial: ``task``, ``scenario`` (its label), ``family``,
    ``point`` (index in the design), one column per swept key path, ``seed``, then the
    metrics of :data:`formation_control.sweep.trial.METRICS`.  Written to a temporary
    file in the same folder, flushed to disk, then renamed over the final name
    (``os.replace``, atomic on POSIX), so a file under its final name is always whole;
    a leftover ``.tmp`` file is from a write that was cut short and is ignored (and
    removed by the next run).
``DIR/manifest.json``
    the design (:meth:`Plan.design <formation_control.sweep.plan.Plan.design>`), its
    fingerprint, the task count and the code version (package version, ``git describe``
    of the source tree when it is a git checkout).

:func:`read_table` gathers the task files into one table sorted by scenario, point and
seed: the same table whatever the order the tasks finished in.
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from formation_control.sweep.plan import Plan
from formation_control.sweep.trial import METRICS, TaskSpec

__all__ = [
    "ManifestMismatch",
    "code_version",
    "done_tasks",
    "read_manifest",
    "read_table",
    "schema",
    "task_path",
    "write_manifest",
    "write_task",
]

TASKS = "tasks"
MANIFEST = "manifest.json"
FILE_MODE = 0o644  # what a plain open() would give (mkstemp's files are 0o600)
_ARROW = {"bool": pa.bool_(), "int": pa.int64(), "float": pa.float64(), "str": pa.string()}


class ManifestMismatch(ValueError):
    """``--resume`` on a directory holding another design's results."""


def schema(plan: Plan) -> pa.Schema:
    """The columns of every task file of ``plan``."""
    cols: list[tuple[str, pa.DataType]] = [
        ("task", pa.int64()),
        ("scenario", pa.string()),
        ("family", pa.string()),
        ("point", pa.int64()),
    ]
    for p in plan.params:
        vals = [pt[p.key] for pt in plan.points]
        if all(isinstance(v, bool) for v in vals):
            kind = pa.bool_()
        elif all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
            kind = pa.int64()
        elif all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals):
            kind = pa.float64()
        else:
            kind = pa.string()
        cols.append((p.key, kind))
    cols.append(("seed", pa.int64()))
    cols += [(name, _ARROW[kind]) for name, kind in METRICS.items()]
    return pa.schema(cols)


def task_path(out: Path, index: int) -> Path:
    return out / TASKS / f"task-{index:06d}.parquet"


def _value(v: Any, kind: pa.DataType) -> Any:
    if kind == pa.string() and not isinstance(v, str):
        return json.dumps(v)
    if kind == pa.float64():
        return float(v)
    return v


def task_table(plan: Plan, task: TaskSpec, rows: list[dict[str, Any]]) -> pa.Table:
    """The task's rows as a table of :func:`schema` columns."""
    sch = schema(plan)
    point = plan.points[task.point]
    data: dict[str, list[Any]] = {name: [] for name in sch.names}
    for row in rows:
        data["task"].append(task.index)
        data["scenario"].append(task.label)
        data["family"].append(task.family)
        data["point"].append(task.point)
        for key in plan.keys:
            data[key].append(_value(point[key], sch.field(key).type))
        data["seed"].append(row["seed"])
        for name in METRICS:
            data[name].append(row[name])
    return pa.table(data, schema=sch)


def write_atomic(path: Path, table: pa.Table) -> Path:
    """Write ``table`` as Parquet to ``path`` through a temporary file and a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, FILE_MODE)
        with os.fdopen(fd, "wb") as fh:
            pq.write_table(table, fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_task(out: Path, plan: Plan, task: TaskSpec, rows: list[dict[str, Any]]) -> Path:
    """Write one finished task's file (atomically); its path."""
    return write_atomic(task_path(out, task.index), task_table(plan, task, rows))


def done_tasks(out: Path) -> set[int]:
    """Indices of the tasks whose file exists (whole, by construction)."""
    folder = out / TASKS
    if not folder.is_dir():
        return set()
    found = set()
    for p in folder.glob("task-*.parquet"):
        stem = p.name.removeprefix("task-").removesuffix(".parquet")
        if stem.isdigit():
            found.add(int(stem))
    return found


def remove_partial(out: Path) -> int:
    """Delete leftover temporary files of cut-short writes; how many."""
    folder = out / TASKS
    if not folder.is_dir():
        return 0
    gone = 0
    for p in folder.glob("*.tmp"):
        p.unlink(missing_ok=True)
        gone += 1
    return gone


def clear_tasks(out: Path) -> None:
    """Delete every task file (a fresh sweep into a used directory)."""
    folder = out / TASKS
    if folder.is_dir():
        for p in folder.iterdir():
            if p.name.startswith("task-"):
                p.unlink()


def read_table(out: Path, plan: Plan | None = None, tasks: Iterable[int] | None = None) -> pa.Table:
    """Every finished task's rows in one table sorted by (scenario order, point, seed);
    ``tasks`` restricts it to those task indices."""
    files = sorted((out / TASKS).glob("task-*.parquet"))
    if tasks is not None:
        wanted = set(tasks)
        files = [f for f in files if int(f.stem.removeprefix("task-")) in wanted]
    if not files:
        if plan is None:
            raise FileNotFoundError(f"{out}: no finished task")
        return schema(plan).empty_table()
    table = pa.concat_tables([pq.read_table(f) for f in files])
    if plan is not None:
        order = {s.label: k for k, s in enumerate(plan.sources)}
        rank = pa.array([order.get(s, len(order)) for s in table["scenario"].to_pylist()])
        table = table.append_column("_order", rank)
        table = table.sort_by(
            [("_order", "ascending"), ("point", "ascending"), ("seed", "ascending")]
        )
        return table.drop_columns(["_order"])
    return table.sort_by([("scenario", "ascending"), ("point", "ascending"), ("seed", "ascending")])


def code_version() -> dict[str, str]:
    """``{"package": "0.1.0", "git": "v0.1-12-gabc1234-dirty"}`` (git only in a checkout)."""
    from formation_control import __version__

    out = {"package": __version__}
    here = Path(__file__).resolve().parent
    try:
        done = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--tags"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return out
    if done.returncode == 0 and done.stdout.strip():
        out["git"] = done.stdout.strip()
    return out


def write_manifest(out: Path, plan: Plan, extra: dict[str, Any] | None = None) -> Path:
    """Write DIR/manifest.json (atomically)."""
    body = {
        "fingerprint": plan.fingerprint(),
        "tasks": len(plan.tasks()),
        "trials": plan.trials,
        "code": code_version(),
        **(extra or {}),
        "design": plan.design(),
    }
    path = out / MANIFEST
    fd, tmp = tempfile.mkstemp(prefix=MANIFEST + ".", suffix=".tmp", dir=out)
    os.fchmod(fd, FILE_MODE)
    with os.fdopen(fd, "w") as fh:
        json.dump(body, fh, indent=1, default=str)
        fh.write("\n")
    os.replace(tmp, path)
    return path


def read_manifest(out: Path) -> dict[str, Any] | None:
    """The manifest of DIR, None when there is none."""
    path = out / MANIFEST
    if not path.is_file():
        return None
    try:
        return dict(json.loads(path.read_text()))
    except (OSError, ValueError) as exc:
        raise ManifestMismatch(f"{path}: not a sweep manifest ({exc})") from None


def check_resume(out: Path, plan: Plan) -> dict[str, Any] | None:
    """The manifest to resume from; ManifestMismatch (one line) when DIR holds another
    design's results.  None when DIR has no manifest."""
    old = read_manifest(out)
    if old is None:
        if done_tasks(out):
            raise ManifestMismatch(f"{out}: task files without a manifest.json; cannot resume")
        return None
    if old.get("fingerprint") != plan.fingerprint():
        what = _difference(old.get("design") or {}, plan.design())
        raise ManifestMismatch(
            f"{out / MANIFEST}: another design ({what}); --resume needs the same scenarios, "
            "parameters, design, seeds, batch and --set (or use a new --out)"
        )
    return old


def _difference(old: dict[str, Any], new: dict[str, Any]) -> str:
    for key in new:
        if json.dumps(old.get(key), sort_keys=True, default=str) != json.dumps(
            new[key], sort_keys=True, default=str
        ):
            return f"its {key} differ"
    return "its fingerprint differs"
