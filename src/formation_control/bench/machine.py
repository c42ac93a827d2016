"""What a benchmark ran on: the line that every committed benchmark table carries."""

from __future__ import annotations

import datetime as _dt
import os
import platform
import sys
from importlib import metadata


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "absent"


def describe_machine() -> str:
    """One line: the UTC date, CPU model and cores, Python and the numerical packages'
    versions (numpy, numba, llvmlite, scipy) and formation-control's own."""
    day = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d")
    cores = os.cpu_count() or 0
    py = ".".join(map(str, sys.version_info[:3]))
    pkgs = ", ".join(
        f"{n} {_version(n)}" for n in ("numpy", "numba", "llvmlite", "scipy", "formation-control")
    )
    return f"{day}; {_cpu_model()}, {cores} cores; Python {py}; {pkgs}"
