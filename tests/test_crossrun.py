"""Cross-run track cancellation and the cross-run identification, on small seeded campaigns.

Six runs of the articulated train (3 % bogie scatter, wheel roughness, noise)
over the same irregular track, with GPS-level errors put into the metadata
after simulation; once over a 17 m bridge and once over the same track with
a bridge so stiff that nothing of it reaches the bogies (plain track).
"""

import numpy as np
import pytest

import sim
from ishm.crossrun import cancel_track
from ishm.identification import identify
from sim.simulate import Irregularity, SimulationSettings, simulate

SPEEDS_KMH = [90.0, 110.0, 130.0, 150.0, 170.0, 190.0]
ENTRY_ERRORS_M = np.array([3.0, -2.0, 1.0, -4.0, 2.0, 0.0])
SPEED_ERRORS = np.array([0.005, -0.004, 0.003, -0.002, 0.0, 0.006])
N1_HZ = 7.3


def _campaign(bridge):
    st = SimulationSettings(fs_hz=400.0, channels=("bogies",), noise_rms_m_s2=0.0049, seed=11,
                            irregularity=Irregularity("german-low", (1.0, 80.0), wheel_roughness=0.1, seed=5))
    train = sim.train_preset("articulated-004").with_scatter(0.03, seed=3)
    runs = simulate(bridge, train, SPEEDS_KMH, st, workers=2)
    out = []
    for c, e, r in zip(runs, ENTRY_ERRORS_M, SPEED_ERRORS):
        out.append(c.replace(entry_time_s=c.entry_time_s + e / c.speed_m_s, speed_kmh=c.speed_kmh * (1 + r)))
    return out


@pytest.fixture(scope="module")
def bridge_campaign():
    return _campaign(sim.Bridge.from_frequency(17.0, N1_HZ, 10000.0, 0.015))


@pytest.fixture(scope="module")
def plain_campaign():
    return _campaign(sim.Bridge.from_frequency(17.0, 200.0, 1.0e6, 0.015, n_modes=1))


def _band_power_ratio(cc, k, band=(3.0, 15.0)):
    x, dx = cc.x_m, cc.x_m[1] - cc.x_m[0]
    v = cc.speed_m_s[k]

    def power(lo, hi):
        seg = cc.residual[k][(x >= lo) & (x <= hi)]
        f = np.fft.rfftfreq(seg.size, dx / v)
        p = np.abs(np.fft.rfft((seg - seg.mean()) * np.hanning(seg.size))) ** 2
        return p[(f >= band[0]) & (f <= band[1])].sum()

    return power(*cc.bridge_m) / power(*cc.control_m)


@pytest.mark.slow
def test_speed_and_position_errors_are_recovered_from_the_data(plain_campaign):
    cc = cancel_track(plain_campaign)
    # the refined speed undoes the reported error: (1 + r)(1 + correction) = 1, to 0.05 %
    np.testing.assert_allclose((1 + SPEED_ERRORS) * (1 + cc.speed_correction), 1.0, atol=5e-4)
    # the position frames are re-aligned relative to each other (the common offset cannot be known) to 0.3 m
    expected = -(ENTRY_ERRORS_M - ENTRY_ERRORS_M.mean())
    np.testing.assert_allclose(cc.offset_m, expected, atol=0.3)
    assert np.all(cc.match > 0.8) and cc.used.all()


@pytest.mark.slow
def test_track_cancels_off_the_bridge_and_on_plain_track(plain_campaign):
    cc = cancel_track(plain_campaign)
    x = cc.x_m
    for k in range(len(plain_campaign)):
        raw = np.nanstd(cc.mean[k][(x >= cc.bridge_m[0]) & (x <= cc.bridge_m[1])])
        res = np.nanstd(cc.residual[k][(x >= cc.bridge_m[0]) & (x <= cc.bridge_m[1])])
        assert res < 0.15 * raw                      # ≥ 85 % of the track response predicted on the "bridge"
        assert _band_power_ratio(cc, k) < 5.0        # and no more residual there than in the control window


