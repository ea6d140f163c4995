"""The command line's global behaviour: -v, the status line, --version, exit statuses, output paths."""

import io
import json
import logging
import re

import numpy as np
import pytest

import sim
from ishm import __version__, console
from ishm.spectral import amplitude_spectrum
from ishm.speeds import resonance_speeds
from ishm.cli import main
from ishm.console import StatusLine
from ishm.errors import IshmError
from ishm.messages import plain
from ishm.outputs import FILE, FOLDER, check_output, make_output
from sim.simulate import SimulationSettings, simulate_to_folder

SPEEDS = ("speeds", "--frequency", "4.52", "--span", "33.3", "--spacing", "17.5")
LOG_LINE = re.compile(r"^(ishm|sim) \[ *\d+\.\d\d s\] [\w.]+: ", re.M)


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


class FakeTerminal(io.StringIO):
    """A stream that says it is a terminal."""

    def isatty(self):
        return True


class FakeClock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """Two simulated crossings of the 11 m bridge: too few runs, so identify refuses (at once)."""
    folder = tmp_path_factory.mktemp("runs")
    bridge, train = sim.bridge_preset("fictitious-11"), sim.train_from("articulated-004")
    settings = SimulationSettings(fs_hz=200.0, channels=("bogies",))
    simulate_to_folder(bridge, train, [120.0, 160.0], folder, settings, workers=1, file_format="npz")
    return sorted(str(p) for p in folder.glob("crossing_*.npz"))


# ----------------------------------------------------------------------- --version, --help
def test_version_prints_the_package_version(capsys):
    code, out, err = run(capsys, "--version")
    assert code == 0 and out == f"ishm {__version__}\n" and err == ""


@pytest.mark.parametrize("argv", [["--help"], ["identify", "--help"]])
def test_help_lists_the_exit_statuses(capsys, argv):
    code, out, err = run(capsys, *argv)
    assert code == 0
    table = out[out.index("exit status:"):]
    for status, meaning in (("0", "done"), ("1", "refused"), ("2", "bad input"), ("130", "SIGINT"),
                            ("143", "SIGTERM")):
        assert re.search(rf"^  {status} +.*{meaning}", table, re.M), (status, table)


def test_input_help_says_file_or_folder(capsys):
    for command in ("identify", "map"):
        code, out, err = run(capsys, command, "--help")
        assert code == 0 and "FILE|FOLDER" in out and "folders of them" in out


# ----------------------------------------------------------------------- -v
def _speed_report_that_logs(monkeypatch):
    """ishm.speeds.speed_report, logging one INFO record on ishm and one on sim first (a library's stages)."""
    import ishm.speeds

    real = ishm.speeds.speed_report

    def logged(*args, **kwargs):
        logging.getLogger("ishm.speeds").info("a stage of the library")
        logging.getLogger("sim.solver").info("a stage of the simulator")
        return real(*args, **kwargs)

    monkeypatch.setattr(ishm.speeds, "speed_report", logged)


@pytest.mark.parametrize("where", ["before", "after"])
def test_verbose_before_or_after_the_command_shows_library_stages_with_times(capsys, monkeypatch, where):
    _speed_report_that_logs(monkeypatch)
    argv = ["-v", *SPEEDS] if where == "before" else [*SPEEDS, "-v"]
    code, out, err = run(capsys, *argv)
    assert code == 0 and "resonance speeds" in out
    lines = err.splitlines()
    assert len(lines) == 2 and all(LOG_LINE.match(line) for line in lines), err
    assert lines[0].startswith("ishm [") and lines[0].endswith("] speeds: a stage of the library")
    assert lines[1].startswith("sim [") and lines[1].endswith("] solver: a stage of the simulator")


