"""The command line (ishm.cli): calls main([...]) as a user would, checks outputs, errors and global options."""

import io
import json
import logging
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ishm import __version__, console, read_crossing
from ishm.cli import main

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


# ----------------------------------------------------------------------- simulate, speeds, identify, map
@pytest.mark.slow
def test_simulate_writes_one_csv_per_speed_and_a_manifest(capsys, tmp_path):
    code, out, err = run(capsys, "simulate", "--bridge", "fictitious-11", "--train", "articulated-004",
                         "--speeds", "150:160:10", "--fs", "200", "--channels", "b2_front,bridge_mid",
                         "--workers", "1", "--out", str(tmp_path), "--seed", "4")
    assert code == 0, err
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert [c["speed_kmh"] for c in manifest["crossings"]] == [150.0, 160.0]
    c = read_crossing(tmp_path / manifest["crossings"][0]["file"])
    assert c.speed_kmh == 150.0 and c.fs_hz == 200.0 and c.channel_names == ("b2_front", "bridge_mid")
    assert c.span_m == pytest.approx(11.0)
    # noise at the default 0.0049 m/s² rms is on: the approach part is not exactly zero
    assert np.std(c.samples("bridge_mid")[:20]) == pytest.approx(0.0049, rel=0.5)


@pytest.mark.slow
def test_simulate_custom_bridge_and_process_pool(capsys, tmp_path):
    code, out, err = run(capsys, "simulate", "--span", "20", "--frequency", "6.0", "--mass", "10000",
                         "--damping", "0.02", "--train", "quarter-car", "--speeds", "100,120", "--fs", "200",
                         "--irregularity", "none", "--noise", "0", "--workers", "2", "--out", str(tmp_path), "-q")
    assert code == 0, err
    m = json.loads((tmp_path / "manifest.json").read_text())
    assert m["bridge"]["frequency_hz"] == pytest.approx(6.0)
    assert len(m["crossings"]) == 2


@pytest.mark.slow
def test_simulate_on_dask_in_process_cluster(capsys, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(processes=False, n_workers=1, threads_per_worker=1,
                                  dashboard_address=None) as cluster:
        code, out, err = run(capsys, "simulate", "--bridge", "fictitious-5", "--train", "quarter-car",
                             "--speeds", "80,90,100", "--fs", "200", "--noise", "0", "--out", str(tmp_path),
                             "--scheduler", cluster.scheduler_address, "-q")
    assert code == 0, err
    assert len(json.loads((tmp_path / "manifest.json").read_text())["crossings"]) == 3


@pytest.mark.parametrize("argv, message", [
    (["--span", "-3", "--frequency", "4", "--mass", "7000", "--damping", "0.02"], "span_m"),
    (["--bridge", "nope"], "unknown bridge preset"),
    (["--train", "nope"], "unknown train preset"),
    (["--speeds", "0"], "must be > 0"),
    (["--speeds", "a:b"], "cannot read speeds"),
    (["--irregularity", "bumpy"], "bumpy"),
    (["--channels", "b99_front"], "unknown channel"),
    (["--span", "30"], "also needs"),
])
def test_simulate_bad_arguments_one_line_exit_2(capsys, tmp_path, argv, message):
    base = ["simulate", "--out", str(tmp_path / "o"), "--workers", "1"]
    if "--speeds" not in argv:
        base += ["--speeds", "100"]
    code, out, err = run(capsys, *base, *argv)
    assert code == 2
    assert err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "o" / "manifest.json").exists()