@pytest.mark.slow
def test_the_bridge_stands_out_of_the_residual(bridge_campaign):
    cc = cancel_track(bridge_campaign)
    ratios = [_band_power_ratio(cc, k) for k in range(len(bridge_campaign))]
    assert min(ratios) > 20.0, ratios


@pytest.mark.slow
def test_plain_track_is_refused(plain_campaign):
    r = identify(plain_campaign, band_hz=(3.0, 15.0))
    assert r.method == "cross-run-model" and r.frequency_hz is None
    # nothing above the floor, alone or combined over the runs (Fisher's method)
    assert "the runs show no bridge-induced response above the track floor" in r.reason
    assert "0 significant on its own" in r.reason and r.candidate_hz is None


@pytest.mark.slow
def test_bridge_estimate(bridge_campaign):
    r = identify(bridge_campaign, band_hz=(3.0, 15.0))
    assert r.n_evidence == 6 and r.frequency_hz is not None, r.reason
    # the loaded frequency the bogies see lies up to a few per cent below the unloaded n1
    assert abs(r.frequency_hz - N1_HZ) / N1_HZ < 0.02
    assert 0 < r.uncertainty_hz < 0.025 * r.frequency_hz
    # the spectral-peak estimator: its candidate within 5 %, its uncertainty covering the error
    s = identify(bridge_campaign, band_hz=(3.0, 15.0), method="cross-run-spectrum")
    f = s.frequency_hz if s.frequency_hz is not None else s.candidate_hz
    u = s.uncertainty_hz if s.frequency_hz is not None else s.candidate_uncertainty_hz
    assert abs(f - N1_HZ) / N1_HZ < 0.05 and abs(f - N1_HZ) < 3.0 * u + 0.02 * N1_HZ
    d = r.to_dict()
    assert d["method"] == "cross-run-model" and len(d["runs"]) == 6
    assert all("speed_correction" in run["details"] for run in d["runs"])


@pytest.mark.slow
@pytest.mark.parametrize("n1_hz, span_m", [(5.0, 25.0), (4.8, 30.0)])
def test_bridge_next_to_the_bogie_frequency(n1_hz, span_m):
    # the articulated train's bogies: 4.73-4.80 Hz (Eq. 9), 5.1-5.4 Hz bounce on rigid track; the
    # transmissibility peaks there, and a spectral peak would be pulled to it — the model fit is not
    r = identify(_campaign(sim.Bridge.from_frequency(span_m, n1_hz, 12000.0, 0.015)))
    assert r.frequency_hz is not None, r.reason
    assert abs(r.frequency_hz - n1_hz) / n1_hz < 0.02


@pytest.mark.slow
def test_too_few_crossings(bridge_campaign):
    r = identify(bridge_campaign[:2], band_hz=(3.0, 15.0))
    assert r.frequency_hz is None and "at least 3 crossings" in r.reason


@pytest.mark.slow
def test_an_error_shared_by_all_runs_is_fitted(bridge_campaign):
    # the runs' frames are aligned to each other; where the bridge lies in them is fitted by the model
    shifted = [c.replace(entry_time_s=c.entry_time_s + 3.0 / c.speed_m_s) for c in bridge_campaign]
    r = identify(shifted, band_hz=(3.0, 15.0))
    assert r.frequency_hz is not None, r.reason
    assert abs(r.frequency_hz - N1_HZ) / N1_HZ < 0.02
    assert r.runs[0].details["bridge_shift_m"] == pytest.approx(-3.0, abs=1.0)


