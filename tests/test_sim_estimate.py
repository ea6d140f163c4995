"""sim.estimate: the size and time of a sweep before it runs, and its limits (which `ishm simulate --yes` lifts)."""

import json

import pytest

import sim
import sim.estimate
from ishm import read_crossing
from ishm.cli import main
from sim.estimate import MAX_CROSSINGS, estimate_sweep
from sim.simulate import Irregularity, SimulationSettings, simulate_to_folder


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.slow
@pytest.mark.parametrize("file_format", ["csv", "npz"])
def test_estimate_matches_the_written_sweep(tmp_path, file_format):
    bridge, train = sim.bridge_preset("steel-33"), sim.train_preset("articulated-004")
    settings = SimulationSettings(fs_hz=500, channels=("bogies",), irregularity=Irregularity(), noise_rms_m_s2=0.0049)
    speeds = [200.0, 300.0]
    estimate = estimate_sweep(bridge, train, speeds, settings, file_format=file_format, workers=1)
    simulate_to_folder(bridge, train, speeds, tmp_path, settings, workers=1, file_format=file_format)
    files = sorted(tmp_path.glob(f"crossing_*.{file_format}"))
    crossings = [read_crossing(f) for f in files]
    # the record lengths follow exactly from the train, the span, the lead-in and the lead-out
    assert estimate.n_crossings == 2
    assert estimate.n_channels == crossings[0].data.shape[1]
    assert estimate.n_samples == sum(c.n_samples for c in crossings)
    # the size within 15 % (a CSV's digits depend on its values)
    assert estimate.bytes == pytest.approx(sum(f.stat().st_size for f in files), rel=0.15)
    assert estimate.seconds > 0
    assert "2 crossings" in estimate.describe() and file_format.upper() in estimate.describe()


def test_a_huge_sweep_is_refused_without_yes(capsys, tmp_path):
    out = tmp_path / "o"
    code, stdout, err = run(capsys, "simulate", "--speeds", "1:1000:0.01", "--out", str(out))
    assert code == 2
    assert err.count("\n") == 1, err
    assert "99901 crossings" in err and "--yes" in err and f"more than {MAX_CROSSINGS} crossings" in err
    assert not out.exists()


@pytest.mark.slow
def test_yes_runs_a_sweep_over_the_limits(capsys, tmp_path, monkeypatch):
    monkeypatch.setattr(sim.estimate, "MAX_CROSSINGS", 1)
    base = ["simulate", "--bridge", "fictitious-11", "--train", "quarter-car", "--speeds", "120,160", "--fs", "200",
            "--format", "npz", "--workers", "1"]
    out = tmp_path / "o"
    code, stdout, err = run(capsys, *base, "--out", str(out))
    assert code == 2 and err.count("\n") == 1 and "more than 1 crossings" in err, err
    assert not out.exists()
    code, stdout, err = run(capsys, *base, "--out", str(out), "--yes")
    assert code == 0, err
    assert err.splitlines()[0].startswith("ishm: simulating 2 crossings, about "), err
    assert len(json.loads((out / "manifest.json").read_text())["crossings"]) == 2
    code, stdout, err = run(capsys, *base, "--out", str(tmp_path / "q"), "--yes", "-q")
    assert code == 0 and err == "" and stdout == ""


def test_the_estimate_counts_the_workers_that_will_run():
    # one crossing is one batch, which execute runs in this process whatever --workers says
    bridge, train = sim.bridge_preset("fictitious-11"), sim.train_preset("quarter-car")
    settings = SimulationSettings(fs_hz=200)
    one = estimate_sweep(bridge, train, [120.0], settings, file_format="npz", workers=2)
    assert one.workers == 1 and one.describe().endswith("on 1 worker")
    three = estimate_sweep(bridge, train, [100.0, 120.0, 140.0], settings, file_format="npz", workers=2, n_batches=3)
    assert three.workers == 2 and three.describe().endswith("on 2 workers")
    assert estimate_sweep(bridge, train, [100.0, 120.0], settings, file_format="npz", workers=8).workers == 2


@pytest.mark.parametrize("workers", [0, -3, 1.5, True])
def test_library_functions_refuse_a_worker_count_below_one(tmp_path, workers):
    from ishm.errors import ParameterError
    from sim.execute import execute
    from sim.simulate import simulate

    bridge, train = sim.bridge_preset("fictitious-11"), sim.train_preset("quarter-car")
    settings = SimulationSettings(fs_hz=200)
    calls = [lambda: execute(abs, [1, 2], workers=workers),
             lambda: estimate_sweep(bridge, train, [120.0], settings, workers=workers),
             lambda: simulate(bridge, train, [120.0], settings, workers=workers, n_batches=1),
             lambda: simulate_to_folder(bridge, train, [120.0], tmp_path / "o", settings, workers=workers)]
    for call in calls:
        with pytest.raises(ParameterError, match=r"workers=.* must be a whole number of processes >= 1"):
            call()
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("command", [["simulate", "--speeds", "100"], ["demo"]])
@pytest.mark.parametrize("value", ["0", "-3", "two"])
def test_cli_refuses_workers_below_one_in_one_line(capsys, tmp_path, command, value):
    out = tmp_path / "o"
    code, stdout, err = run(capsys, *command, "--out", str(out), "--workers", value)
    assert code == 2 and stdout == "" and err.count("\n") == 1
    assert "--workers" in err and "number of processes >= 1" in err, err
    assert not out.exists()
