"""The robustness curve's figures and the off-grid benchmark's field tier (benchmarks/identify_*.py)."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import identify_offgrid as offgrid  # noqa: E402
import identify_robustness as robustness  # noqa: E402


def _campaign(n1_hz, frequency_hz, uncertainty_hz, plain=False):
    key = robustness.point_key(20.0, "on")
    return {"plain": plain, "n1_hz": n1_hz,
            "answers": {key: {"frequency_hz": frequency_hz, "uncertainty_hz": uncertainty_hz, "reason": ""}}}


def test_point_figures_count_what_the_table_says():
    # four bridges at n1 = 10 Hz: +1 % (±0.1 Hz, inside 2σ), +3 % (±0.1 Hz, outside),
    # +10 % (off by > 5 %), a null; and a plain-track campaign answered
    campaigns = [_campaign(10.0, 10.1, 0.1), _campaign(10.0, 10.3, 0.1), _campaign(10.0, 11.0, 0.1),
                 _campaign(10.0, None, None), _campaign(200.0, 150.0, 1.0, plain=True)]
    f = robustness.point_figures(campaigns, robustness.point_key(20.0, "on"))
    assert (f["bridges"], f["answered"], f["nulls"], f["off"], f["plain"], f["plain_answered"]) == (4, 3, 1, 1, 1, 1)
    assert f["median_pct"] == pytest.approx(3.0, rel=1e-9)
    assert f["within_share"] == pytest.approx(0.25) and f["coverage"] == pytest.approx(1 / 3)


def test_the_field_tier_sets_the_realism_it_states_and_the_ideal_tier_none():
    spec = offgrid.draw(1, 0)
    train = offgrid.sim.train_from(offgrid.train_source(spec["train"]))
    ideal = offgrid.campaign_settings(spec, train).to_dict()
    assert "payload_kg" not in ideal and "trainset_scatter_per_run" not in ideal
    assert "out_of_round" not in ideal["irregularity"] and "wheel_roughness_per_run" not in ideal["irregularity"]
    field = offgrid.campaign_settings(spec, train, offgrid.FIELD)
    irr = field.irregularity
    assert (irr.wheel_roughness, irr.wheel_roughness_per_run) == (0.2, True)
    assert irr.wheel_roughness_level_band_m == (1.0, 10.0)
    amp = np.asarray(irr.out_of_round.amplitudes_m)
    assert amp.shape == (len(train.wheelsets), 3) and np.all((amp >= 1e-5) & (amp <= 1e-4))
    assert field.payload_kg == (0.0, 15000.0) and field.trainset_scatter_per_run == 0.03
    assert robustness.realism(0.0, "off") == offgrid.Realism()
