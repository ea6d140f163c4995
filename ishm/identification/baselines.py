"""The comparison methods, kept beside the default cross-run-model for comparison.

* ``cross-run-spectrum``: the peak of the sum of the evidence runs' residual power spectra on the
  bridge (each scaled to unit power in the band: one run, one vote), after the cross-run
  cancellation (:mod:`ishm.identification.cancel`); the jackknife over runs (leave one run out,
  find the peak again) is its uncertainty.
* ``aligned-residual`` and ``spectral-consensus`` work run by run: the first removes what all
  bogies of a run meet at the same place (:func:`_run_curve_aligned`), the second contrasts each
  bogie's on-bridge power with its approach power (:func:`_run_curve_spectral`); both combine
  per-run peaks by consensus (the largest cluster within one window resolution, with tests for
  chance agreement, lines moving with speed, scatter and presence off the bridge).

Each returns the loaded :class:`~ishm.identification.result.Estimate`; their refusal rules are in
:mod:`ishm.identification.refusals`.
"""

from __future__ import annotations

import dataclasses
import logging
import time

import numpy as np

from ishm.distributions import f_sf
from ishm.errors import ParameterError
from ishm.identification import refusals
from ishm.identification.cancel import cancel
from ishm.identification.result import BogieEvidence, Candidate, LoadedEvidence, RunEvidence, loaded_estimate
from ishm.identification.spectra import bogie_channels, interior_peak, jackknife_std, speed_flags, summed_power
from ishm.windows import approach_window, bogie_window

__all__ = ["BASELINES", "estimate_baseline", "cross_run_spectrum", "consensus"]

logger = logging.getLogger(__name__)

BASELINES = ("cross-run-spectrum", "aligned-residual", "spectral-consensus")


def estimate_baseline(setup):
    """The loaded estimate of the comparison method ``setup.method`` (one of :data:`BASELINES`)."""
    if setup.method == "cross-run-spectrum":
        return cross_run_spectrum(setup)
    start = time.perf_counter()
    estimate = consensus(setup)
    logger.info("%s: %s (%.2f s)", setup.method, "refused: " + estimate.reason if estimate.reason else
                f"{estimate.frequency_hz:.3f} ± {estimate.uncertainty_hz:.3f} Hz", time.perf_counter() - start)
    return estimate


def cross_run_spectrum(setup):
    """cross-run-spectrum: the peak of the evidence runs' summed residual spectra, jackknifed over runs."""
    cancellation = cancel(setup)
    if cancellation.refusal:
        return cancellation.refused(setup.method, setup.band_hz)
    start = time.perf_counter()
    estimate = _spectrum_estimate(setup, cancellation)
    logger.info("cross-run-spectrum: %s (%.2f s)", "refused: " + estimate.reason if estimate.reason else
                f"{estimate.frequency_hz:.3f} ± {estimate.uncertainty_hz:.3f} Hz", time.perf_counter() - start)
    return estimate


def _spectrum_estimate(setup, cancellation):
    band, f_grid = setup.band_hz, cancellation.f_grid_hz
    n_ev = cancellation.n_evidence
    spectra = np.array(cancellation.spectra)

    def peak_of(sel):
        s = np.sum(spectra[sel], axis=0)
        pk = interior_peak(f_grid, s, band)
        return None if pk is None else float(pk.frequency_hz), s

    f_hat, campaign = peak_of(np.ones(n_ev, bool))
    evidence = LoadedEvidence(setup.method, band, cancellation.runs, n_ev, 0, f_grid, campaign)
    if f_hat is None:
        return loaded_estimate(evidence, reason=refusals.spectrum_without_peak(band))
    loo = []
    for k in range(n_ev):
        sel = np.ones(n_ev, bool)
        sel[k] = False
        fk, _ = peak_of(sel)
        loo.append(np.nan if fk is None else fk)
    loo = np.array(loo)
    if np.isnan(loo).any():
        return loaded_estimate(evidence, reason=refusals.jackknife_without_peak())
    unc = max(jackknife_std(loo), setup.resolution_hz / np.sqrt(12.0))
    runs = tuple(dataclasses.replace(r, speed_flags=speed_flags(r.speed_kmh, f_hat, setup.span_m,
                                                                setup.crossings[i].train))
                 for i, r in enumerate(cancellation.runs))
    evidence = dataclasses.replace(evidence, runs=runs, n_consistent=n_ev)
    candidate = Candidate(f_hat, unc)
    reason = (refusals.too_few_jackknife_runs(n_ev, f_hat, unc)
              or refusals.spectrum_runs_disagree(f_hat, unc, setup.max_rel_uncertainty))
    if reason:
        return loaded_estimate(evidence, reason=reason, candidate=candidate)
    return loaded_estimate(evidence, frequency_hz=f_hat, uncertainty_hz=unc, candidate=candidate)


