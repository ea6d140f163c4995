"""What `ishm simulate` announces and writes: the estimate, the limits and --yes, file modes, messages."""

import json
import os
import stat

import numpy as np
import pytest

import sim
import sim.estimate
from ishm import read_crossing
from ishm.cli import main
from ishm.crossing import Channel, Crossing
from ishm.errors import ParameterError
from ishm.io import write_crossing, write_crossing_npz
from ishm.io.atomic import atomic_write, remove_temporaries
from sim.estimate import MAX_CROSSINGS, estimate_sweep
from sim.simulate import Irregularity, SimulationSettings, check_speeds, parse_speeds, simulate_to_folder


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


# ----------------------------------------------------------------------- the estimate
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


# ----------------------------------------------------------------------- file modes
def _tiny_crossing() -> Crossing:
    return Crossing(data=np.arange(6.0).reshape(3, 2), fs_hz=100.0, t0_s=0.0,
                    channels=[Channel("b1_front", "bogie", 1, "front", 1.0, "acceleration", "m/s2"),
                              Channel("b2_front", "bogie", 2, "front", 1.0, "acceleration", "m/s2")])


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_written_files_get_the_umask(tmp_path, umask, mode):
    previous = os.umask(umask)
    try:
        write_crossing(_tiny_crossing(), tmp_path / "c.csv")
        write_crossing_npz(_tiny_crossing(), tmp_path / "c.npz")
        simulate_to_folder(sim.bridge_preset("fictitious-5", n_modes=1), sim.train_preset("quarter-car"), [150.0],
                           tmp_path / "sweep", SimulationSettings(fs_hz=100), workers=1)
    finally:
        os.umask(previous)
    files = [tmp_path / "c.csv", tmp_path / "c.npz", *sorted((tmp_path / "sweep").iterdir())]
    assert len(files) == 4                                   # the crossing and the manifest, nothing else
    assert {f.name: stat.S_IMODE(f.stat().st_mode) for f in files} == {f.name: mode for f in files}


def test_atomic_write_leaves_nothing_on_error(tmp_path):
    target = tmp_path / "a.txt"
    with pytest.raises(RuntimeError):
        with atomic_write(target, "w") as fh:
            fh.write("half")
            raise RuntimeError("stop")
    assert list(tmp_path.iterdir()) == []
    target.write_text("old")
    with pytest.raises(KeyboardInterrupt):
        with atomic_write(target) as fh:
            fh.write(b"new, half written")
            raise KeyboardInterrupt
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"] and target.read_text() == "old"
    with atomic_write(target, "w", encoding="utf-8") as fh:
        fh.write("new")
    assert target.read_text() == "new"


def test_remove_temporaries_removes_only_those_of_the_given_names(tmp_path):
    for name in (".a.csv.0123abcd.part", ".b.csv.0123abcd.part", "a.csv", ".a.csv.notours"):
        (tmp_path / name).write_text("x")
    assert remove_temporaries(tmp_path, ["a.csv"]) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == [".a.csv.notours", ".b.csv.0123abcd.part", "a.csv"]


# ----------------------------------------------------------------------- messages
def test_bad_speed_messages_show_plain_numbers(capsys, tmp_path):
    code, _, err = run(capsys, "simulate", "--speeds", "-100", "--out", str(tmp_path / "o"))
    assert code == 2
    assert err == "ishm: error: speed -100 km/h is not valid: speeds must be > 0 km/h\n"
    for bad in (lambda: parse_speeds("120,-2.5"), lambda: check_speeds(np.array([np.float64(-1.5)])),
                lambda: SimulationSettings(fs_hz=np.float64(-1.0)), lambda: Irregularity(scale=np.float32(-1))):
        with pytest.raises(ParameterError) as caught:
            bad()
        assert "np." not in str(caught.value) and "float64" not in str(caught.value), caught.value
