"""The residual's noise by wavenumber, to weigh each run's residual (item 6 of :mod:`ishm.bridgefit`).

What the runs do not share (wheel roughness new in every run, out-of-roundness at a new angle,
noise, all seen through the vehicle) is the floor of the cross-run residual; the control window
off the bridge, which the cancellation never fits, measures it.  Its spectrum is far from flat:
the bogies' own frequencies carry most of it.  Least squares that weigh every wavenumber alike
let those bands drown the bridge's; dividing a run's residual and model columns by the noise's
amplitude spectrum (generalised least squares) weighs each wavenumber by how much noise it
carries.  The noise is taken as the floor plus two flat terms: the floor's own mean (its
estimate from one short window is rough: no band weighs more than twice one at the mean) and a
share of the run's power on the bridge (what the model misses grows with what it explains, and
the control window cannot see it).  Where the floor is a small share of what the run shows on the
bridge, as on smooth rails, the weighing is flat.  Means are taken over the run's passband, the
wavenumbers below the cancellation's low-pass at its speed.  Positions in m, wavenumbers in cycles
per m.
"""

from __future__ import annotations

import numpy as np

__all__ = ["MODEL_ERROR_SHARE", "SMOOTHING_BINS", "MIN_CONTROL_SAMPLES", "floor_gains", "noise_weights"]

#: The model's own error, as a share of the run's mean power per wavenumber on the bridge: a flat
#: term of the noise that the control window cannot measure.
MODEL_ERROR_SHARE = 0.1
#: The periodograms are smoothed over this many of the control window's independent bins (a Hann
#: kernel): about twice as many degrees of freedom per wavenumber.
SMOOTHING_BINS = 4.0
#: A control window with fewer finite samples than this in any run measures no floor.
MIN_CONTROL_SAMPLES = 16


def floor_gains(cancelled, runs: np.ndarray, fitted: np.ndarray, nfft: int, dx_m: float, reach: int) -> tuple:
    """Per run of ``runs``, the gain that whitens the noise of its fit, on an ``nfft``-point grid of
    step ``dx_m`` (m), and the floor's power per sample once whitened -> ``(gains, floor)``.

    ``gains`` (run, nfft // 2 + 1) is 1/√(F + mean F + MODEL_ERROR_SHARE·mean B) at each rfft bin, F
    the smoothed periodogram (per sample) of the run's cross-run residual in the control window and
    B that of ``fitted``, its residual on the fitted stretch (run, sample), m/s², the means over the
    run's passband (:func:`passband`).  Its impulse response is then tapered to ``reach`` samples
    either side (a Hann window), so a fitted sample is weighed with samples no farther than that
    (the modelled stretch's margin), and it is normalised to a mean square of 1 over the passband.
    ``floor`` (run,) is the mean of F·gains² over all bins, in the whitened residual's units squared.
    ``(None, None)``, nothing weighed, without a control window or where a run has fewer than
    :data:`MIN_CONTROL_SAMPLES` finite samples in it.
    """
    if cancelled.control_m is None:
        return None, None
    x = cancelled.x_m
    inside = (x >= cancelled.control_m[0]) & (x <= cancelled.control_m[1])
    control = cancelled.residual[runs][:, inside]
    n_finite = np.count_nonzero(np.isfinite(control), axis=1)
    if control.shape[0] == 0 or n_finite.min() < MIN_CONTROL_SAMPLES:
        return None, None
    width = SMOOTHING_BINS * nfft / control.shape[1]
    # missing samples count as zeros, the power scaled back to the samples there are
    floor = _periodogram(np.nan_to_num(control), nfft, width) * (control.shape[1] / n_finite)[:, None]
    bridge = _periodogram(fitted, nfft, width)
    band = passband(cancelled, runs, nfft, dx_m)
    flat = _band_mean(floor, band) + MODEL_ERROR_SHARE * _band_mean(bridge, band)
    gains = _tapered(1.0 / np.sqrt(floor + flat[:, None] + 1e-300), nfft, reach)
    gains /= np.sqrt(_band_mean(gains ** 2, band))[:, None]
    return gains, np.mean(floor * gains ** 2, axis=1)


def passband(cancelled, runs: np.ndarray, nfft: int, dx_m: float) -> np.ndarray:
    """Per run of ``runs``, the rfft bins of an ``nfft``-point grid of step ``dx_m`` (m) below the
    cancellation's low-pass at the run's speed (v·κ ≤ max_frequency_hz; every bin without one)."""
    kappa = np.fft.rfftfreq(nfft, dx_m)
    if cancelled.max_frequency_hz is None:
        return np.ones((runs.size, kappa.size), dtype=bool)
    return cancelled.speed_m_s[runs][:, None] * kappa[None, :] <= cancelled.max_frequency_hz


def noise_weights(run_power: np.ndarray, floor_power: np.ndarray | None) -> np.ndarray:
    """Each run's weight in the fit, the inverse of its noise: its floor plus the model's error.

    ``run_power`` (run,) is each run's residual power on the fitted stretch and ``floor_power`` its
    floor's there (None: no floor measured), in the same units.  The model's error is
    :data:`MODEL_ERROR_SHARE` of what the run shows above its floor: without a floor every run counts
    equally (its residual power normalised), with one a run counts by how far it rises above it.  A
    run without residual on the bridge has nothing to fit: weight 0.  (The gains' other flat term,
    the floor's mean, only bounds how much a quiet band weighs: it is no noise of the run's.)
    """
    floor = np.zeros_like(run_power) if floor_power is None else np.asarray(floor_power, dtype=float)
    noise = floor + MODEL_ERROR_SHARE * np.maximum(run_power - floor, 0.0)
    fits = (run_power > 0) & (noise > 0)
    return np.where(fits, 1.0 / np.where(fits, noise, 1.0), 0.0)


def _band_mean(values: np.ndarray, band: np.ndarray) -> np.ndarray:
    """Per row, the mean of ``values`` (run, bin) over the bins ``band`` marks (never none: κ = 0 is in)."""
    return np.where(band, values, 0.0).sum(axis=1) / band.sum(axis=1)


def _tapered(gains: np.ndarray, nfft: int, reach: int) -> np.ndarray:
    """``gains`` (run, rfft bin; real, so a zero-phase filter) with the impulse response tapered by a
    Hann window to ``reach`` samples either side of zero."""
    response = np.fft.irfft(gains, nfft, axis=1)
    lag = np.minimum(np.arange(nfft), nfft - np.arange(nfft))          # circular distance from zero
    window = np.where(lag <= reach, 0.5 + 0.5 * np.cos(np.pi * lag / (reach + 1)), 0.0)
    return np.fft.rfft(response * window, nfft, axis=1).real


def _periodogram(rows: np.ndarray, nfft: int, width_bins: float) -> np.ndarray:
    """Hann-tapered periodogram per sample of each row (run, sample) on ``nfft`` points, smoothed."""
    taper = np.hanning(rows.shape[1])
    power = np.abs(np.fft.rfft(rows * taper, nfft, axis=1)) ** 2 / np.sum(taper ** 2)
    return _smoothed(power, width_bins)


def _smoothed(power: np.ndarray, width_bins: float) -> np.ndarray:
    """``power`` (run, bin) smoothed along the bins by a Hann kernel ``width_bins`` wide, the ends reflected."""
    half = max(1, int(np.ceil(width_bins / 2.0)))
    kernel = np.hanning(2 * half + 3)[1:-1]
    kernel /= kernel.sum()
    padded = np.pad(power, ((0, 0), (half, half)), mode="reflect")
    return np.array([np.convolve(row, kernel, mode="valid") for row in padded])
