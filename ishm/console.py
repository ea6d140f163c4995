"""What a command shows on stderr while it runs: its log, and a status line.

The library logs each stage at INFO on loggers under ``ishm.`` (and ``sim.``).
:func:`command_logging` routes those records to stderr for the length of one
command: all of them with ``verbose``, warnings and errors only without.  A
line reads ``ishm [  0.42 s] identify: cancelled the track ...``: the package,
the time since the command started, the module and the message.

:class:`StatusLine` is the quiet alternative on a terminal: a line that
appears once a command has run for a couple of seconds, shows the elapsed
time and the latest stage (the latest INFO record), and is erased when the
command ends.  It knows nothing about the command but its log.
"""

from __future__ import annotations

import contextlib
import logging
import sys
import threading
import time
import weakref

__all__ = ["ElapsedFormatter", "StatusLine", "command_logging", "LOGGERS", "STATUS_DELAY_S", "STATUS_INTERVAL_S"]

#: The loggers a command's log is read from.
LOGGERS = ("ishm", "sim")

#: How long a command runs before its status line appears, s.
STATUS_DELAY_S = 2.0

#: How often the status line's elapsed time is refreshed, s.
STATUS_INTERVAL_S = 0.25


class ElapsedFormatter(logging.Formatter):
    """``ishm [  0.42 s] identify: message``: package, seconds since ``start``, module, message.

    Parameters
    ----------
    start : float, optional
        The reference time (``time.time()``, s); default: when the formatter is made.
    """

    def __init__(self, start: float | None = None):
        super().__init__()
        self.start = time.time() if start is None else start

    def format(self, record: logging.LogRecord) -> str:
        package, _, module = record.name.partition(".")
        level = "" if record.levelno == logging.INFO else f"{record.levelname.lower()}: "
        text = f"{package} [{record.created - self.start:6.2f} s] {module or package}: {level}{record.getMessage()}"
        if record.exc_info:
            text += "\n" + self.formatException(record.exc_info)
        return text


class StatusLine(logging.Handler):
    """A one-line status on a terminal fed by INFO log records: ``identify  3.4 s  fit: ...``.

    Nothing is written unless ``stream`` is a terminal.  The line appears
    ``delay_s`` after :meth:`start`; from then on every record redraws it at
    once and a timer thread refreshes its elapsed time every ``interval_s``.
    :meth:`close` stops the timer and erases the line.  A warning or error
    record erases the line too, so that the message printed after it stands
    on a line of its own; the next refresh draws it again below.  Output of
    the command itself is printed inside :meth:`paused`.

    Parameters
    ----------
    label : str
        What runs (the command), shown first.
    stream : file-like, optional
        Where to draw; default ``sys.stderr`` at the time of the call.
    delay_s : float, optional
        Seconds after :meth:`start` before the line appears; default
        :data:`STATUS_DELAY_S`.
    interval_s : float, optional
        Seconds between refreshes of the elapsed time (the timer thread);
        default :data:`STATUS_INTERVAL_S`.
    clock : callable
        Monotonic time in s (``time.monotonic``); replaceable in tests.
    width : int
        Longest line drawn, characters; longer stages are cut with "…".
    """

    def __init__(self, label: str, stream=None, *, delay_s: float | None = None,
                 interval_s: float | None = None, clock=time.monotonic, width: int = 79):
        super().__init__(level=logging.INFO)
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.delay_s = STATUS_DELAY_S if delay_s is None else delay_s
        self.interval_s = STATUS_INTERVAL_S if interval_s is None else interval_s
        self.clock, self.width = clock, width
        self.stage = ""
        self._started = None
        self._shown = 0                          # length of the line on screen, characters; 0: none
        self._draw_lock = threading.RLock()
        self._stop = threading.Event()
        self._thread = None

    _active = weakref.WeakSet()                  # the started, not yet closed, status lines

    @classmethod
    @contextlib.contextmanager
    def paused(cls):
        """Erase every status line and keep them off while the block prints (the command's answer)."""
        with contextlib.ExitStack() as held:
            for line in list(cls._active):
                held.enter_context(line._draw_lock)
                line.erase()
            yield

    def start(self) -> "StatusLine":
        """Start the clock (and the refresh timer on a terminal)."""
        self._started = self.clock()
        StatusLine._active.add(self)
        if self.enabled and self._thread is None:
            self._thread = threading.Thread(target=self._tick, name="ishm-status", daemon=True)
            self._thread.start()
        return self

    def emit(self, record: logging.LogRecord):
        if record.levelno >= logging.WARNING:
            self.erase()
            return
        message = record.getMessage()
        self.stage = message.splitlines()[0] if message else ""
        self.refresh()

    def text(self) -> str:
        """The line as it reads now: the label, the elapsed time and the latest stage."""
        elapsed = 0.0 if self._started is None else self.clock() - self._started
        line = f"{self.label} {elapsed:5.1f} s" + (f"  {self.stage}" if self.stage else "")
        return line if len(line) <= self.width else line[:self.width - 1] + "…"

    def refresh(self):
        """Draw the line, once ``delay_s`` has passed since :meth:`start`, on a terminal."""
        if not self.enabled or self._started is None or self.clock() - self._started < self.delay_s:
            return
        with self._draw_lock:
            line = self.text()
            self.stream.write("\r" + line.ljust(self._shown))      # spaces over the rest of a longer line
            self.stream.flush()
            self._shown = len(line)

    def erase(self):
        """Remove the line from the terminal (if it is there)."""
        with self._draw_lock:
            if self._shown:
                self.stream.write("\r" + " " * self._shown + "\r")
                self.stream.flush()
                self._shown = 0

    def close(self):
        """Stop the timer and erase the line."""
        StatusLine._active.discard(self)
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join()
        self._thread = None
        self.erase()
        super().close()

    def _tick(self):
        while not self._stop.wait(self.interval_s):
            self.refresh()


@contextlib.contextmanager
def command_logging(*, verbose: bool, status: StatusLine | None = None, start: float | None = None):
    """Route the ``ishm`` and ``sim`` logs to stderr for one command; restore them after.

    Parameters
    ----------
    verbose : bool
        True: every INFO record is printed (with :class:`ElapsedFormatter`);
        False: warnings and errors only.
    status : StatusLine, optional
        Also fed every INFO record of the ``ishm`` logger, started here and
        closed (erased) when the block ends, however it ends.
    start : float, optional
        The command's start (``time.time()``, s) for the elapsed times.
    """
    printer = logging.StreamHandler(sys.stderr)
    printer.setLevel(logging.INFO if verbose else logging.WARNING)
    printer.setFormatter(ElapsedFormatter(start))
    wanted = logging.INFO if verbose or status is not None else logging.WARNING
    saved = []
    for name in LOGGERS:
        logger = logging.getLogger(name)
        saved.append((logger, logger.level))
        if logger.getEffectiveLevel() > wanted:     # never quieter than the caller set it
            logger.setLevel(wanted)
        if status is not None and name == "ishm":
            logger.addHandler(status)              # before the printer: it erases itself before a warning
        logger.addHandler(printer)
    if status is not None:
        status.start()
    try:
        yield
    finally:
        if status is not None:
            status.close()
        for logger, level in saved:
            logger.removeHandler(printer)
            if status is not None:
                logger.removeHandler(status)
            logger.setLevel(level)
        printer.close()
