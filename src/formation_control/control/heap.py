"""The process heap for large fleets: freed arrays stay mapped for the next tick.

A tick of the compiled step allocates its outputs afresh (pairs, rows, contacts: about
450 MB at 100,000 robots). glibc's malloc serves blocks above its mmap threshold
(128 KB at first, adapting up to 32 MB) with fresh ``mmap`` pages and gives them back
with ``munmap`` on free, and trims the top of the heap past its trim threshold, so every
tick faults in and zeroes the same memory again: 0.8 ms CPU per MB measured on the
benchmark machine, about half of a tick at 100,000 robots. :func:`keep_freed_memory`
asks glibc (``mallopt``) to serve every block from the heap (``M_MMAP_MAX`` = 0) and to
keep freed memory there (``M_TRIM_THRESHOLD`` = 2 GB - 1), so the next tick reuses the
pages the last one freed. The process's resident size then stays at its peak instead of
shrinking between ticks; the peak itself does not grow (the ticks' allocations repeat).
Elsewhere (no glibc, another C library) it does nothing.
"""

from __future__ import annotations

import ctypes
import sys

M_TRIM_THRESHOLD = -1
"""glibc's mallopt parameter: free memory at the top of the heap kept (bytes)."""
M_MMAP_MAX = -4
"""glibc's mallopt parameter: most blocks served by mmap at once (0: none)."""
TRIM_KEEP = 2**31 - 1
"""Bytes of freed memory the heap keeps (the largest value mallopt takes)."""

_state = {"done": False}


def keep_freed_memory() -> bool:
    """Set glibc's malloc to serve blocks from the heap and keep freed memory (see the
    module docstring), once per process. Returns whether the settings are in force
    (False on a platform without glibc's ``mallopt``)."""
    if _state["done"]:
        return True
    if not sys.platform.startswith("linux"):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    ok = mallopt(M_MMAP_MAX, 0) == 1 and mallopt(M_TRIM_THRESHOLD, TRIM_KEEP) == 1
    _state["done"] = ok
    return ok
