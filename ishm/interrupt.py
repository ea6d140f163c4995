"""Stopping long runs on SIGINT and SIGTERM, and worker processes that die with their parent.

Python turns SIGINT into :class:`KeyboardInterrupt`; :func:`sigterm_raises`
does the same for SIGTERM with :class:`Interrupted`, a subclass of
:class:`KeyboardInterrupt`, so one ``except KeyboardInterrupt`` (or a
``finally``) cleans up after either.  A library function that stops a run
re-raises :class:`Interrupted` with a line saying what it left behind.

Worker processes call :func:`init_worker` first: they ignore SIGINT (a
terminal's Ctrl-C reaches the whole process group; the parent stops them),
die at once on SIGTERM, and end themselves when their parent dies, even when
it is killed outright (Linux: ``PR_SET_PDEATHSIG``; everywhere: a thread that
watches the parent's process id).
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import threading

__all__ = ["Interrupted", "raise_on_sigterm", "restore_sigterm", "sigterm_raises", "signals_deferred", "init_worker",
           "exit_status", "signal_of"]

log = logging.getLogger(__name__)

#: Seconds between two checks of a worker whose parent may have died.
PARENT_POLL_S = 0.5
_PR_SET_PDEATHSIG = 1               # from <linux/prctl.h>


class Interrupted(KeyboardInterrupt):
    """A run stopped by a signal.

    Parameters
    ----------
    signum : int
        The signal (``signal.SIGINT`` or ``signal.SIGTERM``).
    detail : str
        What the run left behind, e.g. ``"3 of 301 crossings written to t/, no manifest"``.
    """

    def __init__(self, signum: int = signal.SIGINT, detail: str = ""):
        super().__init__(signum, detail)
        self.signum = int(signum)
        self.detail = detail

    def __str__(self) -> str:
        head = f"interrupted ({signal.Signals(self.signum).name})"
        return f"{head}: {self.detail}" if self.detail else head


def signal_of(exc: BaseException) -> int:
    """The signal behind an interrupt: ``exc.signum`` for :class:`Interrupted`, else SIGINT."""
    return int(getattr(exc, "signum", signal.SIGINT))


def exit_status(exc: BaseException) -> int:
    """The shell's exit status for a run stopped by ``exc``: 128 + the signal (130 SIGINT, 143 SIGTERM)."""
    return 128 + signal_of(exc)


def _raise_interrupted(signum, frame):
    raise Interrupted(signum)


def raise_on_sigterm():
    """From now on, SIGTERM raises :class:`Interrupted` in the main thread (as SIGINT raises KeyboardInterrupt).

    Returns the previous handler for :func:`restore_sigterm`; does nothing and
    returns None outside the main thread, where Python cannot set handlers.
    """
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _raise_interrupted)


def restore_sigterm(previous) -> None:
    """Put back the SIGTERM handler :func:`raise_on_sigterm` returned (nothing for None)."""
    if previous is not None and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def sigterm_raises():
    """Within the block, SIGTERM raises :class:`Interrupted` (see :func:`raise_on_sigterm`)."""
    previous = raise_on_sigterm()
    try:
        yield
    finally:
        restore_sigterm(previous)


@contextlib.contextmanager
def signals_deferred():
    """Hold SIGINT and SIGTERM off while cleaning up after an interrupt.

    A second Ctrl-C during the clean-up of the first then cannot leave workers
    or temporary files behind; it is only logged, as the run is stopping
    already.  Outside the main thread this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending = []
    previous = {s: signal.signal(s, lambda signum, frame: pending.append(signum))
                for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if pending:
        log.info("signal %s arrived during clean-up", signal.Signals(pending[0]).name)


def init_worker(parent_pid: int | None = None) -> None:
    """Set up a worker process: ignore SIGINT, die on SIGTERM, end when the parent dies.

    Parameters
    ----------
    parent_pid : int or None
        The process the worker belongs to; ``None`` takes the worker's parent
        now.  When the worker's parent is no longer that process (it died and
        the worker was adopted), the worker exits.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        import ctypes                            # (here: only workers need it)

        try:
            libc = ctypes.CDLL(None, use_errno=True)         # the process's own C library
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):       # pragma: no cover - no usable libc
            log.debug("PR_SET_PDEATHSIG not available; relying on the parent watch")
    expected = os.getppid() if parent_pid is None else int(parent_pid)
    if os.getppid() != expected:                 # the parent died before the worker got here
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(expected,), name="ishm-parent-watch", daemon=True).start()


def _watch_parent(expected: int) -> None:
    stop = threading.Event()
    while not stop.wait(PARENT_POLL_S):
        if os.getppid() != expected:
            os._exit(1)
