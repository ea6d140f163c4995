"""Vertical track irregularity profiles for the train-bridge simulator.

This module provides

* one-sided power spectral densities (PSDs) of the vertical track profile as
  pure functions of the spatial angular frequency ``omega`` [rad/m], returning
  ``S(omega)`` in m²/(rad/m) (:func:`german_vertical_psd`,
  :func:`fra_vertical_psd`, and the name registry :func:`psd_function`);
* :func:`generate_profile`, which draws a random stationary profile ``r(x)``
  [m] with a given PSD restricted to a wavelength band, by the spectral
  representation evaluated with one inverse FFT;
* :class:`TrackProfile`, the generated profile together with a cubic spline
  that gives ``r``, ``dr/dx`` and ``d²r/dx²`` at arbitrary positions, so that
  the wheel displacement ``r``, velocity ``v·r'`` and acceleration ``v²·r''``
  fed to the simulator are mutually consistent;
* :func:`profile_psd`, a Welch estimate of the one-sided PSD of a profile in
  m²/(rad/m) versus omega [rad/m], and :func:`band_variance`, the integral of a
  PSD over a wavelength band [m²].

Conventions
-----------
``omega = 2*pi/wavelength`` is the spatial *angular* frequency [rad/m]; the
PSDs are one-sided, i.e. ``var(r) = integral_0^inf S(omega) d(omega)``.  A PSD
per cycle/m, ``S_f(f)`` with ``f = 1/wavelength``, relates to it by
``S(omega) = S_f(f) / (2*pi)``.

Shared profile plus wheel roughness
-----------------------------------
All wheelsets of a train run over the *same* track, so the simulator evaluates
one shared profile at every wheel position.  An optional small wheel-specific
(or rail-specific) roughness is an independent profile with a smaller
amplitude, e.g. ``generate_profile(..., scale=0.1, seed=...)`` (``scale``
multiplies the amplitude, so the PSD is multiplied by ``scale**2``, here
1/100), with a seed of its own for every wheel.  Because spline interpolation
is linear in the data, the total input of a wheel is simply the sum of the two
``evaluate`` tuples::

    shared = generate_profile("german-low", 600.0, seed=1)
    seeds = np.random.SeedSequence(2).spawn(n_wheelsets)
    rough = [generate_profile("german-low", 600.0, scale=0.1,
                              seed=np.random.default_rng(s)) for s in seeds]
    r, dr, d2r = (a + b for a, b in zip(shared.evaluate(x), rough[i].evaluate(x)))

References
----------
.. [1] Guo, W. W., Xia, H., De Roeck, G., Liu, K. (2012). Integral model for
   train-track-bridge interaction on the Sesia viaduct: dynamic simulation and
   critical assessment. Computers & Structures 112-113, 205-216,
   doi:10.1016/j.compstruc.2012.09.001 (German high-speed spectra, Eq. 14 of
   the project's reference text).  The same constants (A_v = 4.032e-7 /
   1.080e-6 m²·rad/m, Omega_c = 0.8246, Omega_r = 0.0206 rad/m) are
   tabulated in Zhai, *Vehicle-Track Coupled Dynamics*, and Lei, *High Speed
   Railway Track Dynamics* (2017), Ch. 5, and used in many public codes.
.. [2] FRA track classes 1-6, vertical profile, ``k = 0.25``, A_v in
   cm²·rad/m, Omega_c = 0.8245 rad/m: as reproduced in Lei (2017), Ch. 5,
   and Garg & Dukkipati, *Dynamics of Railway Vehicle Systems* (1984).
"""

from __future__ import annotations

import math
import numbers
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import fft as sp_fft
from scipy import integrate, signal
from scipy.interpolate import CubicSpline

from ishm.errors import ParameterError
from ishm.messages import plain

__all__ = [
    "GERMAN_VERTICAL_PARAMETERS",
    "FRA_VERTICAL_PARAMETERS",
    "PSD_NAMES",
    "german_vertical_psd",
    "fra_vertical_psd",
    "psd_function",
    "band_variance",
    "generate_profile",
    "profile_psd",
    "TrackProfile",
]

# ---------------------------------------------------------------------------
# PSD constants
# ---------------------------------------------------------------------------