def test_without_verbose_info_records_stay_quiet_and_warnings_show(capsys, monkeypatch):
    _speed_report_that_logs(monkeypatch)
    code, out, err = run(capsys, *SPEEDS)
    assert code == 0 and err == ""
    import ishm.speeds

    real = ishm.speeds.speed_report

    def warns(*args, **kwargs):
        logging.getLogger("ishm.speeds").warning("something to know")
        return real(*args, **kwargs)

    monkeypatch.setattr(ishm.speeds, "speed_report", warns)
    code, out, err = run(capsys, *SPEEDS)
    assert code == 0 and LOG_LINE.match(err) and err.rstrip().endswith("speeds: warning: something to know")


def test_verbose_leaves_no_handler_behind(capsys):
    before = {name: list(logging.getLogger(name).handlers) for name in console.LOGGERS}
    run(capsys, "-v", *SPEEDS)
    run(capsys, *SPEEDS, "--frequency", "-1")            # an error inside the command too
    assert {name: list(logging.getLogger(name).handlers) for name in console.LOGGERS} == before


@pytest.mark.slow
def test_verbose_identify_logs_reading_and_writing(capsys, two_runs, tmp_path):
    code, out, err = run(capsys, "identify", *two_runs, "-v", "--plot", str(tmp_path / "fig"))
    assert code == 1, err
    assert re.search(r"cli: read 2 crossing\(s\) from 2 path\(s\), \d+\.\d s of records in all$", err, re.M), err
    assert re.search(r"cli: wrote \d+ figure\(s\) to .*fig$", err, re.M), err
    assert all(LOG_LINE.match(line) for line in err.splitlines()), err


# ----------------------------------------------------------------------- the status line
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


@pytest.mark.slow
def test_identify_draws_its_status_line_on_a_terminal_unless_quiet(capsys, monkeypatch, two_runs):
    monkeypatch.setattr(console, "STATUS_DELAY_S", 0.0)
    terminal = FakeTerminal()
    monkeypatch.setattr("sys.stderr", terminal)
    code = main(["identify", *two_runs, "--json"])
    out, _ = capsys.readouterr()
    assert code == 1 and json.loads(out)["frequency_hz"] is None
    drawn = terminal.getvalue()
    assert "identify " in drawn and "read 2 crossing(s)" in drawn
    assert re.search(r"\r +\r$", drawn)                  # erased at the end
    terminal.truncate(0)
    terminal.seek(0)
    main(["identify", *two_runs, "--json", "-q"])
    assert terminal.getvalue() == ""


# ----------------------------------------------------------------------- exit statuses, the plot after the answer
@pytest.mark.slow
def test_refused_identification_prints_its_answer_and_exits_1(capsys, two_runs):
    code, out, err = run(capsys, "identify", *two_runs, "--json")
    doc = json.loads(out)
    assert code == 1 and err == ""
    assert doc["frequency_hz"] is None and "needs at least 3 crossings" in doc["reason"]


@pytest.mark.slow
def test_a_failed_plot_keeps_the_printed_answer_and_exits_2(capsys, two_runs, tmp_path):
    (tmp_path / "fig" / "identification.png").mkdir(parents=True)     # a folder where a figure goes
    code, out, err = run(capsys, "identify", *two_runs, "--json", "--plot", str(tmp_path / "fig"))
    assert code == 2
    assert "needs at least 3 crossings" in json.loads(out)["reason"]    # the answer came first, whole
    assert err.count("\n") == 1 and "cannot write figures" in err and "identification.png" in err


