"""Output files that are whole or absent: written under a temporary name, then renamed.

A run interrupted while it writes (Ctrl-C, a kill, a full disk) leaves each output
either as it was before or complete, never a file that opens but holds part of its
data. :func:`replacing` yields a temporary path beside the target (a hidden name with
the target's suffix, so writers that choose a format by suffix still do); when the
block ends normally the file is flushed to disk and renamed onto the target in one
step (``os.replace``), otherwise it is removed. :func:`replacing_dir` does the same for a
directory (a rosbag). Leftovers of a killed process match :data:`TEMP_GLOB`.
"""

from __future__ import annotations

import os
import secrets
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["TEMP_GLOB", "replacing", "replacing_dir", "write_bytes", "write_text"]

TEMP_GLOB = ".*.tmp-*"
"""Names of the temporary files and directories (``.NAME.tmp-TOKEN[SUFFIX]``)."""


def _temp_name(target: Path) -> Path:
    return target.with_name(f".{target.name}.tmp-{secrets.token_hex(4)}{target.suffix}")


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def replacing(path: str | Path) -> Iterator[Path]:
    """``with replacing(out / "x.npz") as tmp: np.savez(tmp, ...)``: ``tmp`` becomes
    ``x.npz`` only when the block completes."""
    target = Path(path)
    tmp = _temp_name(target)
    try:
        yield tmp
        _fsync(tmp)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


@contextmanager
def replacing_dir(path: str | Path) -> Iterator[Path]:
    """A directory built at the yielded path (which does not exist yet) and renamed onto
    ``path`` (absent or an empty directory) when the block completes; removed otherwise."""
    target = Path(path)
    holder = _temp_name(target)
    holder.mkdir()
    inner = holder / target.name
    try:
        yield inner
        os.replace(inner, target)
    finally:
        shutil.rmtree(holder, ignore_errors=True)


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` whole (see :func:`replacing`); the path."""
    with replacing(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` whole (see :func:`replacing`); the path."""
    with replacing(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)