#: German high-speed spectra, vertical profile (Guo et al. 2012, Eq. 14).
#: ``level -> (A_v [m²·rad/m], Omega_c [rad/m], Omega_r [rad/m])``.
#: (The same table gives A_a = 2.119e-7 / 6.125e-7 m·rad and
#: Omega_s = 0.4380 rad/m for alignment and cross level; they are not used by
#: the vertical formula.)
GERMAN_VERTICAL_PARAMETERS: dict[str, tuple[float, float, float]] = {
    "low": (4.032e-7, 0.8246, 0.0206),
    "high": (1.080e-6, 0.8246, 0.0206),
}

#: FRA track classes, vertical profile.  ``class -> (A_v [cm²·rad/m],
#: Omega_c [rad/m])``; class 1 is the worst track, class 6 the best.
FRA_VERTICAL_PARAMETERS: dict[int, tuple[float, float]] = {
    1: (1.2107, 0.8245),
    2: (1.0181, 0.8245),
    3: (0.6816, 0.8245),
    4: (0.5376, 0.8245),
    5: (0.2095, 0.8245),
    6: (0.0339, 0.8245),
}

#: Factor ``k`` of the FRA vertical-profile formula.
FRA_K = 0.25

_CM2_TO_M2 = 1.0e-4

#: Valid names for :func:`psd_function` and ``generate_profile(psd=...)``.
PSD_NAMES: tuple[str, ...] = ("german-low", "german-high") + tuple(
    f"fra-{c}" for c in sorted(FRA_VERTICAL_PARAMETERS)
)

#: Minimum FFT period, in multiples of the longest wavelength of the band, so
#: that the lowest octave of the band is resolved by at least 10 frequency bins.
_MIN_PERIODS_OF_LAMBDA_MAX = 10
#: Fewer samples per shortest wavelength than this make the spline curvature
#: d²r/dx² more than ~5 % wrong (cubic not-a-knot spline of a cosine).
_MIN_SAMPLES_PER_WAVELENGTH = 8
#: Gauss-Legendre nodes per frequency bin for the bin power integral.
_GAUSS_NODES = 8


def _as_omega(omega_rad_per_m: Any) -> np.ndarray:
    """Validate spatial angular frequencies [rad/m] (finite or inf, >= 0)."""
    omega = np.asarray(omega_rad_per_m, dtype=float)
    if np.any(np.isnan(omega)) or np.any(omega < 0):
        bad = omega[np.isnan(omega) | (omega < 0)].ravel()[0]
        raise ParameterError(
            f"omega_rad_per_m contains {plain(bad)}; a one-sided PSD is defined for "
            "omega >= 0 rad/m only, pass non-negative spatial angular frequencies"
        )
    return omega


def german_vertical_psd(omega_rad_per_m: Any, level: str = "low") -> np.ndarray:
    """German high-speed vertical-profile PSD.

    ``S_v(omega) = A_v * Omega_c**2 / ((omega**2 + Omega_r**2) *
    (omega**2 + Omega_c**2))`` with ``Omega_c = 0.8246 rad/m``,
    ``Omega_r = 0.0206 rad/m`` and ``A_v = 4.032e-7 m²·rad/m`` ("low
    interference") or ``1.080e-6 m²·rad/m`` ("high interference"); Guo, Xia,
    De Roeck & Liu (2012), Computers & Structures 112-113 (see [1] in the
    module docstring).  The
    spectrum is usually applied for wavelengths of about 1-80 m.

    Parameters
    ----------
    omega_rad_per_m : array_like
        Spatial angular frequency ``2*pi/wavelength`` [rad/m], >= 0.
    level : {"low", "high"}
        Interference level (track quality: "low" is the better track).

    Returns
    -------
    numpy.ndarray
        One-sided PSD ``S(omega)`` [m²/(rad/m)], same shape as the input.

    Raises
    ------
    ValueError
        If ``level`` is unknown or ``omega`` is negative or NaN.
    """
    try:
        a_v, omega_c, omega_r = GERMAN_VERTICAL_PARAMETERS[level]
    except (KeyError, TypeError):
        raise ParameterError(
            f"level={level!r} is not a German spectrum level; use 'low' or 'high'"
        ) from None
    omega = _as_omega(omega_rad_per_m)
    w2 = omega * omega
    return a_v * omega_c**2 / ((w2 + omega_r**2) * (w2 + omega_c**2))