# ----------------------------------------------------------------------- output paths
def test_check_output_refuses_the_wrong_kind_and_creates_nothing(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("keep")
    with pytest.raises(IshmError, match=r"^--out .*a_file is a file; expected a folder"):
        check_output(a_file, FOLDER, option="--out")
    with pytest.raises(IshmError, match=r"^--out .*: .*a_file is a file, so a folder cannot be made under it"):
        check_output(a_file / "sub" / "deeper", FOLDER, option="--out")
    with pytest.raises(IshmError, match=r"^--out .*m\.png is a folder; expected a file"):
        check_output(_folder(tmp_path, "m.png"), FILE, option="--out")
    assert check_output(tmp_path / "new" / "sub", FOLDER) == tmp_path / "new" / "sub"
    assert not (tmp_path / "new").exists() and a_file.read_text() == "keep"


def _folder(parent, name):
    (parent / name).mkdir()
    return parent / name


def test_make_output_creates_the_missing_folders(tmp_path):
    assert make_output(tmp_path / "a" / "b" / "map.png", FILE).parent.is_dir()
    assert not (tmp_path / "a" / "b" / "map.png").exists()
    assert make_output(tmp_path / "c" / "d", FOLDER).is_dir()
    assert make_output(tmp_path / "c" / "d", FOLDER).is_dir()          # an existing folder is fine


@pytest.mark.parametrize("argv, says", [
    (["simulate", "--speeds", "100", "--out", "{file}"], "is a file; expected a folder"),
    (["simulate", "--speeds", "100", "--out", "{file}/sub"], "is a file, so a folder cannot be made"),
    (["demo", "--out", "{file}"], "is a file; expected a folder"),
    (["map", "x.csv", "-c", "b2_front", "--out", "{folder}"], "is a folder; expected a file"),
    (["map", "x.csv", "-c", "b2_front", "--out", "{file}/m.png"], "is a file, so a file cannot be made"),
    (["identify", "x.csv", "--plot", "{file}"], "is a file; expected a folder"),
])
def test_every_command_refuses_an_output_of_the_wrong_kind_before_any_work(capsys, tmp_path, argv, says):
    a_file, a_folder = tmp_path / "hostname", tmp_path / "m.png"
    a_file.write_text("keep")
    a_folder.mkdir()
    argv = [a.format(file=a_file, folder=a_folder) for a in argv]
    code, out, err = run(capsys, *argv)             # x.csv does not exist: the output is checked first
    assert code == 2 and out == "" and err.count("\n") == 1, err
    assert says in err and str(tmp_path) in err
    assert a_file.read_text() == "keep" and list(a_folder.iterdir()) == []


@pytest.mark.slow
def test_map_creates_a_missing_folder_as_simulate_and_identify_do(capsys, two_runs, tmp_path):
    out_png = tmp_path / "nodir" / "sub" / "map.png"
    code, out, err = run(capsys, "map", *two_runs, "-c", "b2_front", "--fmax", "20", "--out", str(out_png))
    assert code == 0, err
    assert out_png.stat().st_size > 10_000 and out_png.with_suffix(".npz").exists()


# ----------------------------------------------------------------------- plain numbers in messages
def test_plain_shows_numpy_values_as_numbers():
    assert plain(np.float64(-100.0)) == "-100.0" == plain(-100.0)
    assert plain(np.int64(3)) == "3" and plain(np.bool_(True)) == "True" and plain(np.str_("b2")) == "'b2'"
    assert plain((np.float64(1.0), 80.0)) == "(1.0, 80.0)" and plain((np.int64(2),)) == "(2,)"
    assert plain(np.array([0.5, 2.0])) == "[0.5, 2.0]" and plain(np.array(7.5)) == "7.5"
    assert plain(np.arange(100.0)) == "[0.0, 1.0, …, 99.0] (100 values)"


@pytest.mark.parametrize("call, says", [
    (lambda: sim.Bridge(np.float64(-3.0), 1e9, 7000.0, 0.02, 3), "span_m=-3.0 must be > 0"),
    (lambda: sim.Bridge(30.0, 1e9, 7000.0, np.float64(1.5), 3), "damping_ratio=1.5 must be in [0, 1)"),
    (lambda: resonance_speeds(np.float64(-4.5), 17.5), "=-4.5 must be"),
    (lambda: amplitude_spectrum(np.ones(8), np.float64(-1.0)), "fs_hz=-1.0 must be"),
])
def test_messages_show_numpy_numbers_plainly(call, says):
    with pytest.raises(IshmError) as caught:
        call()
    assert says in str(caught.value) and "np." not in str(caught.value)