def test_simulate_unwritable_folder(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, out, err = run(capsys, "simulate", "--speeds", "100", "--out", str(blocker / "sub"))
    assert code == 2 and err.count("\n") == 1


def test_usage_error_is_one_line(capsys):
    code, out, err = run(capsys, "simulate", "--bogus")
    assert code == 2 and err.count("\n") == 1


def test_speeds_table_and_json(capsys):
    code, out, err = run(capsys, "speeds", "--frequency", "4.52", "--span", "33.3", "--spacing", "17.5",
                         "--runs", "135,150", "--json")
    assert code == 0
    doc = json.loads(out)
    res = {c["order"]: c["speed_kmh"] for c in doc["resonance"]}
    assert res[1] == pytest.approx(17.5 * 4.52 * 3.6) and res[2] == pytest.approx(17.5 * 4.52 * 3.6 / 2)
    canc = {c["order"]: c["speed_kmh"] for c in doc["cancellation"]}
    assert canc[3] == pytest.approx(2 * 33.3 * 4.52 / 7 * 3.6)      # 154.8 km/h, (2i+1) numbering
    code, out, err = run(capsys, "speeds", "--frequency", "4.52", "--span", "33.3", "--spacing", "17.5")
    assert code == 0 and "2·L·n1/(2i+1)" in out
    code, out, err = run(capsys, "speeds", "--frequency", "-1", "--span", "33.3", "--spacing", "17.5")
    assert code == 2 and err.count("\n") == 1


@pytest.mark.slow
def test_identify_json_contract(capsys, two_runs, tmp_path):
    files = two_runs
    code, out, err = run(capsys, "identify", *files, "--json", "--plot", str(tmp_path / "fig"))
    doc = json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} in the JSON"))   # strict JSON: no NaN
    assert code == (1 if doc["frequency_hz"] is None else 0), err                     # 1: refused
    assert {"frequency_hz", "uncertainty_hz", "runs", "method", "unloaded"} <= set(doc)
    figures = list((tmp_path / "fig").iterdir())
    assert figures and not [p for p in figures if p.name.startswith(".")]       # renamed into place, none left
    assert doc["unloaded"]["frequency_hz"] is None and doc["unloaded"]["reason"]   # not weighed: says so
    assert doc["version"] == 2 and doc["refers_to"] == doc["loaded"]["refers_to"]  # so the answer is the loaded one
    # the train's model (the crossings' own, or named) without the bridge's mass: two runs make no bridge fit,
    # so nothing weighs the bridge
    code, out, err = run(capsys, "identify", *files, "--json", "--train-model", "articulated-004")
    assert code == (1 if json.loads(out)["frequency_hz"] is None else 0), err
    unloaded = json.loads(out)["unloaded"]
    assert unloaded["frequency_hz"] is None and unloaded["bridge_mass_kg_m"] is None
    assert "not weighed" in unloaded["reason"] and "at least 3" in unloaded["reason"]
    assert len(doc["runs"]) == 2 and doc["runs"][0]["bogies"]
    if doc["frequency_hz"] is None:
        assert doc["reason"]                                   # a null always says why
    assert (tmp_path / "fig" / "identification.png").exists()
    stem = Path(files[0]).stem
    for suffix in ("_time.png", "_spectra.png", "_scalogram.png"):
        assert (tmp_path / "fig" / (stem + suffix)).stat().st_size > 10_000


def test_identify_bad_inputs(capsys, tmp_path):
    (tmp_path / "plain.csv").write_text("t,a\n0,1\n1,2\n")
    code, out, err = run(capsys, "identify", str(tmp_path / "plain.csv"))
    assert code == 2 and err.count("\n") == 1 and "column map" in err
    code, out, err = run(capsys, "identify", str(tmp_path / "missing.csv"))
    assert code == 2 and err.count("\n") == 1
    code, out, err = run(capsys, "identify", str(tmp_path))
    assert code == 2 and err.count("\n") == 1
    code, out, err = run(capsys, "identify", str(tmp_path / "plain.csv"), "--unsprung-mass", "1800")
    assert code == 2 and err.count("\n") == 1 and "needs --bridge-mass" in err
    code, out, err = run(capsys, "identify", str(tmp_path / "plain.csv"), "--unsprung-mass", "-1",
                         "--bridge-mass", "9000")
    assert code == 2 and err.count("\n") == 1 and "positive mass" in err
    for extra, says in ((["--train-model", "no-such-train", "--bridge-mass", "9000"], "unknown train preset"),
                        (["--train-model", str(tmp_path / "none.toml"), "--bridge-mass", "9000"], "does not exist"),
                        (["--train-model", "shinkansen-8", "--unsprung-mass", "1800", "--bridge-mass", "9000"],
                         "not both"),
                        (["--train-model", "none", "--bridge-mass", "9000"], "which --train-model none turns off"),
                        (["--train-model", "None", "--mass-uncertainty", "0.1"], "which --train-model none turns off"),
                        (["--unsprung-mass", "1800", "--bridge-mass", "9000", "--mass-uncertainty", "-0.1"],
                         "fraction in [0, 1)")):
        code, out, err = run(capsys, "identify", str(tmp_path / "plain.csv"), *extra)
        assert code == 2 and err.count("\n") == 1 and says in err, (extra, err)