def fra_vertical_psd(omega_rad_per_m: Any, track_class: int = 6) -> np.ndarray:
    """US FRA vertical-profile PSD of track classes 1-6.

    ``S_v(omega) = k * A_v * Omega_c**2 / (omega**2 * (omega**2 + Omega_c**2))``
    with ``k = 0.25`` and the FRA class table (A_v in cm²·rad/m, Omega_c in
    rad/m): class 1: 1.2107, 0.8245; class 2: 1.0181, 0.8245; class 3: 0.6816,
    0.8245; class 4: 0.5376, 0.8245; class 5: 0.2095, 0.8245; class 6: 0.0339,
    0.8245 (see [2] in the module docstring).  The formula is
    commonly quoted in cm²/(rad/m); here ``A_v`` is converted to m²·rad/m
    (times 1e-4) so the result is in **m²/(rad/m)**.  Usually applied for
    wavelengths of about 1.5-300 m.  The spectrum diverges as ``omega -> 0``
    (``inf`` is returned at ``omega = 0``).

    Parameters
    ----------
    omega_rad_per_m : array_like
        Spatial angular frequency ``2*pi/wavelength`` [rad/m], >= 0.
    track_class : int
        FRA track class, 1 (worst) ... 6 (best).

    Returns
    -------
    numpy.ndarray
        One-sided PSD ``S(omega)`` [m²/(rad/m)], same shape as the input.

    Raises
    ------
    ValueError
        If ``track_class`` is not 1-6 or ``omega`` is negative or NaN.
    """
    if isinstance(track_class, bool) or track_class not in FRA_VERTICAL_PARAMETERS:
        raise ParameterError(
            f"track_class={track_class!r} is not an FRA track class; use an "
            "integer 1 (worst) to 6 (best)"
        )
    a_v_cm2, omega_c = FRA_VERTICAL_PARAMETERS[int(track_class)]
    a_v = a_v_cm2 * _CM2_TO_M2
    omega = _as_omega(omega_rad_per_m)
    w2 = omega * omega
    with np.errstate(divide="ignore"):
        return FRA_K * a_v * omega_c**2 / (w2 * (w2 + omega_c**2))


def _make_german(level: str) -> Callable[[Any], np.ndarray]:
    def psd(omega_rad_per_m: Any) -> np.ndarray:
        return german_vertical_psd(omega_rad_per_m, level)

    psd.__name__ = f"german-{level}"
    psd.__doc__ = (
        f"German high-speed vertical PSD, {level} interference: "
        "S(omega [rad/m]) in m²/(rad/m)."
    )
    return psd


def _make_fra(track_class: int) -> Callable[[Any], np.ndarray]:
    def psd(omega_rad_per_m: Any) -> np.ndarray:
        return fra_vertical_psd(omega_rad_per_m, track_class)

    psd.__name__ = f"fra-{track_class}"
    psd.__doc__ = (
        f"FRA class {track_class} vertical PSD: S(omega [rad/m]) in m²/(rad/m)."
    )
    return psd


_REGISTRY: dict[str, Callable[[Any], np.ndarray]] = {
    "german-low": _make_german("low"),
    "german-high": _make_german("high"),
    **{f"fra-{c}": _make_fra(c) for c in sorted(FRA_VERTICAL_PARAMETERS)},
}


def psd_function(name: str) -> Callable[[Any], np.ndarray]:
    """Look up a vertical-profile PSD by name.

    Parameters
    ----------
    name : str
        One of :data:`PSD_NAMES`: ``"german-low"``, ``"german-high"``,
        ``"fra-1"`` ... ``"fra-6"`` (case and surrounding blanks ignored).

    Returns
    -------
    callable
        Pure vectorised function ``S(omega_rad_per_m) -> numpy.ndarray`` giving
        the one-sided PSD in m²/(rad/m); its ``__name__`` is the canonical name.

    Raises
    ------
    ValueError
        If the name is unknown; the message lists the valid names.
    """
    key = name.strip().lower() if isinstance(name, str) else name
    try:
        return _REGISTRY[key]
    except (KeyError, TypeError):
        raise ParameterError(
            f"unknown track irregularity PSD {name!r}; use one of "
            f"{', '.join(PSD_NAMES)} (or pass a callable S(omega_rad_per_m))"
        ) from None


