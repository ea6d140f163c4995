"""Helpers the stages share: a crossing's bogie channels, summed power spectra, peaks, speed flags."""

from __future__ import annotations

import numpy as np

from ishm.spectral import fourier, peak_frequency
from ishm.speeds import speed_report

__all__ = ["bogie_channels", "summed_power", "interior_peak", "speed_flags", "jackknife_std"]


def bogie_channels(c) -> dict:
    """A crossing's bogie acceleration channels: ``{bogie index: [channel names]}``."""
    out = {}
    for ch in c.channels:
        if ch.body == "bogie" and ch.quantity == "acceleration" and ch.index is not None:
            out.setdefault(int(ch.index), []).append(ch.name)
    return out


def summed_power(segments, fs: float, nfft: int, f_grid: np.ndarray) -> np.ndarray:
    """Sum of the Hann-windowed power spectra of ``segments`` (sampled at ``fs``, Hz), on ``f_grid`` (Hz)."""
    total = np.zeros_like(f_grid)
    for x in segments:
        f, X = fourier(x, fs, window="hann", nfft=nfft, detrend="constant")
        total += np.interp(f_grid, f, np.abs(X) ** 2)
    return total


def interior_peak(f_grid: np.ndarray, curve: np.ndarray, band: tuple):
    """Highest local maximum strictly inside the band (Hz; a maximum at a band edge is no peak), or None."""
    idx = np.flatnonzero((f_grid >= band[0]) & (f_grid <= band[1]))
    y = curve[idx]
    inner = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
    if inner.size == 0:
        return None
    k = idx[inner[np.argmax(y[inner])]]
    lo, hi = f_grid[max(k - 1, 0)], f_grid[min(k + 1, f_grid.size - 1)]
    return peak_frequency(f_grid, curve, lo, hi)


def speed_flags(speed_kmh: float, f_hat: float | None, span: float, train) -> dict:
    """A run's resonance/cancellation flags for the estimate ``f_hat`` (Hz; none without one or a spacing)."""
    spacing = train.bogie_spacing_m if train is not None else None
    if not spacing or not f_hat:
        return {}
    rep = speed_report(f_hat, span, spacing, run_speeds_kmh=(speed_kmh,),
                       max_speed_kmh=max(420.0, 1.2 * speed_kmh))
    return rep.runs[0].to_dict() if rep.runs else {}


def jackknife_std(estimates) -> float:
    """Jackknife standard error of leave-one-out estimates (same unit); inf for fewer than two."""
    jk = np.asarray(estimates, dtype=float)
    n = jk.size
    return float(np.sqrt((n - 1) / n * np.sum((jk - jk.mean()) ** 2))) if n > 1 else float("inf")
