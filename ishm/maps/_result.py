"""The speed–frequency map: spectra of one channel over a sweep of train speeds, on one frequency grid."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ishm.errors import ParameterError
from ishm.maps._families import ExcitationFamily
from ishm.maps._npz import FORMAT_VERSION, _read_npz, _write_npz
from ishm.messages import plain
from ishm.speeds import _orders

#: Valid ``normalisation`` values.
NORMALISATIONS = ("none", "global", "per-speed")
#: Valid ``spectrum`` kinds.
SPECTRA = ("amplitude", "psd")

KMH_PER_M_S = 3.6
_AVERAGING = "mean of the {kind} spectra of crossings at the same speed (before normalisation)"


def _frozen(a: Any, dtype=float) -> np.ndarray:
    arr = np.array(a, dtype=dtype, copy=True)
    arr.setflags(write=False)
    return arr


def _optional_positive(value: Any, name: str, unit: str) -> float | None:
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}={plain(value)} must be None or a finite number > 0 ({unit})") from None
    if isinstance(value, (bool, np.bool_)) or not math.isfinite(v) or v <= 0.0:
        raise ParameterError(f"{name}={plain(value)} must be None or a finite number > 0 ({unit})")
    return v


def _optional_band(value: Any, name: str) -> tuple[float, float] | None:
    if value is None:
        return None
    msg = f"{name}={plain(value)} must be None or a pair (low, high) of frequencies in Hz with 0 <= low <= high"
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ParameterError(msg) from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo <= hi):
        raise ParameterError(msg)
    return (lo, hi)


def _check_normalisation(kind: Any) -> str:
    if not isinstance(kind, str) or kind not in NORMALISATIONS:
        raise ParameterError(f"normalisation={kind!r} must be one of {', '.join(repr(k) for k in NORMALISATIONS)}")
    return kind


def _row_scale(raw: np.ndarray, kind: str) -> np.ndarray:
    """Divisor of each row for normalisation ``kind`` (1 where a row or the map is all zero)."""
    n = raw.shape[0]
    if kind == "none" or raw.size == 0:
        return np.ones(n)
    if kind == "global":
        m = float(np.max(raw))
        return np.full(n, m if m > 0.0 else 1.0)
    m = np.max(raw, axis=1)
    return np.where(m > 0.0, m, 1.0)



def _window_json(window_function: Any) -> Any:
    return list(window_function) if isinstance(window_function, tuple) else window_function


@dataclass(frozen=True, eq=False)
class SpeedFrequencyMap:
    """Spectra of one channel over a sweep of train speeds, on a common frequency grid.

    Attributes
    ----------
    speeds_kmh : ndarray, shape (n_speeds,)
        Train speeds, km/h, strictly increasing (crossings at equal speeds
        have been averaged, see ``n_averaged``).
    frequencies_hz : ndarray, shape (n_freq,)
        Common frequency grid, Hz, strictly increasing and uniform.
    amplitude : ndarray, shape (n_speeds, n_freq)
        Spectrum values after normalisation: in ``units`` when
        ``normalisation == "none"``, else dimensionless (divided by ``scale``).
    channel : str
        Analysed channel.
    window : str
        Label of the analysed window: ``"on-bridge b2"``, ``"approach b2"``,
        ``"whole record"`` or ``"free-decay"``.
    normalisation : {"none", "global", "per-speed"}
        ``"global"``: divided by the largest value of the whole map (max 1);
        ``"per-speed"``: each row divided by its own maximum (max 1 per row).
    spectrum : {"amplitude", "psd"}
        Single-sided amplitude spectrum (units of the channel) or
        one-sided Welch PSD (units² / Hz).
    window_function : str or tuple
        Taper passed to the spectral engine (``"hann"``, ``("tukey", 0.25)``, …).
    resolution_hz : float
        Requested largest bin spacing, Hz.
    grid : {"zero-padded", "interpolated"}
        How the common grid was obtained (see the module docstring).
    nfft : int or None
        Common DFT length (``None`` when interpolated: lengths differ).
    units : str
        Units of the un-normalised spectrum (``"m/s2"``, ``"(m/s2)^2/Hz"``).
    scale : ndarray, shape (n_speeds,)
        Divisor applied to each row, in ``units``: ``amplitude * scale[:, None]``
        gives back the un-normalised spectra.  All ones for ``"none"``.
    n_averaged : ndarray of int, shape (n_speeds,)
        Number of crossings averaged into each row.
    averaging : str
        How crossings at the same speed were combined.
    detrend : str or None
        Trend removed from each window before the transform.
    nperseg : int or None
        Welch segment length for ``spectrum="psd"`` (``None``: the whole
        window as one segment, i.e. a modified periodogram); ``None`` for
        amplitude spectra.
    bogie : int or None
        Bogie whose passage defines the window (on-bridge / approach).
    spacing_m : float or None
        Bogie (car) spacing s, m, for the excitation lines ``i · v / s``.
    span_m : float or None
        Bridge span L, m, for the cancellation speeds.
    bridge_frequency_hz : float or None
        Bridge natural frequency n_1, Hz.
    bogie_frequency_range_hz, carbody_frequency_range_hz : (float, float) or None
        Bands of the bogie (n_b) and car-body (n_c) natural frequencies, Hz.
    excitation_families : tuple of ExcitationFamily
        The distances of the train's axle pattern whose lines ``i · v / d``
        the overlays draw (:func:`excitation_families`); empty when unknown.

    Examples
    --------
    >>> import ishm
    >>> m = ishm.speed_frequency_map(ishm.read("runs/"), "b2_front")     # doctest: +SKIP
    >>> m.to_npz("map.npz")                                             # doctest: +SKIP
    >>> ishm.SpeedFrequencyMap.from_npz("map.npz").shape == m.shape      # doctest: +SKIP
    True
    """

    speeds_kmh: np.ndarray
    frequencies_hz: np.ndarray
    amplitude: np.ndarray
    channel: str
    window: str
    normalisation: str = "none"
    spectrum: str = "amplitude"
    window_function: Any = "hann"
    resolution_hz: float = 0.05
    grid: str = "zero-padded"
    nfft: int | None = None
    units: str = ""
    scale: np.ndarray | None = None
    n_averaged: np.ndarray | None = None
    averaging: str = _AVERAGING.format(kind="amplitude")
    detrend: str | None = "constant"
    nperseg: int | None = None
    bogie: int | None = None
    spacing_m: float | None = None
    span_m: float | None = None
    bridge_frequency_hz: float | None = None
    bogie_frequency_range_hz: tuple | None = None
    carbody_frequency_range_hz: tuple | None = None
    excitation_families: tuple = ()

    def __post_init__(self):
        v = _frozen(self.speeds_kmh)
        f = _frozen(self.frequencies_hz)
        a = _frozen(self.amplitude)
        if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)) or np.any(v <= 0):
            raise ParameterError("speeds_kmh must be a non-empty 1-D array of finite speeds > 0 km/h")
        if v.size > 1 and np.any(np.diff(v) <= 0):
            raise ParameterError("speeds_kmh must be strictly increasing (average repeated speeds first)")
        if f.ndim != 1 or f.size < 2 or not np.all(np.isfinite(f)) or np.any(np.diff(f) <= 0):
            raise ParameterError("frequencies_hz must be a 1-D, strictly increasing array of >= 2 finite values in Hz")
        if a.shape != (v.size, f.size):
            raise ParameterError(
                f"amplitude has shape {a.shape}; must be (n_speeds, n_freq) = ({v.size}, {f.size})"
            )
        if not np.all(np.isfinite(a)):
            raise ParameterError("amplitude must be finite (no NaN/inf)")
        _check_normalisation(self.normalisation)
        if self.spectrum not in SPECTRA:
            raise ParameterError(f"spectrum={self.spectrum!r} must be one of {', '.join(repr(s) for s in SPECTRA)}")
        scale = np.ones(v.size) if self.scale is None else self.scale
        scale = _frozen(scale)
        if scale.shape != v.shape or not np.all(np.isfinite(scale)) or np.any(scale <= 0):
            raise ParameterError(f"scale must hold one finite divisor > 0 per speed ({v.size})")
        n_avg = np.ones(v.size, dtype=int) if self.n_averaged is None else self.n_averaged
        n_avg = _frozen(n_avg, dtype=int)
        if n_avg.shape != v.shape or np.any(n_avg < 1):
            raise ParameterError(f"n_averaged must hold one count >= 1 per speed ({v.size})")
        object.__setattr__(self, "speeds_kmh", v)
        object.__setattr__(self, "frequencies_hz", f)
        object.__setattr__(self, "amplitude", a)
        object.__setattr__(self, "scale", scale)
        object.__setattr__(self, "n_averaged", n_avg)
        if isinstance(self.window_function, list):
            object.__setattr__(self, "window_function", tuple(self.window_function))
        object.__setattr__(self, "spacing_m", _optional_positive(self.spacing_m, "spacing_m", "m"))
        object.__setattr__(self, "span_m", _optional_positive(self.span_m, "span_m", "m"))
        object.__setattr__(self, "bridge_frequency_hz",
                           _optional_positive(self.bridge_frequency_hz, "bridge_frequency_hz", "Hz"))
        object.__setattr__(self, "bogie_frequency_range_hz",
                           _optional_band(self.bogie_frequency_range_hz, "bogie_frequency_range_hz"))
        object.__setattr__(self, "carbody_frequency_range_hz",
                           _optional_band(self.carbody_frequency_range_hz, "carbody_frequency_range_hz"))
        families = tuple(f if isinstance(f, ExcitationFamily) else ExcitationFamily(**f)
                         for f in (self.excitation_families or ()))
        object.__setattr__(self, "excitation_families", families)

    # ------------------------------------------------------------- derived
    @property
    def shape(self) -> tuple[int, int]:
        """``(n_speeds, n_freq)``."""
        return self.amplitude.shape

    @property
    def frequency_step_hz(self) -> float:
        """Spacing of the common frequency grid, Hz."""
        return float(self.frequencies_hz[1] - self.frequencies_hz[0])

    @property
    def speeds_m_s(self) -> np.ndarray:
        """Train speeds, m/s."""
        return self.speeds_kmh / KMH_PER_M_S

    @property
    def raw(self) -> np.ndarray:
        """Un-normalised spectra in ``units``, shape (n_speeds, n_freq)."""
        return self.amplitude * self.scale[:, None]

    @property
    def value_label(self) -> str:
        """Text for a colour bar: quantity, units and normalisation."""
        what = "amplitude" if self.spectrum == "amplitude" else "PSD"
        if self.normalisation == "none":
            return f"{what} [{self.units or '-'}]"
        if self.normalisation == "global":
            return f"{what} / map maximum [-] (max {float(self.scale[0]):.3g} {self.units})"
        return f"{what} / maximum of its speed [-]"

    # ------------------------------------------------------------- methods
    def normalised(self, kind: str) -> "SpeedFrequencyMap":
        """The same map with normalisation ``kind`` applied to the un-normalised spectra.

        Parameters
        ----------
        kind : {"none", "global", "per-speed"}

        Returns
        -------
        SpeedFrequencyMap
            A new map; ``"global"`` has max 1 overall, ``"per-speed"`` max 1
            in every row (rows that are all zero stay zero).
        """
        kind = _check_normalisation(kind)
        raw = self.raw
        scale = _row_scale(raw, kind)
        return dataclasses.replace(self, amplitude=raw / scale[:, None], scale=scale, normalisation=kind)

    def excitation_lines(self, orders: int | Iterable[int] = 3) -> dict[int, np.ndarray]:
        """Train excitation frequencies ``n_train,i = i · v / s`` at every speed of the map.

        Parameters
        ----------
        orders : int or iterable of int, default 3
            ``n`` for orders 1..n, or explicit orders ``i >= 1``.

        Returns
        -------
        dict of int -> ndarray, shape (n_speeds,)
            Frequency in Hz of order ``i`` at each of ``speeds_kmh``
            (``v`` converted to m/s).

        Raises
        ------
        ishm.errors.ParameterError
            If the bogie spacing ``spacing_m`` is not known.
        """
        if self.spacing_m is None:
            raise ParameterError(
                "excitation lines need the bogie spacing s: the crossings' train geometry has none; give spacing_m= (m)"
            )
        v = self.speeds_m_s
        return {i: i * v / self.spacing_m for i in _orders(orders)}

    def parameters(self) -> dict[str, Any]:
        """Every non-array field as a JSON-ready dict (with ``format_version``)."""
        return {
            "format_version": FORMAT_VERSION,
            "channel": self.channel,
            "window": self.window,
            "bogie": self.bogie,
            "normalisation": self.normalisation,
            "spectrum": self.spectrum,
            "window_function": _window_json(self.window_function),
            "resolution_hz": self.resolution_hz,
            "grid": self.grid,
            "nfft": self.nfft,
            "units": self.units,
            "averaging": self.averaging,
            "detrend": self.detrend,
            "nperseg": self.nperseg,
            "spacing_m": self.spacing_m,
            "span_m": self.span_m,
            "bridge_frequency_hz": self.bridge_frequency_hz,
            "bogie_frequency_range_hz": None if self.bogie_frequency_range_hz is None
            else list(self.bogie_frequency_range_hz),
            "carbody_frequency_range_hz": None if self.carbody_frequency_range_hz is None
            else list(self.carbody_frequency_range_hz),
            "excitation_families": [f.to_dict() for f in self.excitation_families],
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary without the big arrays.

        Holds :meth:`parameters`, the (short) speed list with the number of
        crossings averaged per speed, and the frequency grid as start, step
        and count, Hz.
        """
        d = self.parameters()
        d.update(
            speeds_kmh=[float(s) for s in self.speeds_kmh],
            n_averaged=[int(n) for n in self.n_averaged],
            frequency_start_hz=float(self.frequencies_hz[0]),
            frequency_step_hz=self.frequency_step_hz,
            n_frequencies=int(self.frequencies_hz.size),
            shape=list(self.shape),
        )
        return d

    def to_npz(self, path) -> Path:
        """Write the map to a ``.npz`` file: the arrays plus a JSON string ``parameters``.

        Parameters
        ----------
        path : str or Path
            Target file (numpy appends ``.npz`` if missing).

        Returns
        -------
        Path
            The file written.
        """
        return _write_npz(self, path)

    @classmethod
    def from_npz(cls, path) -> "SpeedFrequencyMap":
        """Read a map written by :meth:`to_npz`.

        Raises
        ------
        ishm.errors.ParameterError
            If the file is missing, not such a map, or of another ``format_version``.
        """
        return _read_npz(cls, path)