@pytest.mark.slow
def test_map_writes_image_and_data(capsys, sweep_folder, tmp_path):
    files = sorted(str(p) for p in sweep_folder.glob("crossing_*.npz"))
    code, out, err = run(capsys, "map", *files, "-c", "b2_front", "--fmax", "20", "--out", str(tmp_path / "m.png"))
    assert code == 0, err
    assert (tmp_path / "m.png").stat().st_size > 10_000 and (tmp_path / "m.npz").exists()
    from ishm.maps import SpeedFrequencyMap

    fmap = SpeedFrequencyMap.from_npz(tmp_path / "m.npz")
    assert list(fmap.speeds_kmh) == [140.0, 180.0, 220.0, 260.0]
    code, out, err = run(capsys, "map", *files, "-c", "nope", "--out", str(tmp_path / "m.png"))
    assert code == 2 and err.count("\n") == 1


@pytest.mark.slow
def test_simulate_npz_is_read_by_identify(capsys, two_runs):
    files = two_runs                                           # written by ishm simulate --format npz
    assert len(files) == 2
    code, out, err = run(capsys, "identify", *files, "--json")
    assert code == (1 if json.loads(out)["frequency_hz"] is None else 0), err
    assert len(json.loads(out)["runs"]) == 2


def test_bad_simulate_arguments_leave_nothing_behind(capsys, tmp_path):
    # validation happens before the output folder is created or any work is done
    for extra in (["--channels", "nope"], ["--precision", "30"]):
        out = tmp_path / "o"
        code, _, err = run(capsys, "simulate", "--speeds", "100", "--out", str(out), "--workers", "1", *extra)
        assert code == 2 and err.count("\n") == 1
        assert not out.exists()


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
    assert sorted(p.name for p in out_png.parent.iterdir()) == ["map.npz", "map.png"]     # no temporaries left


# ----------------------------------------------------------------------- ishm coherence

@pytest.fixture()
def noise_files(tmp_path):
    """Three runs at 200 Hz: white noise a, and b = a + independent white noise of equal variance (coherence 1/2)."""
    from ishm import Channel, Crossing, TrainGeometry
    from ishm.io import write_crossing_npz

    geo = TrainGeometry([0.0, 2.5, 17.5, 20.0], axle_bogies=(1, 1, 2, 2), bogie_spacing_m=17.5)
    files = []
    for k, n in enumerate([3000, 3600, 4200]):
        rng = np.random.default_rng([0, k])
        a = rng.standard_normal(n)
        b = a + rng.standard_normal(n)
        run = Crossing(np.column_stack([a, b]), 200.0, (Channel("a", "bogie", 2), Channel("b", "bogie", 2)),
                       speed_kmh=100.0, entry_time_s=1.0, span_m=20.0, train=geo)
        files.append(str(write_crossing_npz(run, tmp_path / f"run{k}.npz")))
    return files


