"""control.heap: glibc keeps freed memory for the next tick (once per process)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from formation_control.control import heap


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_keep_freed_memory_is_set_once_and_arrays_still_work() -> None:
    assert heap.keep_freed_memory()
    assert heap.keep_freed_memory()  # idempotent
    a = np.ones(5_000_000)  # 40 MB: from the heap now, not mmap
    assert a.sum() == 5_000_000.0
    del a
    b = np.zeros(5_000_000)  # the freed pages again, zeroed as numpy promises
    assert not b.any()