def consensus(setup):
    """aligned-residual or spectral-consensus: per-run peaks combined by consensus."""
    crossings, files, band, span = setup.crossings, setup.files, setup.band_hz, setup.span_m
    resolution_hz = setup.resolution_hz
    nfft_for = {fs: int(2 ** np.ceil(np.log2(fs / resolution_hz))) for fs in {c.fs_hz for c in crossings}}
    f_grid = np.arange(0.0, band[1] * 1.2, resolution_hz)
    in_band = (f_grid >= band[0]) & (f_grid <= band[1])
    run_curve_of = {"spectral-consensus": _run_curve_spectral, "aligned-residual": _run_curve_aligned}[setup.method]
    run_spectra, runs_info, contrast = [], [], []
    for c, name in zip(crossings, files):
        groups = bogie_channels(c)
        run_curve, evidence, notes, raw = run_curve_of(c, name, groups, f_grid, in_band, band,
                                                       max(nfft_for[c.fs_hz], 1))
        if run_curve is not None:
            run_spectra.append(run_curve)
        if raw is not None and np.sum(raw[1][in_band]) > 0:
            scale = np.sum(raw[1][in_band])
            contrast.append((raw[0] / scale, raw[1] / scale))
        runs_info.append((c, name, run_curve, tuple(evidence), "; ".join(notes) or None))

    empty = LoadedEvidence(setup.method, band, (), 0, 0, f_grid, None)
    if not run_spectra:
        return loaded_estimate(dataclasses.replace(empty, runs=_runs(runs_info, None, span, band, f_grid)),
                               reason="no bogie window could be cut from any crossing")
    campaign = np.mean(run_spectra, axis=0)
    if interior_peak(f_grid, campaign, band) is None:
        return loaded_estimate(dataclasses.replace(empty, runs=_runs(runs_info, None, span, band, f_grid),
                                                   spectrum=campaign),
                               reason="the campaign spectrum has no peak inside the search band "
                                      f"{band[0]:.2f}-{band[1]:.2f} Hz")
    # independent evidence: one peak per run, or per bogie when there is a single run
    runs0 = _runs(runs_info, None, span, band, f_grid)
    usable = [r for r in runs0 if r.peak_hz is not None]
    if len(usable) >= 2 or setup.method == "aligned-residual":
        # (aligned-residual yields one estimate per run: its bogies share it and are no evidence of their own)
        pieces = [(r.peak_hz, _resolution(r), r.speed_kmh) for r in usable]
    else:
        pieces = [(b.peak_hz, b.resolution_hz, r.speed_kmh) for r in usable for b in r.bogies]
    evidence = dataclasses.replace(empty, runs=runs0, n_evidence=len(pieces), spectrum=campaign)
    few = refusals.too_few_pieces(len(pieces))
    if few:
        return loaded_estimate(evidence, reason=few)
    return _agreement(setup, pieces, evidence, runs_info, contrast, f_grid)


def _agreement(setup, pieces, evidence, runs_info, contrast, f_grid):
    """The consensus of the independent ``pieces`` (peak Hz, resolution Hz, speed km/h), judged."""
    band, span = setup.band_hz, setup.span_m
    # the estimate: the largest cluster of independent peaks (within one window resolution)
    peaks = np.array([p for p, _, _ in pieces])
    speeds = np.array([v for _, _, v in pieces])
    res = float(np.mean([r for _, r, _ in pieces]))
    counts = [(np.count_nonzero(np.abs(peaks - p) <= res), -np.std(peaks[np.abs(peaks - p) <= res]), p)
              for p in peaks]
    _, _, centre = max(counts)
    members = peaks[np.abs(peaks - centre) <= res]
    f_hat = float(np.mean(members))
    consistent = peaks[np.abs(peaks - f_hat) <= res]
    n_ev, n_ok = len(pieces), int(consistent.size)
    evidence = dataclasses.replace(evidence, runs=_runs(runs_info, f_hat, span, band, f_grid), n_consistent=n_ok)
    reason = (refusals.too_few_agree(n_ok, n_ev, res, f_hat)
              or refusals.agreement_by_chance(n_ok, n_ev, res, band, f_hat, setup.max_chance))
    if not reason:
        moving = refusals.line_moves_with_speed(peaks[np.abs(peaks - f_hat) <= res],
                                                speeds[np.abs(peaks - f_hat) <= res], res)
        reason = f"the estimates that agree near {f_hat:.2f} Hz {moving}" if moving else None
    if reason:
        return loaded_estimate(evidence, reason=reason)
    spread = float(np.std(consistent, ddof=1))
    scatter = refusals.agreeing_scatter(spread, res, setup.max_spread)
    if scatter:
        return loaded_estimate(evidence, reason=scatter)
    f_hat = float(np.mean(consistent))
    off_line = refusals.present_off_bridge(contrast, f_grid, f_hat, res)
    if off_line:
        return loaded_estimate(evidence, reason=off_line)
    unc = max(spread / np.sqrt(n_ok), 0.1 * res / np.sqrt(n_ok))
    evidence = dataclasses.replace(evidence, runs=_runs(runs_info, f_hat, span, band, f_grid))
    return loaded_estimate(evidence, frequency_hz=f_hat, uncertainty_hz=float(unc))


