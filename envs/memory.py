"""Resident memory that stays flat while worlds are rebuilt: freed heap pages handed back.

Every reset that misses the world cache compiles a MuJoCo model and frees an old one: many
allocations of 0.1-10 MB. glibc's allocator keeps what is freed inside its heap (its dynamic
mmap threshold moves such blocks from ``mmap`` to the heap after the first is freed), so over
10,000 resets the RSS of one env grew 67 MB although nothing leaked: ``malloc_trim(0)`` gave
it all back, and Python's own objects stayed flat under ``tracemalloc``. Pinning the
threshold (``mallopt(M_MMAP_THRESHOLD)``) also kept it flat but looked slower (every step's
grid-sized arrays then come from ``mmap``, zeroed pages each time), so instead
:func:`world_built`, called by the env for every world it builds, runs ``malloc_trim(0)``
after every :data:`TRIM_EVERY` builds in the process (figures in docs/operations.md,
``benchmarks/bench_env_memory.py``).

Nothing happens off glibc or with ``VSG_SIM_MALLOC_TRIM=0``.
"""

from __future__ import annotations

import ctypes
import os
import sys
from collections.abc import Callable

__all__ = ["TRIM_EVERY", "release_freed_memory", "world_built"]

#: world builds (in this process) between two ``malloc_trim(0)`` calls
TRIM_EVERY = 256
_builds = 0
_trim: Callable[[int], int] | bool | None = False  # False: not looked up yet; None: none here


def _malloc_trim() -> Callable[[int], int] | None:
    global _trim
    if _trim is False:
        _trim = None
        if sys.platform.startswith("linux") and os.environ.get("VSG_SIM_MALLOC_TRIM") != "0":
            try:
                fn = ctypes.CDLL(None).malloc_trim
                fn.argtypes = [ctypes.c_size_t]
                fn.restype = ctypes.c_int
                _trim = fn
            except (OSError, AttributeError):  # not glibc
                pass
    return _trim if callable(_trim) else None


def release_freed_memory() -> bool:
    """Hand the heap's free pages back to the kernel (glibc ``malloc_trim(0)``); False where
    that is not available (or turned off)."""
    fn = _malloc_trim()
    if fn is None:
        return False
    fn(0)
    return True


def world_built() -> None:
    """Count one world build; every :data:`TRIM_EVERY`-th calls :func:`release_freed_memory`."""
    global _builds
    _builds += 1
    if _builds % TRIM_EVERY == 0:
        release_freed_memory()
