"""The wheel: what ``python -m build`` makes holds the package, its data, the licence and
dependency metadata with the bounds of pyproject.toml. (Installing it in a clean venv
and running ``formation reproduce all`` is ``make wheel-check``: minutes of numba
compilation, so not part of this suite.)"""

from __future__ import annotations

import email
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]


@pytest.mark.wheel
def test_the_wheel_holds_the_package_data_licence_and_bounds(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "build", "--wheel", "--outdir", str(tmp_path), str(ROOT)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    (wheel,) = tmp_path.glob("formation_control-*-py3-none-any.whl")
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        meta_name = next(n for n in names if n.endswith(".dist-info/METADATA"))
        meta = email.message_from_string(zf.read(meta_name).decode())
        licence = next(n for n in names if n.endswith("licenses/LICENSE"))
        assert zf.read(licence).decode().startswith("MIT License")
    builtin = ROOT / "src/formation_control/scenario/builtin"
    for path in builtin.rglob("*.yaml"):
        assert f"formation_control/scenario/builtin/{path.relative_to(builtin)}" in names
    assert "formation_control/py.typed" in names
    assert not [n for n in names if "__pycache__" in n or n.endswith((".nbi", ".nbc"))]
    requires = meta.get_all("Requires-Dist")
    core = {r.split(";")[0].replace(" ", "") for r in requires if "extra ==" not in r}
    assert {"numba<0.69,>=0.68", "llvmlite<0.51,>=0.50", "pillow>=10"} <= core
    assert any(r.startswith("pyarrow") for r in core)  # the sweep's result files
    assert any(r.startswith("dask[") for r in core)  # the sweep engine
    extras = set(meta.get_all("Provides-Extra"))
    assert {"all", "parquet", "record", "animate", "orca", "runtime", "docs"} <= extras
    assert meta["License-Expression"] == "MIT"
