"""The residual floor's spectrum, to weigh each run's residual by wavenumber (item 6 of :mod:`ishm.bridgefit`).

What the runs do not share (wheel roughness new in every run, out-of-roundness at a new angle,
noise, all seen through the vehicle) is the floor of the cross-run residual; the control window
off the bridge, which the cancellation never fits, measures it.  Its spectrum is far from flat:
the bogies' own frequencies carry most of it.  Least squares that weigh every wavenumber alike
let those bands drown the bridge's; dividing a run's residual and model columns by the noise's
amplitude spectrum (generalised least squares) weighs each wavenumber by how much noise it
carries.  The noise is taken as the floor plus two flat terms: the floor's own mean (its
estimate from one short window is rough: no band weighs more than twice one at the mean) and
a share of the run's power on the bridge (what the model misses grows with what it explains, and
the control window cannot see it).  Where the floor is a small share of what the run shows on the
bridge, as on smooth rails, the weights are flat and the fit is the plain one.  Positions in m,
wavenumbers in cycles per m.
"""

from __future__ import annotations

import numpy as np

__all__ = ["MODEL_ERROR_SHARE", "SMOOTHING_BINS", "floor_gains", "noise_weights"]

#: The model's own error, as a share of the run's mean power per wavenumber on the bridge: a flat
#: term of the noise that the control window cannot measure.
MODEL_ERROR_SHARE = 0.1
#: The periodograms are smoothed over this many of the control window's independent bins (a Hann
#: kernel): about twice as many degrees of freedom per wavenumber.
SMOOTHING_BINS = 4.0


def floor_gains(cancelled, runs: np.ndarray, fitted: np.ndarray, nfft: int) -> tuple:
    """Per run of ``runs``, the gain that whitens the noise of its fit, on an ``nfft``-point grid,
    and the floor's power per sample once whitened -> ``(gains, floor)``.

    ``gains`` has shape (run, nfft // 2 + 1): 1/√(F + mean F + MODEL_ERROR_SHARE·mean B) at each rfft
    bin, F the smoothed periodogram (per sample) of the run's cross-run residual in the control
    window and B that of ``fitted``, its residual on the fitted stretch (run, sample), m/s².
    Normalised to a mean square of 1, so a flat noise leaves the residual as it is.  ``floor`` (run,)
    is the mean of F·gains², in the whitened residual's units squared.  ``(None, None)`` without a
    control window (nothing measures the floor) or with one shorter than 16 samples.
    """
    if cancelled.control_m is None:
        return None, None
    x = cancelled.x_m
    inside = (x >= cancelled.control_m[0]) & (x <= cancelled.control_m[1])
    n_control = int(np.count_nonzero(inside))
    if n_control < 16:
        return None, None
    width = SMOOTHING_BINS * nfft / n_control
    floor = _periodogram(np.nan_to_num(cancelled.residual[runs][:, inside]), nfft, width)
    bridge = _periodogram(fitted, nfft, width)
    flat = floor.mean(axis=1) + MODEL_ERROR_SHARE * bridge.mean(axis=1)
    gains = 1.0 / np.sqrt(floor + flat[:, None] + 1e-300)
    gains /= np.sqrt(np.mean(gains ** 2, axis=1))[:, None]
    return gains, np.mean(floor * gains ** 2, axis=1)


def noise_weights(run_power: np.ndarray, floor_power: np.ndarray | None) -> np.ndarray:
    """Each run's weight in the fit, the inverse of its noise: its floor plus the model's error.

    ``run_power`` (run,) is each run's residual power on the fitted stretch and ``floor_power`` its
    floor's there (None: no floor measured), in the same units.  The model's error is
    :data:`MODEL_ERROR_SHARE` of what the run shows above its floor: without a floor every run counts
    equally (its residual power normalised), with one a run counts by how far it rises above it.  A
    run without residual gets weight 0.
    """
    floor = np.zeros_like(run_power) if floor_power is None else np.asarray(floor_power, dtype=float)
    noise = floor + MODEL_ERROR_SHARE * np.maximum(run_power - floor, 0.0)
    return np.where(noise > 0, 1.0 / np.where(noise > 0, noise, 1.0), 0.0)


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
