"""Chance level of a Welch coherence estimate and the default segment length (see :mod:`ishm.coherence`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ishm.errors import ParameterError
from ishm.messages import plain
from ishm.spectral._welch import _resolve_segments

#: Default significance level alpha (a 95 % threshold).
DEFAULT_ALPHA = 0.05
#: Number of half-overlapping segments the default ``nperseg = 2 * (n // 8)`` gives.
DEFAULT_SEGMENTS = 7


def _check_alpha(alpha: Any) -> float:
    try:
        a = float(alpha)
    except (TypeError, ValueError):
        a = math.nan
    if isinstance(alpha, (bool, np.bool_)) or not (0.0 < a < 1.0):
        raise ParameterError(f"alpha={plain(alpha)} must be a significance level in (0, 1), e.g. 0.05")
    return a


def coherence_significance(n_effective: float, alpha: float = DEFAULT_ALPHA) -> float:
    """Coherence exceeded with probability ``alpha`` by unrelated signals.

    ``C_alpha = 1 - alpha ** (1 / (n_d - 1))`` for ``n_d`` independent Welch
    segments (Carter, Knapp & Nuttall 1973).  Pass the *effective* number of
    segments (:func:`effective_segments`) when segments overlap.

    Parameters
    ----------
    n_effective : float
        Number of independent segments ``n_d`` (may be fractional).
    alpha : float, default 0.05
        Significance level in (0, 1).

    Returns
    -------
    float
        Threshold, dimensionless; 1.0 when ``n_effective <= 1`` (a single
        segment has coherence identically 1).
    """
    a = _check_alpha(alpha)
    n = float(n_effective)
    if not math.isfinite(n) or n <= 0:
        raise ParameterError(f"n_effective={plain(n_effective)} must be a finite number of segments > 0")
    if n <= 1.0:
        return 1.0
    return float(1.0 - a ** (1.0 / (n - 1.0)))


def _effective(n_segments: int, w: np.ndarray, step: int) -> float:
    K = int(n_segments)
    if K <= 1:
        return float(K)
    w = np.asarray(w, dtype=float)
    norm = float(np.sum(w * w))
    total = 0.0
    for m in range(1, K):
        lag = m * step
        if lag >= w.size:
            break
        rho = float(np.sum(w[: w.size - lag] * w[lag:])) / norm
        total += (1.0 - m / K) * rho * rho
    return float(K / (1.0 + 2.0 * total))


def effective_segments(n_segments: int, nperseg: int, noverlap: int | None = None,
                       taper: Any = "hann") -> float:
    """Effective number of independent Welch segments (Percival & Walden 1993, Eq. 292b).

    ``n_eff = K / (1 + 2 sum_{m=1}^{K-1} (1 - m/K) rho(m)^2)`` with
    ``rho(m)`` the normalised overlap correlation of the taper shifted by
    ``m (nperseg - noverlap)`` samples.

    Parameters
    ----------
    n_segments : int
        Number of segments ``K`` (>= 1).
    nperseg : int
        Segment length, samples.
    noverlap : int, optional
        Overlap, samples; default ``nperseg // 2``.
    taper : str, tuple or array_like, default "hann"
        Segment taper as for :func:`ishm.spectral.psd_welch`.

    Returns
    -------
    float
        ``n_eff`` (``== K`` without overlap).
    """
    if isinstance(n_segments, (bool, np.bool_)) or not isinstance(n_segments, (int, np.integer)) \
            or n_segments < 1:
        raise ParameterError(f"n_segments={plain(n_segments)} must be a positive integer")
    if isinstance(nperseg, (bool, np.bool_)) or not isinstance(nperseg, (int, np.integer)) or nperseg < 1:
        raise ParameterError(f"nperseg={plain(nperseg)} must be a positive integer")
    w, nperseg_, noverlap_, _ = _resolve_segments(int(nperseg), taper, int(nperseg), noverlap, None,
                                                  stacklevel=2)
    return _effective(int(n_segments), w, nperseg_ - noverlap_)


def default_nperseg(n_samples: int) -> int:
    """Default Welch segment length, samples: ``2 * (n_samples // 8)`` (even, about ``n / 4``).

    With the default 50 % overlap (``noverlap = nperseg // 2``) this gives
    exactly :data:`DEFAULT_SEGMENTS` (7) segments in any record of
    ``n_samples >= 64`` (e.g. 324 samples for a 1.3 s window at 1 kHz), and
    7 to 10 segments for shorter ones (16 <= n < 64).
    """
    n = int(n_samples)
    if n < 16:
        raise ParameterError(
            f"the record or window has {n} samples; coherence needs at least 16 (several segments)"
        )
    return 2 * (n // 8)
