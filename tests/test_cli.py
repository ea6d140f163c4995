"""The command line: calls main([...]) as a user would, checks outputs and errors."""

import json
from pathlib import Path

import numpy as np
import pytest

import sim
from ishm import read_crossing
from ishm.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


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


def test_simulate_custom_bridge_and_process_pool(capsys, tmp_path):
    code, out, err = run(capsys, "simulate", "--span", "20", "--frequency", "6.0", "--mass", "10000",
                         "--damping", "0.02", "--train", "quarter-car", "--speeds", "100,120", "--fs", "200",
                         "--irregularity", "none", "--noise", "0", "--workers", "2", "--out", str(tmp_path), "-q")
    assert code == 0, err
    m = json.loads((tmp_path / "manifest.json").read_text())
    assert m["bridge"]["frequency_hz"] == pytest.approx(6.0)
    assert len(m["crossings"]) == 2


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


def test_demo_runs_end_to_end(capsys, tmp_path):
    code, out, err = run(capsys, "demo", "--out", str(tmp_path), "--workers", "1", "-q")
    assert code == 0, err
    for fig in ("spectra_b2.png", "map_b2_front.png", "scalogram_b2_135kmh.png", "time_history_135kmh.png",
                "identification.png"):
        assert (tmp_path / fig).stat().st_size > 10_000, fig
    assert len(list((tmp_path / "crossings").glob("*.csv"))) == 21
    doc = json.loads((tmp_path / "identification_given_bridge_mass.json").read_text())
    assert "frequency_hz" in doc and (doc["frequency_hz"] is not None or doc["reason"])
    # given the train's model and the deck's mass, the demo's unloaded estimate is the bridge's design
    # n1 (4.52 Hz) within 1 % (measured 4.525 Hz)
    assert doc["unloaded"]["frequency_hz"] == pytest.approx(sim.bridge_preset("steel-33").frequency_hz, rel=0.01)
    assert doc["unloaded"]["mass_model"] == "train model articulated-004"
    assert doc["frequency_hz"] == doc["unloaded"]["frequency_hz"]           # the answer is the unloaded n1
    # and by default, the train's model from the crossings and no deck mass, the deck is weighed from its
    # response (measured 7905 kg/m against the design's 7188, +10 %) and the unloaded estimate stays within
    # 1 % (measured 4.517 Hz)
    default = json.loads((tmp_path / "identification.json").read_text())
    assert default["frequency_hz"] == default["unloaded"]["frequency_hz"]
    weighed = default["unloaded"]
    assert weighed["mass_model"] == "train model articulated-004 from the crossings"
    # on 33 m the loaded frequency stays within 0.3 % (1σ) over the passage: the added-mass correction
    assert weighed["loaded_frequency_spread"] < 0.01 and weighed["method"] == "added-mass correction"
    assert weighed["bridge_mass_from"].startswith("weighed")
    assert weighed["bridge_mass_kg_m"] == pytest.approx(sim.bridge_preset("steel-33").mass_per_length_kg_m, rel=0.3)
    assert weighed["frequency_hz"] == pytest.approx(sim.bridge_preset("steel-33").frequency_hz, rel=0.01)


def test_identify_json_contract(capsys, tmp_path):
    code, out, err = run(capsys, "simulate", "--bridge", "fictitious-11", "--speeds", "120,160", "--fs", "250",
                         "--channels", "bogies", "--workers", "1", "--out", str(tmp_path), "-q")
    assert code == 0, err
    files = sorted(str(p) for p in tmp_path.glob("crossing_*.csv"))
    code, out, err = run(capsys, "identify", *files, "--json", "--plot", str(tmp_path / "fig"))
    doc = json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} in the JSON"))   # strict JSON: no NaN
    assert code == (1 if doc["frequency_hz"] is None else 0), err                     # 1: refused
    assert {"frequency_hz", "uncertainty_hz", "runs", "method", "unloaded"} <= set(doc)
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


def test_map_writes_image_and_data(capsys, tmp_path):
    code, out, err = run(capsys, "simulate", "--bridge", "fictitious-11", "--speeds", "120:180:20", "--fs", "200",
                         "--channels", "b2_front", "--workers", "1", "--out", str(tmp_path), "-q")
    assert code == 0, err
    files = sorted(str(p) for p in tmp_path.glob("crossing_*.csv"))
    code, out, err = run(capsys, "map", *files, "-c", "b2_front", "--fmax", "20", "--out", str(tmp_path / "m.png"))
    assert code == 0, err
    assert (tmp_path / "m.png").stat().st_size > 10_000 and (tmp_path / "m.npz").exists()
    from ishm.maps import SpeedFrequencyMap

    fmap = SpeedFrequencyMap.from_npz(tmp_path / "m.npz")
    assert list(fmap.speeds_kmh) == [120.0, 140.0, 160.0, 180.0]
    code, out, err = run(capsys, "map", *files, "-c", "nope", "--out", str(tmp_path / "m.png"))
    assert code == 2 and err.count("\n") == 1


def test_simulate_npz_is_read_by_identify(capsys, tmp_path):
    code, out, err = run(capsys, "simulate", "--bridge", "fictitious-11", "--speeds", "120,160", "--fs", "200",
                         "--channels", "bogies", "--format", "npz", "--workers", "1", "--out", str(tmp_path), "-q")
    assert code == 0, err
    files = sorted(str(p) for p in tmp_path.glob("crossing_*.npz"))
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
