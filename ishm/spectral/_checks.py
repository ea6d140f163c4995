"""Argument checks and small helpers shared by the spectral estimators.

Every check raises :class:`ishm.errors.ParameterError` with a one-line
message naming the parameter, its value and what is valid.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ishm.errors import ParameterError
from ishm.messages import plain

_VALID_DETREND = "'constant', 'linear', None or False"
_WINDOW_HELP = (
    "a name or tuple accepted by scipy.signal.get_window "
    "(e.g. 'hann', 'boxcar', 'flattop', 'hamming', 'blackman', ('tukey', 0.25)) "
    "or a 1-D finite array of length {n}"
)



def _check_fs(fs_hz: Any) -> float:
    """Return ``fs_hz`` as a float after checking it is finite and > 0."""
    try:
        fs = float(fs_hz)
    except (TypeError, ValueError):
        raise ParameterError(f"fs_hz={plain(fs_hz)} must be a finite real number > 0") from None
    if not math.isfinite(fs) or fs <= 0.0:
        raise ParameterError(f"fs_hz={plain(fs_hz)} must be a finite real number > 0")
    return fs


def _as_signal(x: Any, name: str, axis: int) -> np.ndarray:
    """Return ``x`` as a float64 array with the time axis moved last.

    Raises ParameterError for non-numeric, complex, 0-d, empty or non-finite input.
    """
    arr = np.asarray(x)
    if arr.dtype == object or not (
        np.issubdtype(arr.dtype, np.number) or arr.dtype == np.bool_
    ):
        raise ParameterError(f"{name} has dtype {arr.dtype!s}; must be a real numeric array")
    if np.iscomplexobj(arr):
        raise ParameterError(f"{name} has complex dtype {arr.dtype!s}; must be real-valued")
    if arr.ndim == 0:
        raise ParameterError(f"{name} is a scalar (shape ()); must have at least one axis")
    arr = np.moveaxis(arr.astype(np.float64, copy=False), axis, -1)
    if arr.shape[-1] == 0 or arr.size == 0:
        raise ParameterError(f"{name} with shape {np.shape(x)} is empty along axis={axis}; need >= 1 sample")
    if not np.all(np.isfinite(arr)):
        n_bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise ParameterError(f"{name} contains {n_bad} NaN/inf value(s); all samples must be finite")
    return arr


def _check_positive_int(value: Any, name: str) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ParameterError(f"{name}={plain(value)} must be a positive integer")
    if value < 1:
        raise ParameterError(f"{name}={plain(value)} must be a positive integer")
    return int(value)


def _resolve_nfft(nfft: Any, n_min: int, what: str) -> int:
    """DFT length in samples: ``nfft`` checked to be an integer >= ``n_min`` (named ``what``), default ``n_min``."""
    if nfft is None:
        return n_min
    nfft_ = _check_positive_int(nfft, "nfft")
    if nfft_ < n_min:
        raise ParameterError(f"nfft={plain(nfft)} must be >= {what}={n_min}")
    return nfft_


def _check_detrend(detrend: Any) -> str | None:
    if detrend is None or detrend is False:
        return None
    if isinstance(detrend, str) and detrend in ("constant", "linear"):
        return detrend
    raise ParameterError(f"detrend={detrend!r} must be one of {_VALID_DETREND}")


def _apply_detrend(x: np.ndarray, detrend: str | None) -> np.ndarray:
    """Detrend along the last axis (``x`` already validated)."""
    if detrend is None:
        return x
    if detrend == "constant":
        return x - x.mean(axis=-1, keepdims=True)
    import scipy.signal  # imported when used: scipy.signal costs most of a second to import

    return scipy.signal.detrend(x, axis=-1, type=detrend)


def _get_window(window: Any, n: int) -> np.ndarray:
    """Return a DFT-even window of length ``n`` as float64."""
    if isinstance(window, str) and window == "hann":    # the common case, without importing scipy.signal
        return np.ones(1) if n == 1 else 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(n) / n)
    if isinstance(window, (str, tuple)):
        import scipy.signal

        try:
            w = scipy.signal.get_window(window, n, fftbins=True)
        except (ValueError, TypeError):
            raise ParameterError(
                f"window={window!r} is not valid; must be " + _WINDOW_HELP.format(n=n)
            ) from None
        return np.asarray(w, dtype=np.float64)
    w = np.asarray(window)
    if (
        w.dtype == object
        or not np.issubdtype(w.dtype, np.number)
        or np.iscomplexobj(w)
        or w.ndim != 1
        or w.shape[0] != n
        or not np.all(np.isfinite(w))
    ):
        raise ParameterError(
            f"window array with shape {w.shape} is not valid; must be " + _WINDOW_HELP.format(n=n)
        )
    w = w.astype(np.float64)
    if w.sum() == 0.0:
        raise ParameterError("window array sums to 0; must have a non-zero coherent gain")
    return w


def _one_sided_factor(nfft: int) -> np.ndarray:
    """Per-bin weight that folds negative frequencies onto the one-sided grid.

    Bins other than DC and (for even ``nfft``) Nyquist have a mirror image
    at negative frequency, so both their power (for PSDs) and their
    amplitude (for amplitude spectra) are doubled.
    """
    factor = np.full(nfft // 2 + 1, 2.0)
    factor[0] = 1.0
    if nfft % 2 == 0:
        factor[-1] = 1.0
    return factor


def _freeze(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a