@pytest.mark.slow
def test_a_place_search_narrower_than_the_grid_step_is_none(bridge_campaign):
    # places round to whole steps of the model's grid: a search within half a step is no search, and
    # gives the fit without one (also with a damping grid whose median is in it, and the joint scan)
    from ishm.bridgefit import BridgeFitOptions, fit_bridge

    cc = cancel_track(bridge_campaign, max_frequency_hz=45.0)
    half = 0.4 * float(cc.x_m[1] - cc.x_m[0])
    damping = (0.01, 0.02, 0.04)
    none = fit_bridge(cc, bridge_campaign, 17.0, (3.0, 15.0), BridgeFitOptions(max_shift_m=0.0, damping=damping))
    for scan in (False, True):
        bf = fit_bridge(cc, bridge_campaign, 17.0, (3.0, 15.0),
                        BridgeFitOptions(max_shift_m=half, shift_step_m=half, damping=damping, scan_all_shifts=scan))
        assert bf.frequency_hz == pytest.approx(none.frequency_hz, rel=1e-12)
        np.testing.assert_allclose(bf.jackknife_hz, none.jackknife_hz, rtol=1e-12)


@pytest.mark.slow
def test_the_distinctness_rival_is_searched_at_every_place(bridge_campaign):
    # the best candidate more than 10 % away, over the place search as well as at the fitted place
    from ishm.bridgefit import fit_bridge

    cc = cancel_track(bridge_campaign, max_frequency_hz=45.0)
    bf = fit_bridge(cc, bridge_campaign, 17.0, (3.0, 15.0))
    far = np.abs(np.log(bf.frequencies_hz / bf.frequency_hz)) > np.log(1.1)
    assert bf.second_unexplained <= bf.profile[far].min() + 1e-12
    assert abs(np.log(bf.second_frequency_hz / bf.frequency_hz)) > np.log(1.1)
    assert abs(bf.second_shift_m) <= 4.0 + cc.x_m[1] - cc.x_m[0]
    assert bf.second_unexplained > bf.unexplained


@pytest.mark.slow
@pytest.mark.parametrize("band, words", [((7.6, 15.0), "edge of the search band"),
                                         ((7.0, 7.5), "too narrow")])
def test_no_answer_without_an_interior_distinct_minimum(bridge_campaign, band, words):
    r = identify(bridge_campaign, band_hz=band)
    assert r.frequency_hz is None and words in r.reason


@pytest.mark.slow
def test_records_shorter_than_the_passage_are_refused(bridge_campaign):
    cut = []
    for c in bridge_campaign:
        t = c.times_s
        keep = (t > c.entry_time_s - 40.0 / c.speed_m_s) & (t < c.entry_time_s + 52.0 / c.speed_m_s)
        cut.append(c.replace(data=c.data[keep], t0_s=float(t[keep][0])))
    r = identify(cut, band_hz=(3.0, 15.0))
    assert r.frequency_hz is None and "record the whole passage" in r.reason


@pytest.mark.slow
def test_bad_uncertainty_limit(bridge_campaign):
    from ishm.errors import ParameterError

    with pytest.raises(ParameterError, match="max_rel_uncertainty"):
        identify(bridge_campaign, max_rel_uncertainty=float("nan"))


def test_zero_phase_lowpass_has_the_butterworth_gain():
    # the frequency-domain filter applies |H|² of the digital 6th-order Butterworth: a sine below the
    # cutoff passes unchanged in phase, one at the cutoff is halved (|H|² = 1/2), one far above is gone
    from ishm.crossrun import lowpass_zero_phase

    fs, fc = 1000.0, 30.0
    t = np.arange(8000) / fs
    inner = slice(500, -500)
    for f, gain in ((5.0, 1.0 / (1.0 + (np.tan(np.pi * 5 / fs) / np.tan(np.pi * fc / fs)) ** 12)), (fc, 0.5)):
        y = lowpass_zero_phase(np.sin(2 * np.pi * f * t + 0.3), fs, fc)
        assert np.max(np.abs(y - gain * np.sin(2 * np.pi * f * t + 0.3))[inner]) < 1e-3
    y = lowpass_zero_phase(np.sin(2 * np.pi * 120.0 * t), fs, fc)
    assert np.max(np.abs(y[inner])) < 1e-3
    # a straight line passes (the odd extension at the ends), several channels at once
    line = np.stack([1.0 + 2.0 * t, -t], axis=1)
    assert np.max(np.abs(lowpass_zero_phase(line, fs, fc) - line)) < 1e-9