def _resolve_psd(psd: str | Callable[[Any], Any]) -> tuple[Callable[[Any], Any], str]:
    if isinstance(psd, str):
        fn = psd_function(psd)
        return fn, fn.__name__
    if callable(psd):
        return psd, getattr(psd, "__name__", repr(psd))
    raise ParameterError(
        f"psd={psd!r} is neither a PSD name nor a callable; use one of "
        f"{', '.join(PSD_NAMES)} or a function S(omega_rad_per_m)"
    )


# ---------------------------------------------------------------------------
# Validation helpers
# ---------------------------------------------------------------------------


def _positive_float(name: str, value: Any, *, allow_zero: bool = False) -> float:
    ok_type = isinstance(value, numbers.Real) and not isinstance(value, bool)
    v = float(value) if ok_type else math.nan
    if not ok_type or not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        what = "finite number >= 0" if allow_zero else "finite number > 0"
        raise ParameterError(f"{name}={plain(value)} is invalid; it must be a {what}")
    return v


def _finite_float(name: str, value: Any) -> float:
    ok_type = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if not ok_type or not math.isfinite(float(value)):
        raise ParameterError(f"{name}={plain(value)} is invalid; it must be a finite number")
    return float(value)


def _band(wavelength_band_m: Any) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in wavelength_band_m)
    except (TypeError, ValueError):
        raise ParameterError(
            f"wavelength_band_m={plain(wavelength_band_m)} is invalid; it must be a "
            "pair (lambda_min_m, lambda_max_m) of numbers"
        ) from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise ParameterError(
            f"wavelength_band_m={plain(wavelength_band_m)} is invalid; it must be "
            "(lambda_min_m, lambda_max_m) with 0 < lambda_min_m < lambda_max_m, finite"
        )
    return lo, hi


def profile_samples(r_m: Any) -> np.ndarray:
    """``r_m`` as a float array of profile samples [m], checked: finite, 1-D, at least 8 samples."""
    r = np.asarray(r_m, dtype=float)
    if r.ndim != 1 or r.size < 8 or not np.all(np.isfinite(r)):
        raise ParameterError(f"r_m must be a finite 1-D array of at least 8 samples; got shape {r.shape}")
    return r


def _rng(seed: Any) -> tuple[np.random.Generator, int | None]:
    if seed is None:
        return np.random.default_rng(), None
    if isinstance(seed, np.random.Generator):
        return seed, None
    if isinstance(seed, numbers.Integral) and not isinstance(seed, bool) and seed >= 0:
        return np.random.default_rng(int(seed)), int(seed)
    raise ParameterError(
        f"seed={plain(seed)} is invalid; it must be None, a non-negative int or a "
        "numpy.random.Generator"
    )


# ---------------------------------------------------------------------------
# Band integral
# ---------------------------------------------------------------------------


def band_variance(
    psd: str | Callable[[Any], Any] = "german-low",
    wavelength_band_m: tuple[float, float] = (1.0, 80.0),
) -> float:
    """Variance [m²] of a profile with PSD ``psd`` restricted to a band.

    Computes ``integral S(omega) d(omega)`` from ``2*pi/lambda_max`` to
    ``2*pi/lambda_min`` [rad/m] by adaptive quadrature in ``log(omega)``.

    Parameters
    ----------
    psd : str or callable
        PSD name (see :data:`PSD_NAMES`) or function ``S(omega_rad_per_m)``
        returning m²/(rad/m).
    wavelength_band_m : tuple of float
        ``(lambda_min_m, lambda_max_m)`` [m].

    Returns
    -------
    float
        Band variance [m²]; ``sqrt`` of it is the rms profile [m].
    """
    fn, _ = _resolve_psd(psd)
    lam_min, lam_max = _band(wavelength_band_m)
    u_lo, u_hi = math.log(2 * math.pi / lam_max), math.log(2 * math.pi / lam_min)

    def integrand(u: float) -> float:
        w = math.exp(u)
        return float(fn(np.asarray(w))) * w

    value, _ = integrate.quad(integrand, u_lo, u_hi, limit=200, epsabs=0.0, epsrel=1e-10)
    return float(value)


