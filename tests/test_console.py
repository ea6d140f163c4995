"""ishm.console: the status line of a long command on a terminal."""

import io
import logging

from ishm.console import StatusLine


class FakeTerminal(io.StringIO):
    """A stream that says it is a terminal."""

    def isatty(self):
        return True


class FakeClock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def test_status_line_appears_after_the_delay_and_shows_the_latest_stage():
    stream, clock = FakeTerminal(), FakeClock()
    status = StatusLine("identify", stream, delay_s=2.0, interval_s=60.0, clock=clock).start()
    log = logging.LogRecord("ishm.identify", logging.INFO, __file__, 1, "validated %d runs", (3,), None)
    status.handle(log)
    assert stream.getvalue() == ""                       # not before 2 s
    clock.now += 2.5
    status.handle(logging.LogRecord("ishm.identify", logging.INFO, __file__, 1, "cancelled the track", (), None))
    assert stream.getvalue() == "\ridentify   2.5 s  cancelled the track"
    clock.now += 1.0
    status.refresh()                                     # what the timer does: the time moves, the stage stays
    assert stream.getvalue().endswith("\ridentify   3.5 s  cancelled the track")
    status.close()
    shown = len("identify   3.5 s  cancelled the track")
    assert stream.getvalue().endswith("\r" + " " * shown + "\r")     # erased


def test_status_line_erases_itself_before_a_warning_and_on_a_pipe_writes_nothing():
    stream, clock = FakeTerminal(), FakeClock()
    status = StatusLine("identify", stream, delay_s=0.0, interval_s=60.0, clock=clock).start()
    status.handle(logging.LogRecord("ishm.x", logging.INFO, __file__, 1, "fitting", (), None))
    status.handle(logging.LogRecord("ishm.x", logging.WARNING, __file__, 1, "careful", (), None))
    assert stream.getvalue().endswith("\r" + " " * len("identify   0.0 s  fitting") + "\r")
    with StatusLine.paused():
        stream.write("the answer\n")
    status.close()
    assert stream.getvalue().endswith("the answer\n")    # nothing drawn over it, nothing left to erase

    pipe = io.StringIO()
    status = StatusLine("identify", pipe, delay_s=0.0, interval_s=60.0).start()
    status.handle(logging.LogRecord("ishm.x", logging.INFO, __file__, 1, "fitting", (), None))
    status.close()
    assert pipe.getvalue() == ""


def test_status_line_shortens_a_long_stage_to_its_width():
    stream = FakeTerminal()
    status = StatusLine("identify", stream, delay_s=0.0, interval_s=60.0, clock=FakeClock(), width=30).start()
    status.handle(logging.LogRecord("ishm.x", logging.INFO, __file__, 1, "x" * 100, (), None))
    status.close()
    assert stream.getvalue().startswith("\r") and len(stream.getvalue().split("\r")[1]) == 30
