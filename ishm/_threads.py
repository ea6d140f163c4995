"""Run independent pieces of numerical work on the machine's cores.

numpy's FFTs and linear algebra and pandas' CSV parser release the GIL, so
threads share the work without copying data between processes.  Results come
back in input order, and the first exception (in input order) propagates, so
a threaded loop behaves exactly like the plain loop it replaces.
"""

from __future__ import annotations

import contextlib
import os
import threading
from concurrent.futures import ThreadPoolExecutor

from threadpoolctl import threadpool_limits

__all__ = ["one_blas_thread", "thread_map", "workers"]

_blas_lock = threading.Lock()
_blas_users = 0              # the calls inside one_blas_thread now
_blas_limits = None          # the limits they share (restored by the last one out)


def workers() -> int:
    """The threads :func:`thread_map` runs on: the cores this process may use, at most four."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:                      # pragma: no cover - not on Linux
        n = os.cpu_count() or 1
    return max(1, min(n, 4))


def thread_map(fn, items) -> list:
    """``[fn(x) for x in items]``, on up to four threads (one when the machine has one core)."""
    items = list(items)
    n_threads = min(workers(), len(items))
    if n_threads <= 1:
        return [fn(x) for x in items]
    with ThreadPoolExecutor(max_workers=n_threads) as pool:
        return list(pool.map(fn, items))


@contextlib.contextmanager
def one_blas_thread():
    """BLAS limited to one thread for the calls inside, however many threads enter at once.

    BLAS's thread count is the process's: the first call in sets it, the last one out restores
    it (so calls that overlap in several threads leave it as they found it).  Other threads'
    BLAS work meanwhile runs on one thread too.
    """
    global _blas_users, _blas_limits
    with _blas_lock:
        if _blas_users == 0:
            _blas_limits = threadpool_limits(limits=1, user_api="blas")
        _blas_users += 1
    try:
        yield
    finally:
        with _blas_lock:
            _blas_users -= 1
            if _blas_users == 0:
                _blas_limits.restore_original_limits()
                _blas_limits = None
