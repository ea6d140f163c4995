"""The residual floor's spectrum, to weigh each run's residual by wavenumber (item 6 of :mod:`ishm.bridgefit`).

What the runs do not share (wheel roughness new in every run, out-of-roundness at a new angle,
noise, all seen through the vehicle) is the floor of the cross-run residual; the control window
off the bridge, which the cancellation never fits, measures it.  Its spectrum is far from flat:
the bogies' own frequencies carry most of it.  Least squares that weigh every wavenumber alike
let those bands drown the bridge's; dividing a run's residual and model columns by the floor's
amplitude spectrum (generalised least squares with the floor as the noise) weighs each
wavenumber by how much the floor leaves there.  Positions in m, wavenumbers in cycles per m,
frequencies in Hz.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FLOOR_SHARE", "SMOOTHING_BINS", "floor_gains"]

#: The floor estimate is raised by this share of its mean before it divides: where the floor
#: itself is near zero the weight stays bounded (at most 1/√FLOOR_SHARE times a mean band's).
FLOOR_SHARE = 0.05
#: The control window's periodogram is smoothed over this many of its independent bins (a
#: Hann kernel): about twice as many degrees of freedom per wavenumber.
SMOOTHING_BINS = 4.0


def floor_gains(cancelled, runs: np.ndarray, nfft: int, dx: float) -> np.ndarray | None:
    """Per run of ``runs``, the gain that whitens its residual floor, on an ``nfft``-point grid of step ``dx`` (m).

    Shape (run, nfft // 2 + 1): 1/√(S + FLOOR_SHARE·mean S) at each rfft bin, S the smoothed
    periodogram of the run's cross-run residual in the control window; zero where the run's
    frequency v·κ is above the cancellation's low-pass (:attr:`CancelledCampaign.max_frequency_hz`,
    where the data hold nothing the model could be held to).  Normalised to a mean square of 1
    over the bins kept, so a white floor leaves the residual as it is.  None without a control
    window (nothing measures the floor) or with one shorter than 16 samples.
    """
    if cancelled.control_m is None:
        return None
    x = cancelled.x_m
    inside = (x >= cancelled.control_m[0]) & (x <= cancelled.control_m[1])
    n_control = int(np.count_nonzero(inside))
    if n_control < 16:
        return None
    rows = np.nan_to_num(cancelled.residual[runs][:, inside])
    taper = np.hanning(n_control)
    power = np.abs(np.fft.rfft(rows * taper, nfft, axis=1)) ** 2 / np.sum(taper ** 2)
    power = _smoothed(power, SMOOTHING_BINS * nfft / n_control)
    kappa = np.fft.rfftfreq(nfft, dx)
    keep = np.ones(power.shape, dtype=bool)
    if cancelled.max_frequency_hz is not None:
        keep = cancelled.speed_m_s[runs][:, None] * kappa[None, :] <= cancelled.max_frequency_hz
    mean = np.array([p[k].mean() if k.any() else 0.0 for p, k in zip(power, keep)])
    gains = np.where(keep, 1.0 / np.sqrt(power + FLOOR_SHARE * mean[:, None] + 1e-300), 0.0)
    scale = np.sqrt(np.array([np.mean(g[k] ** 2) if k.any() else 1.0 for g, k in zip(gains, keep)]))
    return gains / scale[:, None]


def _smoothed(power: np.ndarray, width_bins: float) -> np.ndarray:
    """``power`` (run, bin) smoothed along the bins by a Hann kernel ``width_bins`` wide, the ends reflected."""
    half = max(1, int(np.ceil(width_bins / 2.0)))
    kernel = np.hanning(2 * half + 3)[1:-1]
    kernel /= kernel.sum()
    padded = np.pad(power, ((0, 0), (half, half)), mode="reflect")
    return np.array([np.convolve(row, kernel, mode="valid") for row in padded])