def _normalised_excess(p_on, p_off, in_band):
    """On-bridge power in excess of the contrast power, negative part set to 0, unit area in band."""
    excess = np.clip(p_on - p_off, 0.0, None)
    area = excess[in_band].sum()
    return excess / area if area > 0 else None


def _run_curve_spectral(c, name, groups, f_grid, in_band, band, nfft):
    """spectral-consensus: every bogie's on-bridge power in excess of its approach power."""
    bogie_curves, evidence, notes = [], [], []
    sum_on = sum_off = 0.0
    n_contrast = 0
    for b, names in sorted(groups.items()):
        try:
            w = bogie_window(c, b)
        except ParameterError as exc:
            notes.append(str(exc))
            continue
        if not w.covered_by(c):
            notes.append(f"bogie {b}'s window is not inside the record")
            continue
        a = approach_window(c, b)
        has_app = a.covered_by(c)
        p_on = summed_power([c.samples(nm)[w.indices(c)] for nm in names], c.fs_hz, nfft, f_grid)
        p_app = (summed_power([c.samples(nm)[a.indices(c)] for nm in names], c.fs_hz, nfft, f_grid)
                 if has_app else 0.0)
        if has_app:
            sum_on, sum_off, n_contrast = sum_on + p_on, sum_off + p_app, n_contrast + 1
        curve = _normalised_excess(p_on, p_app, in_band)
        if curve is None:
            notes.append(f"bogie {b}: no excess power on the bridge in the band")
            continue
        pk = interior_peak(f_grid, curve, band)
        if pk is None:
            notes.append(f"bogie {b}: no peak inside the band")
            continue
        evidence.append(BogieEvidence(name, c.speed_kmh, b, tuple(names), (w.start_s, w.end_s),
                                      (a.start_s, a.end_s) if has_app else None,
                                      float(pk.frequency_hz), 1.0 / w.duration_s))
        bogie_curves.append(curve)
    raw = (sum_on, sum_off) if n_contrast else None
    return (np.mean(bogie_curves, axis=0) if bogie_curves else None), evidence, notes, raw


def _excess_significance(p_on, p_off, in_band, n_windows: int, duration_s: float, width_hz: float) -> float:
    """Probability that the largest on/approach power ratio in the band arises with no bridge.

    Valid when the ``n_windows`` windows summed into each power are
    independent realisations (true for aligned residuals, *not* for raw bogie
    spectra, which all see the same track): then on-bridge and approach powers
    have roughly χ² distributions with 2·n_windows degrees of freedom and their
    ratio is F(2n, 2n); about width·T independent bins are searched
    (Bonferroni).
    """
    on, off = np.asarray(p_on)[in_band], np.asarray(p_off)[in_band]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(off > 0, on / off, np.inf)
    r_max = float(np.max(ratio))
    if not np.isfinite(r_max):
        return 0.0
    dof = 2 * max(1, n_windows)
    return float(min(1.0, max(1.0, width_hz * duration_s) * f_sf(dof, dof, r_max)))


def _aligned_windows(c, groups) -> tuple:
    """The bogies' windows and the (bogie, channel) pairs per sensor position."""
    by_position = {}
    for b, names in groups.items():
        for nm in names:
            by_position.setdefault(c.channel(nm).position, []).append((b, nm))
    windows = {}
    for b in groups:
        try:
            w = bogie_window(c, b)
        except ParameterError:
            continue
        windows[b] = w
    return by_position, windows


