"""The C allocator of a command-line run: freed arrays kept for the next ones.

glibc serves an allocation above its mmap threshold (128 KiB at first) with pages of its own and
gives them back when it is freed, so each new array of that size has its pages faulted in and
zeroed by the kernel again.  glibc raises the threshold by itself as such blocks are freed, up to
32 MiB on a 64-bit machine (the trim threshold with it, to twice that), so a long process ends
up reusing the memory; a command-line run is over before it gets there.  Starting at that
ceiling keeps the memory of the arrays a run frees for the arrays it makes next.
"""

from __future__ import annotations

import os
import sys

__all__ = ["keep_freed_arrays"]

#: mallopt's parameters (glibc's malloc.h).
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
#: glibc's ceiling of its dynamic mmap threshold on 64-bit machines, bytes, and the trim threshold
#: it sets with it.
_MMAP_THRESHOLD_BYTES = 32 * 2 ** 20
_TRIM_THRESHOLD_BYTES = 2 * _MMAP_THRESHOLD_BYTES


def keep_freed_arrays() -> bool:
    """Start glibc's allocator at the thresholds it would reach by itself; True if it took them.

    Elsewhere than on Linux, with a C library without ``mallopt`` (or one that refuses, as musl's
    does), or where the environment sets glibc's malloc itself (``MALLOC_MMAP_THRESHOLD_``,
    ``MALLOC_TRIM_THRESHOLD_``, ``GLIBC_TUNABLES``), nothing changes and False is returned: the
    run is the same, only slower.
    """
    if not sys.platform.startswith("linux") or _set_by_environment():
        return False
    try:
        import ctypes

        mallopt = ctypes.CDLL(None).mallopt
    except (ImportError, OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_BYTES)) and bool(
        mallopt(_M_TRIM_THRESHOLD, _TRIM_THRESHOLD_BYTES))


def _set_by_environment() -> bool:
    """The environment sets glibc's malloc thresholds itself."""
    return any(name in os.environ for name in ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_")) or (
        "malloc" in os.environ.get("GLIBC_TUNABLES", ""))