def test_coherence_json_and_figure(noise_files, tmp_path, capsys):
    fig = tmp_path / "coh.png"
    assert main(["coherence", *noise_files, "-a", "a", "-b", "b", "--window", "whole", "--frequency", "20",
                 "--out", str(fig), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["format"] == "ishm-coherence" and d["n_runs"] == 3 and d["window"] == "whole"
    assert d["at_n1"]["frequency_hz"] == 20.0 and d["at_n1"]["from"] == "given (--frequency)"
    assert d["at_n1"]["coherence"] == pytest.approx(0.5, abs=0.15) and d["at_n1"]["significant"] is True
    assert fig.stat().st_size > 0 and not list(tmp_path.glob(".*part"))
    assert main(["coherence", *noise_files, "-a", "a", "-b", "b", "--window", "whole"]) == 0
    text = capsys.readouterr().out
    assert "3 runs" in text and "chance level (95 %)" in text and "at n1" not in text


@pytest.mark.parametrize("extra, match", [
    (["-a", "a"], "give -b CHANNEL or --excitation"),
    (["-a", "a", "-b", "zz", "--window", "whole"], "no channel 'zz'"),
    (["-a", "a", "-b", "b", "--window", "whole", "--out", "fig.txt"], "must end in .png"),
    (["-a", "a", "-b", "b", "--window", "whole", "--frequency", "-1"], "positive frequency"),
])
def test_coherence_bad_input_one_line_exit_2(noise_files, capsys, extra, match):
    assert main(["coherence", *noise_files, *extra]) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1


def test_coherence_one_file_is_not_enough(noise_files, capsys):
    assert main(["coherence", noise_files[0], "-a", "a", "-b", "b", "--window", "whole"]) == 2
    assert "at least 2 crossings (got 1)" in capsys.readouterr().err


def test_coherence_out_creates_missing_folders_as_the_other_commands_do(noise_files, tmp_path, capsys):
    fig = tmp_path / "new" / "deeper" / "c.png"
    assert main(["coherence", *noise_files, "-a", "a", "-b", "b", "--window", "whole", "--out", str(fig)]) == 0
    out = capsys.readouterr().out
    assert fig.stat().st_size > 0 and not list(fig.parent.glob(".*part"))
    lines = out.splitlines()
    assert lines[0].startswith("coherence of a and b") and lines[-1] == f"wrote {fig}"   # the answer first


def test_coherence_out_under_a_file_is_refused_before_any_work(noise_files, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code = main(["coherence", *noise_files, "-a", "a", "-b", "b", "--window", "whole",
                 "--out", str(blocker / "c.png")])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and err.count("\n") == 1 and "--out" in err and "is a file" in err
    assert blocker.read_text() == "x"


def test_coherence_answer_stands_when_its_figure_cannot_be_written(noise_files, tmp_path, capsys, monkeypatch):
    import ishm.plotting

    def refuse(fig, path, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(ishm.plotting, "save_figure", refuse)
    fig = tmp_path / "c.png"
    code = main(["coherence", *noise_files, "-a", "a", "-b", "b", "--window", "whole", "--out", str(fig), "--json"])
    out, err = capsys.readouterr()
    assert code == 2 and json.loads(out)["n_runs"] == 3
    assert err.count("\n") == 1 and "No space left" in err and "answer above stands" in err
    assert not fig.exists()


def test_a_bare_ishm_says_in_one_line_that_a_command_is_required(capsys):
    from ishm.cli import COMMANDS

    code, out, err = run(capsys)
    assert code == 2 and out == ""
    assert err == f"ishm: a command is required: {', '.join(COMMANDS)} (see 'ishm --help')\n"
    for command in COMMANDS:                          # every command listed is one, and none is missing
        assert run(capsys, command, "--help")[0] == 0
    assert set(re.findall(r"^    ([\w-]+)(?: |$)", run(capsys, "--help")[1], re.M)) == set(COMMANDS)


def test_an_identification_from_the_command_line_imports_no_scipy():
    # the command's own modules and the identification's: scipy's import would be a large share
    # of a small campaign's time (docs/history.md)
    code = ("import sys; import ishm.cli, ishm.commands.identify, ishm.identification, ishm.io.inputs; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'scipy'))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"
