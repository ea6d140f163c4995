"""Wheel inputs to the rail: periodic out-of-roundness, and band-limited levels of a profile.

:func:`out_of_round_profile` is the radial deviation of an out-of-round wheel
along the rolled distance; :func:`band_rms` and :func:`band_rms_ratio` measure
a profile's content in a wavelength band (e.g. a wheel's own roughness
against the shared track profile in the 1-10 m band).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.fft as sp_fft

from ishm.errors import ParameterError
from ishm.messages import plain
from sim.irregularity import _band, _positive_float, profile_samples

__all__ = ["out_of_round_profile", "band_rms", "band_rms_ratio"]


def out_of_round_profile(x_m: Any, amplitudes_m: Any, orders: Any, diameter_m: float,
                         phases_rad: Any) -> np.ndarray:
    """Radial deviation of an out-of-round wheel along the rail, m.

    ``r(x) = sum_k A_k cos(n_k * 2*pi * x / (pi*D) + phi_k)``: the wheel's
    circumference ``pi*D`` [m] is its period along the rolled distance, so
    order ``n_k`` has the wavelength ``pi*D/n_k`` [m] and, at speed ``v``
    [m/s], the frequency ``n_k*v/(pi*D)`` [Hz].

    Parameters
    ----------
    x_m : array_like
        Positions of the wheel's contact point along the track [m].
    amplitudes_m : array_like
        ``A_k`` [m], one per order.
    orders : array_like of int
        Harmonic orders ``n_k`` >= 1 (1 eccentricity, 2 ovality, 3 triangular,
        higher ones polygons).
    diameter_m : float
        Wheel diameter ``D`` [m].
    phases_rad : array_like
        ``phi_k`` [rad], the phase of each order at ``x = 0`` (the bridge's
        first support).

    Returns
    -------
    numpy.ndarray
        ``r`` [m], the shape of ``x_m``.
    """
    x = np.asarray(x_m, dtype=float)
    a = np.asarray(amplitudes_m, dtype=float)
    n = np.asarray(orders, dtype=float)
    phi = np.asarray(phases_rad, dtype=float)
    arg = n * (2.0 / float(diameter_m)) * x[..., None] + phi
    return np.sum(a * np.cos(arg), axis=-1)


def band_rms(r_m: Any, dx_m: float, wavelength_band_m: tuple[float, float] = (1.0, 10.0)) -> float:
    """Root-mean-square of a profile's content in a wavelength band, m.

    The profile's discrete Fourier transform is kept at wavenumbers
    ``1/lambda_max <= f <= 1/lambda_min`` [cycle/m] and the rms of what is
    kept is returned (Parseval), so the mean and everything outside the band
    are excluded.

    Parameters
    ----------
    r_m : array_like
        1-D profile samples [m] on a uniform grid, at least 8 samples.
    dx_m : float
        Grid spacing [m], > 0.
    wavelength_band_m : (float, float)
        ``(lambda_min_m, lambda_max_m)`` [m]; ``lambda_min`` >= ``2*dx_m``.

    Returns
    -------
    float
        Band-limited rms [m].
    """
    r = profile_samples(r_m)
    dx = _positive_float("dx_m", dx_m)
    lam_min, lam_max = _band(wavelength_band_m)
    if lam_min < 2 * dx:
        raise ParameterError(f"wavelength_band_m={plain(wavelength_band_m)} has lambda_min={plain(lam_min)} m below "
                             f"the Nyquist limit 2*dx_m={plain(2 * dx)} m; raise lambda_min")
    spectrum = sp_fft.rfft(r)
    f = sp_fft.rfftfreq(r.size, d=dx)
    keep = (f >= 1.0 / lam_max) & (f <= 1.0 / lam_min)
    weight = np.full(f.size, 2.0)
    weight[0] = 1.0
    if r.size % 2 == 0:
        weight[-1] = 1.0
    power = np.sum(weight[keep] * np.abs(spectrum[keep]) ** 2) / r.size**2
    return float(np.sqrt(power))


def band_rms_ratio(r_m: Any, reference_m: Any, dx_m: float,
                   wavelength_band_m: tuple[float, float] = (1.0, 10.0)) -> float:
    """Band-limited rms of ``r_m`` over that of ``reference_m`` (:func:`band_rms`), dimensionless.

    E.g. the level of a wheel's own roughness relative to the shared track
    profile in the 1-10 m band.  Both profiles are on the same grid spacing
    ``dx_m`` [m]; ``wavelength_band_m`` is ``(lambda_min_m, lambda_max_m)``.
    """
    ref = band_rms(reference_m, dx_m, wavelength_band_m)
    if ref == 0:
        raise ParameterError(f"reference_m has no content in the {plain(wavelength_band_m)} m wavelength band; "
                             "the ratio is undefined")
    return band_rms(r_m, dx_m, wavelength_band_m) / ref
