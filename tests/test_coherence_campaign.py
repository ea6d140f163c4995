"""Tests of the campaign coherence (averaged across runs) and the coherence evidence.

Analytic truths on white noise: for ``b = a + n`` with independent white ``a``
and ``n`` of equal variance the coherence is 1/2 at every frequency; for
independent signals about a fraction alpha of the bins exceed the chance
level.  A small simulated campaign checks that a bogie is coherent with the
axle load on the bridge at n1 and not on the approach.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import sim
from ishm.coherence import (SEGMENTS_IN_SHORTEST, campaign_coherence, coherence_evidence,
                            coherence_significance, effective_segments)
from ishm.crossing import Channel, Crossing, TrainGeometry
from ishm.errors import ParameterError
from sim.simulate import Irregularity, SimulationSettings, simulate

FS_HZ = 200.0


def _noise_runs(lengths, *, coupled: bool, seed: int = 0, fs_hz: float = FS_HZ, entry_time_s: float = 1.0):
    """Runs with channels a (white) and b (a + independent white noise of equal variance, or independent)."""
    geo = TrainGeometry([0.0, 2.5, 17.5, 20.0], axle_bogies=(1, 1, 2, 2), bogie_spacing_m=17.5)
    runs = []
    for k, n in enumerate(lengths):
        rng = np.random.default_rng([seed, k])
        a = rng.standard_normal(n)
        b = (a if coupled else 0.0) + rng.standard_normal(n)
        runs.append(Crossing(np.column_stack([a, b]), fs_hz, (Channel("a", "bogie", 2), Channel("b", "bogie", 2)),
                             speed_kmh=100.0, entry_time_s=entry_time_s, span_m=20.0, train=geo))
    return runs


def test_equal_power_coupling_gives_one_half_everywhere():
    # C = SNR / (1 + SNR) = 1/2; the estimate's bias and spread are ~1/K with K ~ 400 segments
    runs = _noise_runs([3000, 3600, 4200, 4800], coupled=True)
    c = campaign_coherence(runs, "a", "b", window="whole")
    inner = (c.f_hz > 2.0) & (c.f_hz < 98.0)
    assert np.mean(c.coherence[inner]) == pytest.approx(0.5, abs=0.02)
    assert np.all(c.coherence[inner] > c.significance)


def test_independent_noise_exceeds_the_chance_level_in_about_alpha_of_the_bins():
    runs = _noise_runs([3000, 3600, 4200, 4800], coupled=False, seed=3)
    c = campaign_coherence(runs, "a", "b", window="whole", alpha=0.05)
    # bins 4x oversampled by the padding: count only every 4th (independent) bin
    independent = c.coherence[4:-4:4]
    assert np.mean(independent > c.significance) < 0.10           # expected 0.05 (binomial sd 0.014)


def test_default_segments_counts_and_chance_level():
    lengths = [600, 900, 1500]
    c = campaign_coherence(_noise_runs(lengths, coupled=True), "a", "b", window="whole")
    nper = 2 * (min(lengths) // (SEGMENTS_IN_SHORTEST + 1))
    assert c.nperseg == nper == 200 and c.nfft == 4 * nper
    per_run = [(n - nper) // (nper // 2) + 1 for n in lengths]       # 5, 8, 14 half-overlapping segments
    assert per_run[0] == SEGMENTS_IN_SHORTEST and c.n_segments == sum(per_run)
    n_eff = sum(effective_segments(k, nper) for k in per_run)
    assert c.n_effective == pytest.approx(n_eff, rel=1e-12)
    assert c.significance == pytest.approx(1 - 0.05 ** (1 / (n_eff - 1)), rel=1e-12)
    assert c.significance == coherence_significance(n_eff)
    assert c.resolution_hz == pytest.approx(FS_HZ / nper) and c.n_runs == 3
    json.dumps(c.to_dict(), allow_nan=False)


def test_bad_inputs_are_one_line_parameter_errors():
    runs = _noise_runs([600, 600], coupled=True)
    cases = [
        (dict(crossings=runs[:1], channel_a="a", channel_b="b", window="whole"), "at least 2 crossings"),
        (dict(crossings=runs, channel_a="a", channel_b="nope", window="whole"), "no channel 'nope'"),
        (dict(crossings=runs, channel_a="a", channel_b="b", excitation=True), "exactly one"),
        (dict(crossings=runs, channel_a="a", window="whole"), "exactly one"),
        (dict(crossings=runs, channel_a="a", channel_b="b", window="free"), "must be one of"),
        (dict(crossings=runs, channel_a="a", channel_b="b", window="whole", bogie=2), "applies only"),
        (dict(crossings=runs, channel_a="a", channel_b="b", window="whole", nperseg=4), "nperseg"),
    ]
    for kwargs, match in cases:
        with pytest.raises(ParameterError, match=match) as info:
            campaign_coherence(**kwargs)
        assert "\n" not in str(info.value) and "np." not in str(info.value)
    other_rate = _noise_runs([600], coupled=True, fs_hz=100.0)
    with pytest.raises(ParameterError, match="different rates"):
        campaign_coherence(runs + other_rate, "a", "b", window="whole")
    with pytest.raises(ParameterError, match="positive frequency"):
        coherence_evidence(runs, float("nan"))


def test_leading_bogie_approach_has_no_load_on_the_span_and_is_skipped():
    # b1 leads: while it approaches, no axle is on the span, so the excitation is zero there
    runs = _noise_runs([1400, 1400, 1400], coupled=True, entry_time_s=2.0)
    with pytest.raises(ParameterError, match="no axle is on the span"):
        campaign_coherence(runs, "a", excitation=True, window="approach", bogie=1)


@pytest.mark.slow
def test_demo_like_campaign_is_coherent_with_the_axle_load_at_n1_on_the_bridge_only():
    # a smaller version of the demo: steel-33 and the articulated train (reversed, 3 % scatter), track
    # irregularity, wheel roughness and noise, seven speeds at fs 500 Hz
    bridge = sim.bridge_preset("steel-33")
    train = sim.train_preset("articulated-004").with_scatter(0.03, seed=1)
    settings = SimulationSettings(fs_hz=500.0, channels=("bogies",), noise_rms_m_s2=0.0049, direction="reverse",
                                  irregularity=Irregularity("german-low", (1.0, 80.0), wheel_roughness=0.1, seed=1),
                                  seed=1)
    runs = simulate(bridge, train, [110, 125, 140, 155, 170, 185, 200], settings, workers=1)
    ev = coherence_evidence(runs, bridge.frequency_hz)
    d = ev.to_dict()
    assert d["channel"] == "b2_front" and d["on_bridge"]["n_runs"] == 7 and d["approach"]["n_runs"] == 7
    assert d["on_bridge"]["significant"] and not d["approach"]["significant"]
    assert d["on_bridge"]["coherence"] > 1.3 * d["on_bridge"]["significance"]       # measured 0.106 vs 0.067
    assert d["approach"]["coherence"] < 0.5 * d["approach"]["significance"]          # measured 0.017
    assert d["supports_bridge"] is True
    text = json.dumps(d, allow_nan=False)

    def plain(v):
        return v is None or type(v) in (str, bool, int, float) or (
            type(v) is list and all(map(plain, v))) or (type(v) is dict and all(map(plain, v.values())))

    assert plain(json.loads(text)) and plain(d)


# ---------------------------------------------------------------------------
# ishm coherence
# ---------------------------------------------------------------------------
@pytest.fixture()
def noise_files(tmp_path):
    from ishm.io import write_crossing_npz

    runs = _noise_runs([3000, 3600, 4200], coupled=True)
    return [str(write_crossing_npz(c, tmp_path / f"run{k}.npz")) for k, c in enumerate(runs)]


def test_cli_json_and_figure(noise_files, tmp_path, capsys):
    from ishm.cli import main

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
def test_cli_bad_input_one_line_exit_2(noise_files, capsys, extra, match):
    from ishm.cli import main

    assert main(["coherence", *noise_files, *extra]) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1


def test_cli_one_file_is_not_enough(noise_files, capsys):
    from ishm.cli import main

    assert main(["coherence", noise_files[0], "-a", "a", "-b", "b", "--window", "whole"]) == 2
    assert "at least 2 crossings (got 1)" in capsys.readouterr().err


def test_plot_coherence_draws_chance_levels_and_the_frequency():
    from ishm.plotting import plot_coherence

    runs = _noise_runs([3000, 3600], coupled=True)
    a = campaign_coherence(runs, "a", "b", window="whole")
    fig = plot_coherence([a], frequency_hz=20.0, frequency_label="n1 20.00 Hz")
    ax = fig.axes[0]
    flat = [float(line.get_ydata()[0]) for line in ax.lines if len(set(line.get_ydata())) == 1]
    assert a.significance in flat
    assert any(set(line.get_xdata()) == {20.0} for line in ax.lines)
    assert "n1 20.00 Hz" in [t.get_text() for t in ax.get_legend().get_texts()]
    assert ax.get_ylim()[1] <= 1.0