def _run_curve_aligned(c, name, groups, f_grid, in_band, band, nfft):
    """aligned-residual: remove what every bogie meets at the same place, keep what the bridge adds.

    Each bogie passes the same track and the same quasi-static bridge bump at
    the same position, so its response from its own entry onwards is, up to
    bogie-to-bogie differences, the same for all bogies; the bridge's free
    vibration continues in absolute time and reaches each bogie with another
    phase.  The mean over bogies of their entry-aligned windows (per sensor
    position) is subtracted from each; the residual's power, in excess of the
    residual power of the same alignment on the approach, is the evidence.
    Needs at least three bogies with the same sensor position.
    """
    by_position, windows = _aligned_windows(c, groups)
    notes, evidence = [], []
    if len(windows) < 3:
        return None, evidence, [f"{name}: the aligned-residual method needs >= 3 bogies with windows"], None
    # a common length: the typical window (the last bogie's is shorter: no next axle follows it)
    T = float(np.median([w.duration_s for w in windows.values()]))
    n = int(np.floor(T * c.fs_hz))
    p_on = p_off = 0.0
    raw_on = raw_off = 0.0
    count = 0
    for pos, members in by_position.items():
        segs_on, segs_off, used = [], [], []
        for b, nm in members:
            if b not in windows:
                continue
            i0 = int(np.ceil((windows[b].start_s - c.t0_s) * c.fs_hz - 1e-9))
            j0 = i0 - n
            if j0 < 0 or i0 + n > c.n_samples:
                continue
            x = c.samples(nm)
            segs_on.append(x[i0:i0 + n])
            segs_off.append(x[j0:i0])
            used.append((b, nm))
        if len(used) < 3:
            continue
        X_on, X_off = np.array(segs_on), np.array(segs_off)
        raw_on = raw_on + summed_power(X_on, c.fs_hz, nfft, f_grid)
        raw_off = raw_off + summed_power(X_off, c.fs_hz, nfft, f_grid)
        p_on = p_on + summed_power(X_on - X_on.mean(axis=0), c.fs_hz, nfft, f_grid)
        p_off = p_off + summed_power(X_off - X_off.mean(axis=0), c.fs_hz, nfft, f_grid)
        count += len(used)
        for b, nm in used:
            evidence.append(BogieEvidence(name, c.speed_kmh, b, (nm,), (windows[b].start_s, windows[b].start_s + T),
                                          (windows[b].start_s - T, windows[b].start_s), float("nan"), 1.0 / T))
    if count == 0:
        return None, [], notes + ["fewer than 3 bogies share a sensor position with complete windows"], None
    raw = (raw_on, raw_off)
    # the residuals of different bogies are independent (the shared track has been removed), so
    # their powers can be tested against the approach's with ~2 degrees of freedom per bogie
    p_value = _excess_significance(p_on, p_off, in_band, count // max(1, len(by_position)), T,
                                   band[1] - band[0])
    no_excess = refusals.no_aligned_excess(p_value)
    if no_excess:
        return None, evidence, notes + [no_excess], raw
    curve = _normalised_excess(p_on, p_off, in_band)
    if curve is None:
        return None, [], notes + ["no excess residual power on the bridge in the band"], raw
    pk = interior_peak(f_grid, curve, band)
    if pk is None:
        return None, [], notes + ["no peak inside the band"], raw
    evidence = [dataclasses.replace(e, peak_hz=float(pk.frequency_hz)) for e in evidence]
    return curve, evidence, notes, raw


def _resolution(run: RunEvidence) -> float:
    return float(np.mean([b.resolution_hz for b in run.bogies]))


def _runs(runs_info, f_hat, span, band, f_grid) -> tuple:
    """Per run: its curve's peak (Hz), peak-to-median ratio, agreement with ``f_hat`` and speed flags."""
    out = []
    for c, name, curve, evidence, note in runs_info:
        spacing = c.train.bogie_spacing_m if c.train is not None else None
        flags = speed_flags(c.speed_kmh, f_hat, span, c.train)
        if curve is None:
            out.append(RunEvidence(name, c.speed_kmh, None, None, False, False, evidence, flags, note))
            continue
        pk = interior_peak(f_grid, curve, band)
        if pk is None:
            out.append(RunEvidence(name, c.speed_kmh, None, None, False, False, evidence, flags,
                                   "no peak inside the band"))
            continue
        in_band = (f_grid >= band[0]) & (f_grid <= band[1])
        med = float(np.median(curve[in_band]))
        ratio = float(pk.amplitude / med) if med > 0 else float("inf")
        res = float(np.mean([b.resolution_hz for b in evidence]))
        near_exc = False
        if spacing:
            v = c.speed_kmh / 3.6
            lines = v * np.arange(1, 200) / spacing
            near_exc = bool(np.min(np.abs(lines - pk.frequency_hz)) < 0.5 * res)
        consistent = f_hat is not None and abs(pk.frequency_hz - f_hat) <= res
        out.append(RunEvidence(name, c.speed_kmh, float(pk.frequency_hz), ratio, bool(consistent), near_exc,
                               evidence, flags, note))
    return tuple(out)
