"""Resident memory that stays flat while worlds are rebuilt: glibc's mmap threshold, pinned.

Every reset that misses the world cache compiles a MuJoCo model and frees an old one: many
allocations of 0.1-10 MB. glibc serves a block above its mmap threshold (128 KiB at start)
with its own ``mmap`` and returns it on ``free``, but each such ``free`` also raises the
threshold to that block's size (the "dynamic mmap threshold"), after which blocks of that size
come from the heap, whose freed pieces glibc keeps: over 10,000 resets the RSS of one env grew
67 MB although nothing leaked (``malloc_trim(0)`` gave it all back, and Python's own objects
stayed flat under ``tracemalloc``). Pinning the threshold with ``mallopt(M_MMAP_THRESHOLD)``
turns the adjustment off (as ``MALLOC_MMAP_THRESHOLD_`` does): the growth fell to a few MB
(``benchmarks/bench_env_memory.py``; figures in docs/operations.md).

:func:`pin_mmap_threshold` is called once per process by every env; it does nothing off
glibc, or where ``MALLOC_MMAP_THRESHOLD_`` already says what the user wants, or with
``VSG_SIM_MALLOC_TUNING=0``.
"""

from __future__ import annotations

import ctypes
import os
import sys

__all__ = ["MMAP_THRESHOLD", "pin_mmap_threshold"]

#: bytes; glibc's own initial threshold, kept fixed
MMAP_THRESHOLD = 128 * 1024
_M_MMAP_THRESHOLD = -3  # glibc malloc.h
_pinned: bool | None = None  # None: not tried yet in this process


def pin_mmap_threshold() -> bool:
    """Fix glibc's mmap threshold at :data:`MMAP_THRESHOLD` (once); True when it is pinned."""
    global _pinned
    if _pinned is None:
        _pinned = _pin()
    return _pinned


def _pin() -> bool:
    if not sys.platform.startswith("linux") or os.environ.get("VSG_SIM_MALLOC_TUNING") == "0":
        return False
    if "MALLOC_MMAP_THRESHOLD_" in os.environ:  # the user's choice, applied by glibc at start
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):  # not glibc (musl has no tunable threshold)
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    return int(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) == 1
