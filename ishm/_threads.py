"""Run independent pieces of numerical work on the machine's cores.

numpy's FFTs and linear algebra and pandas' CSV parser release the GIL, so
threads share the work without copying data between processes.  Results come
back in input order, and the first exception (in input order) propagates, so
a threaded loop behaves exactly like the plain loop it replaces.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

__all__ = ["thread_map"]


def _workers() -> int:
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:                      # pragma: no cover - not on Linux
        n = os.cpu_count() or 1
    return max(1, min(n, 4))


def thread_map(fn, items) -> list:
    """``[fn(x) for x in items]``, on up to four threads (one when the machine has one core)."""
    items = list(items)
    workers = min(_workers(), len(items))
    if workers <= 1:
        return [fn(x) for x in items]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(fn, items))