def _bin_power(
    fn: Callable[[Any], Any], d_omega: float, k: np.ndarray, omega_lo: float, omega_hi: float
) -> np.ndarray:
    """``integral S`` [m²] over each bin ``[(k-1/2), (k+1/2)]*d_omega`` ∩ band."""
    lower = np.maximum((k - 0.5) * d_omega, omega_lo)
    upper = np.minimum((k + 0.5) * d_omega, omega_hi)
    nodes, weights = np.polynomial.legendre.leggauss(_GAUSS_NODES)
    half = 0.5 * (upper - lower)
    mid = 0.5 * (upper + lower)
    omega = mid[:, None] + half[:, None] * nodes[None, :]
    s = np.asarray(fn(omega), dtype=float).reshape(omega.shape)
    if not np.all(np.isfinite(s)) or np.any(s < 0):
        raise ParameterError(
            "psd returned negative or non-finite values inside the wavelength band; "
            "it must be a one-sided PSD S(omega) >= 0 in m²/(rad/m)"
        )
    return np.clip(half, 0.0, None) * (s @ weights)


# ---------------------------------------------------------------------------
# Profile
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class TrackProfile:
    """A vertical track profile on a grid, with a cubic spline for evaluation.

    Instances are immutable; the arrays are stored read-only.  The spline
    (scipy ``CubicSpline``, not-a-knot) is built once at construction and its
    piecewise-cubic coefficients are kept; :meth:`evaluate` locates each query
    by arithmetic on a uniform grid (binary search otherwise) and evaluates the
    cubic and its two derivatives (a few ms for 10**5 positions).

    Parameters
    ----------
    x_m : array_like
        Strictly increasing positions along the track [m] (uniform grid when
        made by :func:`generate_profile`), at least 4 points.
    r_m : array_like
        Vertical irregularity at ``x_m`` [m] (positive upwards is the usual
        convention of the simulator; the sign is not interpreted here).
    psd_name : str
        Name of the PSD the profile was drawn from (``"measured"`` or similar
        for data).
    wavelength_band_m : tuple of float
        ``(lambda_min_m, lambda_max_m)`` [m] of the generated content.
    seed : int or None
        Integer seed used, or None (no seed, or a ``Generator`` was passed).
    scale : float
        Amplitude factor applied to the profile (PSD factor ``scale**2``).
    """

    x_m: np.ndarray
    r_m: np.ndarray
    psd_name: str = "custom"
    wavelength_band_m: tuple[float, float] = (math.nan, math.nan)
    seed: int | None = None
    scale: float = 1.0
    _coef: np.ndarray = field(init=False, repr=False, compare=False)
    _uniform: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        x = np.array(self.x_m, dtype=float)
        r = np.array(self.r_m, dtype=float)
        if x.ndim != 1 or x.shape != r.shape or x.size < 4:
            raise ParameterError(
                f"x_m and r_m must be 1-D arrays of the same length >= 4; got shapes "
                f"{x.shape} and {r.shape}"
            )
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(r))):
            raise ParameterError("x_m and r_m must be finite; remove NaN/inf samples")
        if np.any(np.diff(x) <= 0):
            raise ParameterError("x_m must be strictly increasing; sort the profile samples")
        x.setflags(write=False)
        r.setflags(write=False)
        object.__setattr__(self, "x_m", x)
        object.__setattr__(self, "r_m", r)
        object.__setattr__(self, "wavelength_band_m", tuple(float(v) for v in self.wavelength_band_m))
        spline = CubicSpline(x, r, bc_type="not-a-knot")
        # Piecewise-cubic coefficients, one row per interval: r = c0 t³ + c1 t² +
        # c2 t + c3 with t = x - x_i (the PPoly coefficients of the spline).
        coef = np.ascontiguousarray(spline.c.T)
        coef.setflags(write=False)
        # Uniform grid (to 1e-6 dx): locate queries by arithmetic instead of a
        # binary search; an index off by one at a knot is harmless (C² spline).
        dx_mean = (x[-1] - x[0]) / (x.size - 1)
        x_lin = x[0] + dx_mean * np.arange(x.size)
        uniform = bool(np.max(np.abs(x - x_lin)) <= 1e-6 * dx_mean)
        object.__setattr__(self, "_coef", coef)
        object.__setattr__(self, "_uniform", uniform)

    # -- properties -------------------------------------------------------
    @property
    def x_start_m(self) -> float:
        """First position of the profile [m]."""
        return float(self.x_m[0])

    @property
    def x_end_m(self) -> float:
        """Last position of the profile [m]."""
        return float(self.x_m[-1])

    @property
    def dx_m(self) -> float:
        """Mean grid spacing [m] (exact spacing for generated profiles)."""
        return (self.x_end_m - self.x_start_m) / (self.x_m.size - 1)

    @property
    def rms_m(self) -> float:
        """Root-mean-square of ``r_m`` about its mean [m]."""
        return float(np.std(self.r_m))

    # -- evaluation -------------------------------------------------------
    def _locate(self, x_m: Any) -> tuple[np.ndarray, np.ndarray]:
        """Validate positions; return (interval index, local coordinate t [m])."""
        x = np.asarray(x_m, dtype=float)
        x0, x1 = self.x_start_m, self.x_end_m
        tol = 1e-9 * self.dx_m + 4 * np.finfo(float).eps * max(abs(x0), abs(x1))
        if x.size:
            lo, hi = np.min(x), np.max(x)  # NaN propagates into both
            if math.isnan(lo):
                raise ParameterError("x_m contains NaN; pass finite positions in m")
            if not (lo >= x0 - tol and hi <= x1 + tol):
                raise ParameterError(
                    f"x_m spans [{plain(lo)}, {plain(hi)}] m, outside the profile "
                    f"[{plain(x0)}, {plain(x1)}] m; generate a longer profile or shift x_start_m"
                )
        x = np.clip(x, x0, x1)
        n_int = self.x_m.size - 1
        if self._uniform:
            i = np.floor((x - x0) / self.dx_m).astype(np.intp)
        else:
            i = np.searchsorted(self.x_m, x, side="right") - 1
        i = np.clip(i, 0, n_int - 1)
        return i, x - self.x_m[i]

    def evaluate(self, x_m: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Profile, slope and curvature at arbitrary positions.

        Parameters
        ----------
        x_m : array_like
            Positions [m] inside ``[x_start_m, x_end_m]``; any shape.

        Returns
        -------
        r_m : numpy.ndarray
            Vertical irregularity [m].
        dr_dx : numpy.ndarray
            Slope ``dr/dx`` [m/m]; the wheel velocity is ``v * dr_dx`` [m/s].
        d2r_dx2 : numpy.ndarray
            Curvature ``d²r/dx²`` [1/m]; the wheel acceleration at constant
            speed is ``v**2 * d2r_dx2`` [m/s²].

        All three have the shape of ``x_m`` and come from the same cubic
        spline, so they are exact derivatives of one another (r'' is
        continuous and piecewise linear).

        Raises
        ------
        ValueError
            If a position is outside the profile or NaN.
        """
        i, t = self._locate(x_m)
        c = self._coef[i]
        c0, c1, c2, c3 = c[..., 0], c[..., 1], c[..., 2], c[..., 3]
        r = ((c0 * t + c1) * t + c2) * t + c3
        dr = (3.0 * c0 * t + 2.0 * c1) * t + c2
        d2r = 6.0 * c0 * t + 2.0 * c1
        return r[()], dr[()], d2r[()]

    def displacement(self, x_m: Any) -> np.ndarray:
        """Vertical irregularity ``r`` [m] at positions ``x_m`` [m] (cubic spline).

        Raises
        ------
        ValueError
            If a position is outside the profile or NaN.
        """
        i, t = self._locate(x_m)
        c = self._coef[i]
        return (((c[..., 0] * t + c[..., 1]) * t + c[..., 2]) * t + c[..., 3])[()]

    def __call__(self, x_m: Any) -> np.ndarray:
        """Same as :meth:`displacement`."""
        return self.displacement(x_m)


def generate_profile(
    psd: str | Callable[[Any], Any] = "german-low",
    length_m: float = 1000.0,
    dx_m: float = 0.05,
    wavelength_band_m: tuple[float, float] = (1.0, 80.0),
    seed: int | np.random.Generator | None = None,
    *,
    scale: float = 1.0,
    x_start_m: float = 0.0,
) -> TrackProfile:
    """Draw a random stationary vertical track profile with a given PSD.

    Spectral representation: ``r(x) = scale * sum_k a_k cos(omega_k x + phi_k)``
    with independent uniform phases ``phi_k``, frequencies
    ``omega_k = k * d_omega``, ``d_omega = 2*pi/(N*dx_m)`` [rad/m], and
    amplitudes ``a_k = sqrt(2 * P_k)`` where ``P_k`` [m²] is the integral of
    ``S`` over bin ``k`` clipped to the band ``[2*pi/lambda_max,
    2*pi/lambda_min]`` (8-point Gauss-Legendre per bin).  The sum is evaluated
    on the whole grid by one inverse real FFT of length ``N``, where ``N`` is
    the number of samples, or more if needed so that the FFT period
    ``N*dx_m`` is at least 10 ``lambda_max`` (the profile is then the first
    part of a longer periodic realisation).

    When the FFT period equals the profile (``length_m >= 10 * lambda_max``,
    e.g. 1-80 m band and >= 800 m), the variance of the returned profile
    equals ``scale**2 * band_variance(psd, wavelength_band_m)`` to rounding
    error, its mean is zero and it has no content outside the band.  For
    shorter profiles these hold in expectation.

    Parameters
    ----------
    psd : str or callable
        PSD name (see :data:`PSD_NAMES`, e.g. ``"german-low"``, ``"fra-4"``) or
        a vectorised function ``S(omega_rad_per_m)`` giving a one-sided PSD in
        m²/(rad/m).
    length_m : float
        Length to cover [m], > 0.  The grid is ``x_start_m + dx_m * arange(n)``
        with ``n = ceil(length_m / dx_m) + 1`` (at least 4), so it reaches at
        least ``x_start_m + length_m``.
    dx_m : float
        Grid spacing [m], > 0; ``lambda_min >= 2 * dx_m`` (Nyquist) is
        required and ``lambda_min >= 8 * dx_m`` is advised (a ``UserWarning`` is
        issued below that: the spline curvature error then exceeds ~5 %).
    wavelength_band_m : tuple of float
        ``(lambda_min_m, lambda_max_m)`` [m], the wavelengths kept.  The
        German spectra are usually used for 1-80 m, FRA for 1.5-300 m.
    seed : int, numpy.random.Generator or None
        Same int seed gives an identical profile (for the same other
        arguments).  For independent wheel roughness profiles use separate
        seeds, e.g. generators from ``numpy.random.SeedSequence(s).spawn(n)``.
    scale : float, keyword-only
        Amplitude factor >= 0 (PSD factor ``scale**2``): ``scale=0.1`` gives a
        profile with 1/100 of the PSD, e.g. a small wheel-specific roughness
        added to a shared track profile (see the module docstring).
    x_start_m : float, keyword-only
        Position of the first sample [m].

    Returns
    -------
    TrackProfile
        The profile on its grid plus spline evaluation (r, r', r'').

    Raises
    ------
    ValueError
        For a non-positive or non-finite ``length_m`` or ``dx_m``, a band with
        ``lambda_min >= lambda_max`` or ``lambda_min < 2 * dx_m``, a negative
        ``scale``, a bad ``seed`` or an unknown PSD name.

    Examples
    --------
    >>> p = generate_profile("german-low", 2000.0, seed=7)
    >>> r, dr_dx, d2r_dx2 = p.evaluate([10.0, 10.3])
    """
    fn, psd_name = _resolve_psd(psd)
    length = _positive_float("length_m", length_m)
    dx = _positive_float("dx_m", dx_m)
    lam_min, lam_max = _band(wavelength_band_m)
    amp = _positive_float("scale", scale, allow_zero=True)
    x0 = _finite_float("x_start_m", x_start_m)
    _check_sampling(wavelength_band_m, lam_min, dx)
    rng, int_seed = _rng(seed)

    n_points = max(int(math.ceil(length / dx - 1e-9)) + 1, 4)
    n_min = int(math.ceil(_MIN_PERIODS_OF_LAMBDA_MAX * lam_max / dx))
    n_fft = n_points if n_points >= n_min else sp_fft.next_fast_len(n_min, real=True)

    r = _spectral_sum(fn, n_points, n_fft, dx, lam_min, lam_max, amp, rng)
    x = x0 + dx * np.arange(n_points)
    return TrackProfile(
        x_m=x,
        r_m=r,
        psd_name=psd_name,
        wavelength_band_m=(lam_min, lam_max),
        seed=int_seed,
        scale=amp,
    )


def _check_sampling(wavelength_band_m, lam_min: float, dx: float) -> None:
    """Refuse a shortest wavelength (m) below the Nyquist limit ``2 dx``; warn below 8 samples per wavelength."""
    if lam_min < 2 * dx:
        raise ParameterError(
            f"wavelength_band_m={plain(wavelength_band_m)} has lambda_min={plain(lam_min)} m below "
            f"the Nyquist limit 2*dx_m={plain(2 * dx)} m; raise lambda_min or reduce dx_m"
        )
    if lam_min < _MIN_SAMPLES_PER_WAVELENGTH * dx:
        warnings.warn(
            f"dx_m={plain(dx)} m gives only {lam_min / dx:.1f} samples per shortest "
            f"wavelength {plain(lam_min)} m; spline curvature d2r/dx2 is then >5 % wrong, "
            f"use dx_m <= {plain(lam_min / _MIN_SAMPLES_PER_WAVELENGTH)} m",
            stacklevel=3,
        )


def _spectral_sum(fn, n_points: int, n_fft: int, dx: float, lam_min: float, lam_max: float, amp: float,
                  rng) -> np.ndarray:
    """The first ``n_points`` samples (m) of ``amp * sum_k a_k cos(omega_k x + phi_k)`` by one inverse real FFT."""
    d_omega = 2 * math.pi / (n_fft * dx)
    omega_lo, omega_hi = 2 * math.pi / lam_max, 2 * math.pi / lam_min
    k_all = np.arange(n_fft // 2 + 1)
    phases = rng.uniform(0.0, 2 * math.pi, size=k_all.size)  # drawn for every bin
    k_nyq = n_fft // 2 if n_fft % 2 == 0 else n_fft  # Nyquist bin excluded
    in_band = (
        (k_all >= 1)
        & (k_all != k_nyq)
        & ((k_all + 0.5) * d_omega > omega_lo)
        & ((k_all - 0.5) * d_omega < omega_hi)
    )
    k = k_all[in_band]
    spectrum = np.zeros(k_all.size, dtype=complex)
    if k.size:
        a_k = np.sqrt(2.0 * _bin_power(fn, d_omega, k.astype(float), omega_lo, omega_hi))
        spectrum[k] = (0.5 * n_fft * amp) * a_k * np.exp(1j * phases[k])
    return sp_fft.irfft(spectrum, n=n_fft)[:n_points]


# ---------------------------------------------------------------------------
# PSD estimate
# ---------------------------------------------------------------------------


def profile_psd(
    r_m: Any,
    dx_m: float,
    nperseg: int | None = None,
    *,
    window: str = "hann",
) -> tuple[np.ndarray, np.ndarray]:
    """Welch estimate of the one-sided PSD of a profile, per rad/m.

    ``scipy.signal.welch`` with sampling rate ``1/dx_m`` [samples/m] gives
    ``S_f(f)`` in m²/(cycle/m) at ``f`` [cycle/m]; this returns
    ``omega = 2*pi*f`` [rad/m] and ``S(omega) = S_f(f) / (2*pi)``
    [m²/(rad/m)], so ``sum(S) * d_omega`` is the variance [m²].  Segments
    overlap by 50 % and are mean-detrended.

    Parameters
    ----------
    r_m : array_like
        1-D profile samples [m] on a uniform grid, at least 8 samples.
    dx_m : float
        Grid spacing [m], > 0.
    nperseg : int, optional
        Segment length [samples], ``2 <= nperseg <= len(r_m)``; the frequency
        resolution is ``2*pi/(nperseg*dx_m)`` rad/m.  Default: the largest power
        of two <= ``len(r_m)/8`` (about 15 averages), but at least
        ``min(256, len(r_m))``.
    window : str, keyword-only
        Window name for ``scipy.signal.welch``.

    Returns
    -------
    omega_rad_per_m : numpy.ndarray
        Spatial angular frequencies [rad/m], from 0 to ``pi/dx_m``.
    psd_m2_per_rad_per_m : numpy.ndarray
        One-sided PSD estimate [m²/(rad/m)].
    """
    r = profile_samples(r_m)
    dx = _positive_float("dx_m", dx_m)
    n = r.size
    if nperseg is None:
        seg = 2 ** int(math.floor(math.log2(n / 8))) if n >= 16 else n
        seg = max(seg, min(256, n))
    else:
        if (
            not isinstance(nperseg, numbers.Integral)
            or isinstance(nperseg, bool)
            or not 2 <= nperseg <= n
        ):
            raise ParameterError(
                f"nperseg={plain(nperseg)} is invalid; it must be an integer in [2, {n}] "
                "(the number of samples)"
            )
        seg = int(nperseg)
    f, s_f = signal.welch(
        r, fs=1.0 / dx, window=window, nperseg=seg, noverlap=seg // 2,
        detrend="constant", scaling="density", return_onesided=True,
    )
    return 2 * np.pi * f, s_f / (2 * np.pi)