def test_fast_fft_length_is_the_least_5_smooth_number():
    from ishm.numerics import fast_length

    def smooth(m):
        for p in (2, 3, 5):
            while m % p == 0:
                m //= p
        return m == 1

    for n in (1, 2, 7, 97, 1000, 16610, 40001):
        m = fast_length(n)
        assert m >= n and smooth(m) and not any(smooth(k) for k in range(n, m))


def _frequency_dependent_masses(crossings):
    # per crossing, a mass matrix over its axles (over the modal mass) that changes with frequency and
    # couples neighbouring axles, as a train's apparent mass does
    def matrix(f, n):
        return 0.05 * (1.0 + 0.03 * (f - 8.0)) * np.eye(n) + 0.004 * (np.eye(n, k=1) + np.eye(n, k=-1))

    return [lambda f, n=c.train.axle_distances_m.size: matrix(f, n) for c in crossings]


@pytest.mark.slow
@pytest.mark.parametrize("axle_mass_ratio", [0.0, 0.05, "matrices"])
def test_a_place_k_grid_steps_on_is_the_contact_field_k_samples_on(bridge_campaign, axle_mass_ratio):
    # the bridge model's joint place scan reads one response per frequency at shifted samples; moving
    # the bridge by k·dx and recomputing everything must give the same misfits, moving forces or masses
    # (a mass per axle, or frequency-dependent mass matrices over the axles)
    from ishm.bridgefit.model import BridgeModel

    cc = cancel_track(bridge_campaign, max_frequency_hz=30.0)
    band = (4.0, 12.0)
    model = (BridgeModel(cc, bridge_campaign, 17.0, band, 6, 4.0, 0.0, _frequency_dependent_masses(bridge_campaign))
             if axle_mass_ratio == "matrices" else BridgeModel(cc, bridge_campaign, 17.0, band, 6, 4.0, axle_mass_ratio))
    dx = model.dx
    freqs = np.array([6.5, 7.3, 8.1])
    wanted = np.array([-4.0, -1.3, 0.0, 2.2, 4.0])
    # from the frame's origin, and from a place 3.7 m on (the far place is 7.7 m, 41 steps, back)
    for start in (0.0, 3.7):
        state = model.initial_state().at(start)             # with the dynamic loads' term
        assert state.dynamic_loads
        used, scanned = model.misfits_at_shifts(state, freqs, 0.015, wanted)
        np.testing.assert_allclose((used - start) / dx, np.rint((wanted - start) / dx), atol=1e-9)  # grid steps
        assert np.all(np.abs(used - wanted) <= dx / 2 + 1e-12)
        for sh, m in zip(used, scanned):
            np.testing.assert_allclose(m, model.misfits(state.at(sh), freqs, 0.015), rtol=0, atol=1e-9)
    # the fits to all runs alone, as in the full evaluation
    np.testing.assert_allclose(model.misfits_at_shifts(state, freqs, 0.015, wanted, leave_out=False)[1],
                               scanned[..., :1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(model.misfits(state, freqs, 0.015, leave_out=False),
                               model.misfits(state, freqs, 0.015)[..., :1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(model.misfits(state, 7.0, 0.015, leave_out=False),
                               model.misfits(state, 7.0, 0.015)[:, :1], rtol=0, atol=1e-12)
    # the final profile with its rivals: the full evaluation here, the fits to all runs at every place
    here, places, there = model.profile_and_rivals(state, freqs, 0.015, wanted)
    np.testing.assert_allclose(here, model.misfits(state, freqs, 0.015), rtol=0, atol=1e-12)
    np.testing.assert_allclose(places, used, atol=1e-12)
    np.testing.assert_allclose(there, scanned[:, :, 0, 0], rtol=0, atol=1e-12)
    # places that round to one step count once
    used, scanned = model.misfits_at_shifts(state, freqs, 0.015, [start, start + 0.1 * dx, start - 0.1 * dx])
    assert used.size == scanned.shape[0] == 1


@pytest.mark.slow
def test_dynamic_loads_of_a_uniform_acceleration_are_the_static_loads(bridge_campaign):
    # each axle's dynamic load is the train-mean bogie acceleration where its bogie is, times the mode
    # shape at the axle: an acceleration the same everywhere gives every axle the same load, i.e. the
    # static unit loads times it, at any place of the bridge and however far on it is read; one that
    # changes sign at a position gives loads only while the axles' bogies are beyond it
    from ishm.bridgefit.model import BridgeModel

    cc = cancel_track(bridge_campaign, max_frequency_hz=30.0)
    built = BridgeModel(cc, bridge_campaign, 17.0, (4.0, 12.0), 6, 4.0)
    model = built.with_stand_in(np.full_like(built.stand_in, 2.5))
    for place in (0.0, 1.37):
        state = model.initial_state().at(place)
        loads = model.placement(place).loads
        for k in (0, 7, -12):
            np.testing.assert_allclose(model.dynamic_loads(state, k), 2.5 * loads, rtol=1e-12, atol=1e-12)
    model = built.with_stand_in(np.where(model.campaign_x >= 8.0, 1.0, 0.0)[None, :]
                                * np.ones((built.stand_in.shape[0], 1)))
    state, loads = model.initial_state(), model.placement(0.0).loads
    dyn = model.dynamic_loads(state, 0)
    assert np.all(dyn <= loads + 1e-12) and 0.0 < dyn.sum() < loads.sum()
    # read 2 m further on (whole grid steps): the bridge meets the step 2 m sooner
    assert model.dynamic_loads(state, round(2.0 / model.dx)).sum() > dyn.sum()


def _filtered(cc, rows):
    """Each used run's prediction by the others through the cancellation's filters (x domain, zeros beyond)."""
    runs = np.flatnonzero(cc.used)
    n = rows.shape[1]
    out = np.zeros((runs.size, n))
    for i, k in enumerate(runs):
        for l in runs:
            for t, tap in enumerate(np.rint(cc.taps).astype(int)):
                shifted = np.zeros(n)
                shifted[max(0, -tap):n - max(0, tap)] = rows[l, max(0, tap):n + min(0, tap)]
                out[i] += cc.filters[k, l, t] * shifted
    return out


@pytest.mark.slow
def test_the_dynamic_loads_stand_in_leaves_the_bridge_out(bridge_campaign, plain_campaign):
    # the stand-in for each axle's dynamic load is the run's bogie acceleration as the other runs predict
    # it, and their records on the bridge hold their bridge responses: with a free gain that part acts as
    # a mass on the deck.  The truth is the same prediction from the plain campaign (the same track, train,
    # noise and alignment, a bridge nothing of which reaches the bogies).  Taking out the other runs'
    # share of the fitted bridge-induced response (the weight-only fit's) brings the stand-in from 52 %
    # to 30 % rms off that truth on the bridge; and that response through the same filters, weighed by
    # the run's noise, is to rounding the cancelled model the fit compared with the data
    from ishm.bridgefit import BridgeFitOptions, fit_bridge
    from ishm.bridgefit.model import BridgeModel
    from ishm.crossrun import train_mean

    cc = cancel_track(bridge_campaign, max_frequency_hz=30.0)
    band = (3.0, 15.0)
    w = fit_bridge(cc, bridge_campaign, 17.0, band, BridgeFitOptions(dynamic_loads=False))
    model = BridgeModel(cc, bridge_campaign, 17.0, band, 6, 4.0, whiten=True)      # the noise weighing on
    state = model.initial_state(dynamic_loads=False).at(w.shift_m)
    response = model.fitted_response(state, w.frequency_hz, w.damping_ratio)
    fitted = model.fitted_data - model.fit_residuals(state, w.frequency_hz, w.damping_ratio)
    runs = np.flatnonzero(cc.used)
    full = np.zeros((len(cc.used), cc.x_m.size))
    i0 = int(np.searchsorted(cc.x_m, model.xs[0]))
    full[runs, i0:i0 + model.n_x] = response
    cancelled = (full[runs] - _filtered(cc, full))[:, i0:i0 + model.n_x]
    weighed = np.fft.irfft(np.fft.rfft(cancelled, model.nfft, axis=1) * model.gains, model.nfft, axis=1)
    np.testing.assert_allclose(weighed[:, :model.n_x][:, model.fit], fitted, atol=1e-9 * np.abs(fitted).max())
    raw = model.stand_in * model.stand_in_scale
    clean = model.cleaned(response).stand_in * model.stand_in_scale
    v = cc.speed_m_s
    plain = np.nan_to_num([train_mean(p, v[j], c.entry_time_s + cc.offset_m[j] / v[j], cc.x_m)
                           for j, (p, c) in enumerate(zip(plain_campaign, bridge_campaign))])
    truth = model.deconvolved(_filtered(cc, plain))         # through the same geometric deconvolution
    on = (cc.x_m >= cc.bridge_m[0] - 3.0) & (cc.x_m <= cc.bridge_m[1])

    def off(a):
        return np.sqrt(np.mean((a[:, on] - truth[:, on]) ** 2) / np.mean(truth[:, on] ** 2))

    assert off(raw) > 0.45 and off(clean) < 0.65 * off(raw), (off(raw), off(clean))


@pytest.mark.slow
def test_the_fitted_bridge_response_is_what_the_bridge_added(bridge_campaign, plain_campaign):
    # BridgeFit.bridge_response_m_s2 against the truth: the train-mean bogie acceleration over the bridge
    # minus that over the rigid one (the same track, train, noise and alignment).  Near the bridge
    # frequency (0.7-1.4 n1 in each run's time) the cancellation keeps what the fit needs, and the fits'
    # responses are within 35 % rms of the truth (the slowest run's within 15 %); below that, e.g. the
    # quasi-static ride into the deflection, the cancellation takes out what the fit would need and
    # nothing is compared.  Given back to fit_bridge, a fit's response replaces the weight-only fit
    from ishm.bridgefit import BridgeFitOptions, fit_bridge
    from ishm.crossrun import _bogie_only, train_mean
    from ishm.errors import ParameterError

    cc = cancel_track(bridge_campaign, max_frequency_hz=30.0)
    band = (3.0, 15.0)
    bf = fit_bridge(cc, bridge_campaign, 17.0, band)
    v = cc.speed_m_s

    def means(campaign):
        return np.nan_to_num([train_mean(_bogie_only(c, 30.0), v[j], b.entry_time_s + cc.offset_m[j] / v[j], cc.x_m)
                              for j, (c, b) in enumerate(zip(campaign, bridge_campaign))])

    truth = means(bridge_campaign) - means(plain_campaign)
    x, dx = cc.x_m, cc.x_m[1] - cc.x_m[0]
    window = (x >= cc.bridge_m[0] - 10.0) & (x <= cc.bridge_m[1] + 30.0)
    taper = np.hanning(window.sum())
    for response in (bf.weight_only.bridge_response_m_s2, bf.bridge_response_m_s2):
        off, power = [], []
        for k in range(len(v)):
            f = np.fft.rfftfreq(window.sum(), dx / v[k])
            near = (f >= 0.7 * N1_HZ) & (f <= 1.4 * N1_HZ)
            a, b = (np.fft.rfft(r[k, window] * taper)[near] for r in (response, truth))
            off.append(np.sum(np.abs(a - b) ** 2))
            power.append(np.sum(np.abs(b) ** 2))
        off, power = np.array(off), np.array(power)
        assert np.sqrt(off.sum() / power.sum()) < 0.35 and np.sqrt(off[0] / power[0]) < 0.15, np.sqrt(off / power)
    again = fit_bridge(cc, bridge_campaign, 17.0, band,
                       BridgeFitOptions(bridge_response_m_s2=bf.weight_only.bridge_response_m_s2))
    assert again.weight_only is None and again.frequency_hz == bf.frequency_hz
    for dynamic_loads in (True, False):
        with pytest.raises(ParameterError, match="bridge_response_m_s2 must be finite"):
            fit_bridge(cc, bridge_campaign, 17.0, band,
                       BridgeFitOptions(dynamic_loads=dynamic_loads, bridge_response_m_s2=np.zeros((2, 3))))


@pytest.mark.slow
def test_a_mass_matrix_of_one_mass_per_axle_is_that_mass(bridge_campaign):
    # the matrix path with m·I at every frequency is the scalar path: the same added mass a(t) at whole
    # grid steps, and between them a(t) read between the neighbouring steps (the scalar path places
    # the axles exactly), so the misfits agree to a part in 10^4 at any place
    from ishm.bridgefit.model import BridgeModel
    from ishm.bridgefit.state import ModelState
    from ishm.errors import ParameterError

    cc = cancel_track(bridge_campaign, max_frequency_hz=30.0)
    band = (4.0, 12.0)
    scalar = BridgeModel(cc, bridge_campaign, 17.0, band, 6, 4.0, 0.05)
    eye = [lambda f, n=c.train.axle_distances_m.size: 0.05 * np.eye(n) for c in bridge_campaign]
    matrix = BridgeModel(cc, bridge_campaign, 17.0, band, 6, 4.0, 0.0, eye)
    freqs = np.array([6.5, 7.3, 8.1])
    for place in (0.0, 3 * scalar.dx, 1.37):
        state = ModelState(place, dynamic_loads=True)
        tol = 1e-12 if place != 1.37 else 1e-4
        np.testing.assert_allclose(matrix.placement(place).added_nodes[0], scalar.placement(place).added, rtol=0,
                                   atol=1e-12 if place != 1.37 else 0.05 * 0.05)
        np.testing.assert_allclose(matrix.misfits(state, freqs, 0.015), scalar.misfits(state, freqs, 0.015), rtol=0,
                                   atol=tol)
    # matrices of the wrong shape, complex or not finite, or a suspension resonance too sharp to resolve
    n = [c.train.axle_distances_m.size for c in bridge_campaign]
    for bad, says in (([lambda f: np.eye(2)] * len(n), "real, finite"),
                      ([lambda f, m=m: np.full((m, m), np.nan) for m in n], "real, finite"),
                      ([lambda f, m=m: (1 + 1j) * np.eye(m) for m in n], "real, finite"),
                      ([lambda f, m=m: np.eye(m) * (1.0 / (f - 7.0 + 1e-3j)).real for m in n], "too fast"),
                      ([lambda f, m=m: np.eye(m) * (np.nan if f < 5.0 else 0.05) for m in n], "every frequency"),
                      ([lambda f, m=m: 3.0 * np.eye(m) for m in n], "outside the -50 % to 90 %")):
        with pytest.raises(ParameterError, match=says):
            BridgeModel(cc, bridge_campaign, 17.0, band, 6, 4.0, 0.0, bad)


def test_the_sensor_geometry_of_a_bogie_is_its_rigid_frame_on_its_axles():
    # a frame on two axles wb apart follows the line through their inputs: a pair of sensors either side
    # of the centre (the train mean) reads the centre, cos(πκ·wb) of the rail there; a sensor over the
    # first axle reads that axle alone; a one-axle "bogie" its axle; a centred sensor on three axles
    # their mean
    from types import SimpleNamespace

    from ishm.bridgefit.geometry import sensor_geometry
    from ishm.crossing import TrainGeometry

    def crossing(distances, bogies, offsets):
        train = TrainGeometry(axle_distances_m=np.array(distances), axle_bogies=tuple(bogies))
        chans = [SimpleNamespace(body="bogie", quantity="acceleration", index=b, offset_m=o) for b, o in offsets]
        return SimpleNamespace(train=train, channels=chans)

    kap = np.linspace(0.0, 1.0, 41)                      # cycles per m
    wb = 2.5
    e, g = sensor_geometry(crossing([0.0, wb, 17.5, 17.5 + wb], [1, 1, 2, 2],
                                     [(1, 0.95), (1, -0.95), (2, 0.95), (2, -0.95)]), kap)
    assert e == pytest.approx(wb / 2) and np.allclose(g, np.cos(np.pi * kap * wb), atol=1e-12)
    e, g = sensor_geometry(crossing([0.0, wb], [1, 1], [(1, wb / 2)]), kap)
    assert e == pytest.approx(0.0, abs=1e-12) and np.allclose(g, 1.0, atol=1e-12)
    e, g = sensor_geometry(crossing([0.0, 9.0], [1, 2], [(2, 0.3)]), kap)
    assert e == 0.0 and np.allclose(g, 1.0)
    e, g = sensor_geometry(crossing([0.0, 2.0, 4.0], [1, 1, 1], [(1, 0.0)]), kap)
    assert e == pytest.approx(2.0) and np.allclose(g, (1.0 + 2.0 * np.cos(4 * np.pi * kap)) / 3.0, atol=1e-12)


@pytest.mark.slow
def test_the_dynamic_loads_stand_in_is_the_rail_under_each_axle():
    # on a rigid deck each wheelset's acceleration is the rail's, r̈ where it is, and its inertia is what
    # loads the deck on irregular track.  Near 18 Hz at 100-180 km/h the wavelengths are 1.5-2.8 m, about
    # the Shinkansen bogie's 2.5 m wheelbase: the frames' sensor pairs see the rail through
    # cos(πκ·wheelbase), which changes sign across these speeds.  With that filter divided out and read
    # where the sensors were over the axle, one complex gain (the frame's transmissibility there) takes
    # the stand-in to every wheelset's acceleration in every run, leaving 5 % of its power in a ±15 % band
    # at 18 Hz; the bogies' acceleration where each axle's bogie is (the stand-in before) leaves 27 %
    from scipy.signal import butter, hilbert, sosfiltfilt

    from ishm.bridgefit.model import BridgeModel

    st = SimulationSettings(fs_hz=500.0, channels=("bogies", "wheelsets"), seed=1,
                            irregularity=Irregularity("german-high", (1.0, 80.0), seed=4))
    bridge = sim.Bridge.from_frequency(8.0, 400.0, 1.0e6, 0.015, n_modes=1)
    runs = simulate(bridge, sim.train_preset("shinkansen-8"), [100.0, 125.0, 150.0, 180.0], st, workers=2)
    cc = cancel_track(runs, max_frequency_hz=75.0)
    model = BridgeModel(cc, runs, 8.0, (12.0, 25.0), 6, 4.0)
    f0 = 18.0
    before = np.nan_to_num(cc.mean - cc.residual)

    def unexplained(rows, lead):
        stand_in, wheel = [], []
        for i, c in enumerate(runs):
            v = cc.speed_m_s[i]
            entry = c.entry_time_s + cc.offset_m[i] / v
            d = c.train.axle_distances_m
            x = cc.x_m[(cc.x_m > cc.x_m[0] + 30.0) & (cc.x_m < cc.x_m[-1] - 30.0)]
            band = 2.0 * f0 * (x[1] - x[0]) / v * np.array([0.85, 1.15])       # as a share of Nyquist
            sos = butter(4, band, "bandpass", output="sos")
            for j in range(d.size):
                w = np.interp(entry + (d[j] + x) / v, c.times_s, c.samples(f"w{j + 1}"))
                s = np.interp(x + lead(c, i, j), cc.x_m, rows[i])
                stand_in.append(hilbert(sosfiltfilt(sos, s))[200:-200])
                wheel.append(hilbert(sosfiltfilt(sos, w))[200:-200])
        s, w = np.concatenate(stand_in), np.concatenate(wheel)
        gain = np.vdot(s, w) / np.vdot(s, s)
        return float(np.sum(np.abs(w - gain * s) ** 2) / np.sum(np.abs(w) ** 2))

    def bogie_lead(c, i, j):
        d = c.train.axle_distances_m
        return d[j] - d[c.train.axles_of_bogie(c.train.axle_bogies[j])[0]]

    now = unexplained(model.stand_in, lambda c, i, j: model.sensor_lead[i])
    old = unexplained(before, bogie_lead)
    assert now < 0.08 and old > 0.2, (now, old)
