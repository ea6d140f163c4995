"""Run batches of work in this process, on local worker processes or on a Dask cluster.

:func:`execute` returns the results in the order of the jobs.  On any
exception in the caller — an interrupt (SIGINT, or SIGTERM turned into
:class:`ishm.interrupt.Interrupted`) or a failed job — it stops the whole run
before re-raising: local workers are terminated (killed if they do not end
within :data:`STOP_GRACE_S`), and Dask futures are cancelled, with a stop
event set that tasks already running check before each file they write
(Dask cannot stop a running task).  Local workers ignore SIGINT and end when
their parent dies (:func:`ishm.interrupt.init_worker`).
"""

from __future__ import annotations

import functools
import numbers
import logging
import multiprocessing
import os
import time
import uuid
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Callable, Sequence

from ishm.errors import ParameterError
from ishm.messages import plain
from ishm.interrupt import init_worker, signals_deferred

__all__ = ["execute", "stop_requested", "worker_count", "STOP_GRACE_S"]

log = logging.getLogger(__name__)

#: Seconds a terminated worker process gets to end before it is killed.
STOP_GRACE_S = 0.5


class _Progress:
    """Calls ``progress(done, total)`` in units of work (e.g. crossings) as jobs finish."""

    def __init__(self, progress: Callable | None, weights: Sequence[int]):
        self.progress = progress
        self.weights = list(weights)
        self.total = sum(self.weights)
        self.done = 0
        if progress:
            progress(0, self.total)

    def __call__(self, index: int):
        self.done += self.weights[index]
        if self.progress:
            self.progress(self.done, self.total)


def worker_count(workers: int | None) -> int:
    """The number of local processes ``workers`` asks for: ``None`` is one per core.

    Raises
    ------
    ParameterError
        Unless ``workers`` is ``None`` or a whole number >= 1.
    """
    if workers is None:
        return os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, numbers.Integral) or workers < 1:
        raise ParameterError(f"workers={plain(workers)} must be a whole number of processes >= 1, "
                             "or None for one per core")
    return int(workers)


def execute(fn: Callable, jobs: Sequence, *, workers: int | None = 1, scheduler: str | None = None,
            progress: Callable | None = None, weights: Sequence[int] | None = None) -> list:
    """``[fn(job) for job in jobs]`` in this process, on ``workers`` processes or on a Dask cluster.

    Parameters
    ----------
    fn : callable
        A picklable function of one job; on Dask it is called as
        ``fn(job, stop_event=NAME)`` (see :func:`stop_requested`).
    jobs : sequence
    workers : int or None
        Local processes (>= 1); ``None`` for one per core, 1 (or one job) to run here.
    scheduler : str or None
        Address of a Dask scheduler to run on instead.
    progress : callable(done, total) or None
        Called with 0 first, then as jobs finish, in units of ``weights``.
    weights : sequence of int or None
        Work per job for ``progress`` (default 1 each).

    Returns
    -------
    list
        ``fn(job)`` per job, in the order of ``jobs``.
    """
    report = _Progress(progress, [1] * len(jobs) if weights is None else weights)
    workers = worker_count(workers)
    if scheduler is not None:
        return _on_dask(fn, jobs, scheduler, report)
    if workers <= 1 or len(jobs) <= 1:
        results = []
        for i, job in enumerate(jobs):
            results.append(fn(job))
            report(i)
        return results
    return _on_pool(fn, jobs, min(workers, len(jobs)), report)


def _on_pool(fn, jobs, n_workers: int, report: _Progress) -> list:
    context = multiprocessing.get_context()
    # a forked worker's parent is this process; other start methods fork from a server process
    parent = os.getpid() if context.get_start_method() == "fork" else None
    before = set(multiprocessing.active_children())
    pool = ProcessPoolExecutor(max_workers=n_workers, mp_context=context, initializer=init_worker,
                               initargs=(parent,))
    try:
        futures = {pool.submit(fn, job): i for i, job in enumerate(jobs)}
        results = [None] * len(jobs)
        for future in as_completed(futures):
            i = futures[future]
            results[i] = future.result()
            report(i)
    except BaseException:
        with signals_deferred():
            stop_processes([p for p in multiprocessing.active_children() if p not in before])
            pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    return results


def stop_processes(processes, grace_s: float = STOP_GRACE_S) -> None:
    """Terminate ``processes`` (multiprocessing.Process), kill those still alive after ``grace_s``, reap all."""
    for p in processes:
        p.terminate()
    deadline = time.monotonic() + grace_s
    for p in processes:
        p.join(max(0.0, deadline - time.monotonic()))
    for p in processes:
        if p.is_alive():
            log.info("worker %s did not end on SIGTERM; killing it", p.pid)
            p.kill()
            p.join(1.0)


def _on_dask(fn, jobs, scheduler: str, report: _Progress) -> list:
    try:
        from dask.distributed import Client, Event
        from dask.distributed import as_completed as dask_as_completed
    except ImportError:
        raise ParameterError("--scheduler needs Dask: pip install 'ishm[dask]'") from None
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ParameterError(f"cannot connect to the Dask scheduler at {scheduler!r}: {exc}") from None
    try:
        stop = Event(f"ishm-stop-{uuid.uuid4().hex}", client=client)
        # one task per job, each sent on its own: a job may hold crossings, and one graph of them all
        # would be large; inside its task a job can still be rerun elsewhere if its worker is lost
        task = functools.partial(fn, stop_event=stop.name)
        futures = [client.submit(task, job, pure=False) for job in jobs]
        index = {f.key: i for i, f in enumerate(futures)}
        results = [None] * len(jobs)
        try:
            for future in dask_as_completed(futures):
                i = index[future.key]
                results[i] = future.result()
                report(i)
        except BaseException:
            with signals_deferred():
                stop.set()
                client.cancel(futures, force=True)
            raise
        return results
    finally:
        client.close()


def stop_requested(stop_event: str | None) -> bool:
    """True when the Dask run that started this task was stopped (its stop event is set); False without one."""
    if stop_event is None:
        return False
    from dask.distributed import Event

    return Event(stop_event).is_set()
