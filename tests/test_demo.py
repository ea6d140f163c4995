"""ishm.demo: `ishm demo` simulates its campaign and identifies the bridge, end to end."""

import json

import pytest

import sim
from ishm.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.slow
def test_demo_runs_end_to_end(capsys, tmp_path):
    code, out, err = run(capsys, "demo", "--out", str(tmp_path), "--workers", "1", "-q")
    assert code == 0, err
    for fig in ("spectra_b2.png", "map_b2_front.png", "scalogram_b2_135kmh.png", "time_history_135kmh.png",
                "identification.png"):
        assert (tmp_path / fig).stat().st_size > 10_000, fig
    assert len(list((tmp_path / "crossings").glob("*.csv"))) == 21
    assert not list(tmp_path.rglob(".*.part"))                          # every file written atomically
    doc = json.loads((tmp_path / "identification_given_bridge_mass.json").read_text())
    assert "frequency_hz" in doc and (doc["frequency_hz"] is not None or doc["reason"])
    # given the train's model and the deck's mass, the demo's unloaded estimate is the bridge's design
    # n1 (4.52 Hz) within 1 % (measured 4.525 Hz)
    assert doc["unloaded"]["frequency_hz"] == pytest.approx(sim.bridge_preset("steel-33").frequency_hz, rel=0.01)
    assert doc["unloaded"]["mass_model"] == "train model articulated-004"
    assert doc["frequency_hz"] == doc["unloaded"]["frequency_hz"]           # the answer is the unloaded n1
    # and by default, the train's model from the crossings and no deck mass, the deck is weighed from its
    # response (measured 7807 kg/m against the design's 7188, +9 %) and the unloaded estimate stays within
    # 1 % (measured 4.519 Hz)
    default = json.loads((tmp_path / "identification.json").read_text())
    assert default["frequency_hz"] == default["unloaded"]["frequency_hz"]
    weighed = default["unloaded"]
    assert weighed["mass_model"] == "train model articulated-004 from the crossings"
    # on 33 m the loaded frequency stays within 0.3 % (1σ) over the passage: the added-mass correction
    assert weighed["loaded_frequency_spread"] < 0.01 and weighed["method"] == "added-mass correction"
    assert weighed["bridge_mass_from"].startswith("weighed")
    assert weighed["bridge_mass_kg_m"] == pytest.approx(sim.bridge_preset("steel-33").mass_per_length_kg_m, rel=0.3)
    assert weighed["frequency_hz"] == pytest.approx(sim.bridge_preset("steel-33").frequency_hz, rel=0.01)
    # the coherence of a bogie with the axles' load on the bridge at the loaded answer is significant with the
    # bogie on the bridge and not with it on the approach (measured 0.073 and 0.013, chance level 0.021)
    coherence = default["evidence"]["coherence"]
    assert coherence["frequency_hz"] == pytest.approx(default["loaded"]["frequency_hz"])
    assert coherence["on_bridge"]["significant"] and not coherence["approach"]["significant"]
    assert coherence["supports_bridge"]
