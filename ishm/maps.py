"""Speed–frequency maps: one spectrum per crossing speed, stacked into an image.

A speed–frequency map shows how the spectrum of one channel changes with the
train speed (Reiterer et al. 2023, Figs. 6–11).  Each crossing contributes
the spectrum of ``channel`` over one time window (a bogie on the bridge, the
same bogie on the approach track, the whole record, or the bridge's free
decay); the spectra are put on one common frequency grid, crossings at the
same speed are averaged, and the result is optionally normalised.  Straight
lines through the origin in such a map are train excitations
``n_train,i = i · v / s`` (speed ``v`` in m/s, bogie spacing ``s`` in m);
horizontal lines are natural frequencies (bridge ``n_1``, bogie ``n_b``, car
body ``n_c``); resonance speeds ``v_crit,i = s · n_1 / i`` are where the two
cross, and cancellation speeds ``2 L n_1 / (2 i + 1)`` are where the bridge
is hardly excited at all (:mod:`ishm.speeds`).

Common frequency grid
---------------------
Spectra come from the spectral engine only (:func:`ishm.spectral.amplitude_spectrum`
or :func:`ishm.spectral.psd_welch`).  When every crossing has the same
sampling rate (the usual case) *no interpolation is done*: every window is
zero-padded to one DFT length ``nfft`` -- the smallest power of two that is
at least the longest window (segment) and gives a bin spacing
``fs_hz / nfft <= resolution_hz`` -- so all spectra share the exact DFT grid
(``grid = "zero-padded"``).  When sampling rates differ, each spectrum is
zero-padded to a spacing of at most ``resolution_hz`` and linearly
interpolated onto a common grid of step ``resolution_hz`` up to the lowest
Nyquist frequency (``grid = "interpolated"``).  Zero padding interpolates
the spectrum; the true resolution stays ``~ 1 / window duration``.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.signal

from ishm.crossing import Crossing
from ishm.errors import ParameterError
from ishm.messages import plain
from ishm.spectral import amplitude_spectrum, psd_welch
from ishm.speeds import _orders, cancellation_speeds, resonance_speeds
from ishm.windows import approach_window, bogie_window, free_decay_window, window_samples

__all__ = [
    "ExcitationFamily",
    "FORMAT_VERSION",
    "NORMALISATIONS",
    "SPECTRA",
    "WINDOWS",
    "SpeedFrequencyMap",
    "excitation_families",
    "map_overlays",
    "metadata_bridge_frequency",
    "speed_frequency_map",
]

#: Version of the ``to_npz`` / ``from_npz`` layout.
FORMAT_VERSION = 1
#: Valid ``normalisation`` values.
NORMALISATIONS = ("none", "global", "per-speed")
#: Valid ``spectrum`` kinds.
SPECTRA = ("amplitude", "psd")
#: Valid ``window`` kinds of :func:`speed_frequency_map`.
WINDOWS = ("on-bridge", "approach", "whole", "free-decay")

KMH_PER_M_S = 3.6
#: Crossings whose speeds agree to this many decimals (km/h) are averaged.
SPEED_DECIMALS = 6
#: Fewest samples a window must hold to give a spectrum.
MIN_WINDOW_SAMPLES = 4
_AVERAGING = "mean of the {kind} spectra of crossings at the same speed (before normalisation)"
_NPZ_ARRAYS = ("speeds_kmh", "frequencies_hz", "amplitude", "scale", "n_averaged")


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------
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


def _pow2_at_least(n: int) -> int:
    """Smallest power of two >= n (the engine's rule for ``pad_to_resolution_hz``)."""
    return 1 << max(0, int(n - 1).bit_length())


def _window_json(window_function: Any) -> Any:
    return list(window_function) if isinstance(window_function, tuple) else window_function


# ---------------------------------------------------------------------------
# excitation families of a train's axle pattern
# ---------------------------------------------------------------------------
#: Distances of one kind (to this many m) that are counted as equal.
DISTANCE_DECIMALS = 2
#: A distance that makes up less than this share of its kind's occurrences forms no family of its own.
MIN_FAMILY_SHARE = 0.25


@dataclass(frozen=True)
class ExcitationFamily:
    """Frequencies ``i · v / d`` at which a distance ``d`` of the axle pattern excites (``i = 1, 2, ...``).

    Attributes
    ----------
    key : str
        ``"spacing"`` (the regular bogie spacing s), ``"centres"`` (a further
        distance between neighbouring bogie centres, e.g. within a coach and
        across the coupling of a conventional train), ``"wheelbase"`` (the
        axles of one bogie) or ``"gap"`` (a bogie's last axle to the next
        bogie's first).
    name : str
        What the distance is, for a legend.
    distance_m : float
        The distance d, m.
    count : int
        How often it occurs in the train (for the spacing: pairs of bogie
        centres s apart).
    """

    key: str
    name: str
    distance_m: float
    count: int

    @property
    def symbol(self) -> str:
        """Short name of the distance in labels: ``s`` for the spacing, else its value in m."""
        return "s" if self.key == "spacing" else f"{self.distance_m:g} m"

    def label(self, order: int) -> str:
        """``"v/s"``, ``"3·v/14.8 m"``: the line of this order."""
        return f"{'' if order == 1 else f'{order}·'}v/{self.symbol}"

    def to_dict(self) -> dict:
        return {"key": self.key, "name": self.name, "distance_m": float(self.distance_m), "count": int(self.count)}


def _frequent(values, share: float = MIN_FAMILY_SHARE) -> list:
    """``[(distance_m, count)]`` of the values (rounded to 1 cm) that make up at least ``share`` of them."""
    if not values:
        return []
    d, n = np.unique(np.round(np.asarray(values, float), DISTANCE_DECIMALS), return_counts=True)
    order = np.argsort(-n, kind="stable")
    return [(float(d[k]), int(n[k])) for k in order if n[k] >= share * len(values) and d[k] > 0]


def excitation_families(train) -> tuple:
    """The distances of a train's axle pattern, each a family of excitation lines ``i · v / d``.

    From the axle distances and the bogie each axle belongs to
    (:class:`ishm.crossing.TrainGeometry`): the regular bogie spacing s
    (``bogie_spacing_m``, else the most frequent distance between
    neighbouring bogie centres), the other distances between neighbouring
    bogie centres, the wheelbase (first to last axle of a bogie) and the gap
    from a bogie's last axle to the next bogie's first.  A distance is a
    family when it makes up at least :data:`MIN_FAMILY_SHARE` (25 %) of the
    distances of its kind, so that the irregular end bogies of a train (the
    16.7 m from b1 to b2 of the articulated train, 2 of its 11 spacings) do
    not add lines of their own; a distance already listed under an earlier
    kind is not repeated.

    Parameters
    ----------
    train : ishm.crossing.TrainGeometry

    Returns
    -------
    tuple of ExcitationFamily
        Spacing first, then centres, wheelbase, gap; empty for a train without
        bogies (e.g. single axles).
    """
    labels = list(train.axle_bogies)
    x = np.asarray(train.axle_distances_m, float)
    groups = []                                   # axle distances of each bogie, in arrival order
    for k, b in enumerate(labels):
        if b is None:
            continue
        if groups and groups[-1][0] == b:
            groups[-1][1].append(float(x[k]))
        else:
            groups.append((b, [float(x[k])]))
    centres = [0.5 * (g[1][0] + g[1][-1]) for g in groups]
    centre_gaps = list(np.diff(centres)) if len(centres) > 1 else []
    wheelbases = [g[1][-1] - g[1][0] for g in groups if len(g[1]) > 1]
    axle_gaps = [b[1][0] - a[1][-1] for a, b in zip(groups, groups[1:])]
    s = train.bogie_spacing_m
    c = np.asarray(centres)
    apart = int(np.count_nonzero(np.abs(c[None, :] - c[:, None] - s) < 0.005)) if s else 0   # pairs s apart
    kinds = [("spacing", "regular bogie spacing s", [(float(s), apart)] if s else _frequent(centre_gaps)[:1]),
             ("centres", "bogie centres", _frequent(centre_gaps)),
             ("wheelbase", "wheelbase", _frequent(wheelbases)),
             ("gap", "last axle of a bogie to the first of the next", _frequent(axle_gaps))]
    out = []
    for key, name, found in kinds:
        for d, n in found:
            if all(abs(d - f.distance_m) >= 0.005 for f in out):
                out.append(ExcitationFamily(key, name, round(d, DISTANCE_DECIMALS), int(n)))
    return tuple(out)


# ---------------------------------------------------------------------------
# result
# ---------------------------------------------------------------------------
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
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        arrays = {name: np.asarray(getattr(self, name)) for name in _NPZ_ARRAYS}
        try:
            np.savez(path, parameters=np.array(json.dumps(self.parameters())), **arrays)
        except OSError as exc:
            raise ParameterError(f"cannot write speed-frequency map {path}: {exc.strerror or exc}") from None
        return path

    @classmethod
    def from_npz(cls, path) -> "SpeedFrequencyMap":
        """Read a map written by :meth:`to_npz`.

        Raises
        ------
        ishm.errors.ParameterError
            If the file is missing, not such a map, or of another ``format_version``.
        """
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                missing = [k for k in ("parameters",) + _NPZ_ARRAYS if k not in z.files]
                if missing:
                    raise ParameterError(f"{path}: not a speed-frequency map (missing {', '.join(missing)})")
                params = json.loads(str(z["parameters"]))
                arrays = {k: np.array(z[k]) for k in _NPZ_ARRAYS}
        except (OSError, ValueError) as exc:
            if isinstance(exc, ParameterError):
                raise
            raise ParameterError(f"cannot read speed-frequency map {path}: {exc}") from None
        version = params.pop("format_version", None)
        if version != FORMAT_VERSION:
            raise ParameterError(
                f"{path}: speed-frequency map format_version={plain(version)}; this ishm reads version {FORMAT_VERSION}"
            )
        try:
            return cls(**arrays, **params)
        except TypeError as exc:
            raise ParameterError(f"{path}: not a speed-frequency map of format_version {FORMAT_VERSION} ({exc})") from None


# ---------------------------------------------------------------------------
# construction
# ---------------------------------------------------------------------------
def _describe(crossing: Crossing, k: int) -> str:
    parts = [f"crossing {k}"]
    extra = crossing.extra or {}
    src = extra.get("source_file") or extra.get("file")
    inner = []
    if crossing.speed_kmh is not None:
        inner.append(f"{crossing.speed_kmh:g} km/h")
    if src:
        inner.append(f"file {src}")
    if inner:
        parts.append(f"({', '.join(inner)})")
    return " ".join(parts)


def _common(values: list, tol: float = 1e-9):
    """The shared value of ``values`` (None if any is None or they differ)."""
    if not values or any(v is None for v in values):
        return None
    v0 = float(values[0])
    return v0 if all(abs(float(v) - v0) <= tol * max(1.0, abs(v0)) for v in values) else None


def _common_families(crossings) -> tuple:
    """The excitation families of the crossings' train, when they all have the same ones; else ()."""
    found = {None if c.train is None else excitation_families(c.train) for c in crossings}
    return found.pop() if len(found) == 1 and None not in found else ()


def _bridge_frequency(crossing: Crossing) -> float | None:
    f = (crossing.extra or {}).get("bridge_frequencies_hz")
    try:
        return float(f[0])
    except (TypeError, ValueError, IndexError, KeyError):
        return None


def metadata_bridge_frequency(crossings) -> float | None:
    """The bridge frequency n1 (Hz) the crossings' metadata state, when they all state the same; else None.

    Simulated crossings carry the simulated bridge's frequencies in
    ``extra["bridge_frequencies_hz"]``; recorded ones usually do not.
    """
    return _common([_bridge_frequency(c) for c in crossings])


def _window_segment(crossing: Crossing, channel: str, window: str, bogie: int | None, name: str):
    """Samples of the analysed window and the bogie used."""
    ch = crossing.channel(channel)
    if window == "whole":
        return crossing.samples(channel), None
    if window == "free-decay":
        if ch.body in ("bogie", "carbody", "wheelset"):
            raise ParameterError(
                f"{name}: window='free-decay' is the bridge after the train has left; channel {channel!r} "
                f"is on a {ch.body}; use a bridge channel or another window"
            )
        return window_samples(crossing, free_decay_window(crossing), channel), None
    b = bogie
    if b is None:
        if ch.body != "bogie" or ch.index is None:
            raise ParameterError(
                f"window={window!r} needs bogie= for channel {channel!r} (body {ch.body!r}): "
                "give the label of the bogie whose passage to analyse"
            )
        b = int(ch.index)
    make = bogie_window if window == "on-bridge" else approach_window
    return window_samples(crossing, make(crossing, b), channel), b


def speed_frequency_map(
    crossings,
    channel: str,
    *,
    window: str = "on-bridge",
    bogie: int | None = None,
    fmax_hz: float | None = None,
    resolution_hz: float = 0.05,
    spectrum: str = "amplitude",
    window_function: Any = "hann",
    normalisation: str = "global",
    detrend: str | None = "constant",
    nperseg: int | None = None,
    spacing_m: float | None = None,
    span_m: float | None = None,
    bridge_frequency_hz: float | None = None,
    bogie_frequency_range_hz: tuple | None = None,
    carbody_frequency_range_hz: tuple | None = None,
) -> SpeedFrequencyMap:
    """Speed–frequency map of ``channel`` over a sweep of crossings.

    Each crossing contributes one spectrum of ``channel`` over the chosen
    window; the spectra share one frequency grid (see the module docstring),
    crossings at the same speed (to 1e-6 km/h) are averaged (mean of the
    spectra) and the rows are sorted by speed.  Normalisation acts on the
    band ``0 .. fmax_hz`` that is kept.

    Parameters
    ----------
    crossings : sequence of Crossing
        One or more crossings, each with ``speed_kmh`` and ``channel``.
    channel : str
        Channel to analyse.
    window : {"on-bridge", "approach", "whole", "free-decay"}, default "on-bridge"
        ``"on-bridge"``: bogie ``bogie`` on the bridge (from its first axle
        reaching the bridge to the next bogie's first axle leaving it,
        :func:`ishm.windows.bogie_window`); ``"approach"``: the same length
        just before it reaches the bridge; ``"whole"``: the whole record;
        ``"free-decay"``: from the last axle leaving the bridge to the end of
        the record (bridge channels).
    bogie : int, optional
        Bogie label for on-bridge/approach windows; default the bogie the
        channel sits on (``crossing.channel(channel).index`` when its body is
        ``"bogie"``).
    fmax_hz : float, optional
        Highest frequency kept, Hz; default the Nyquist frequency.
    resolution_hz : float, default 0.05
        Largest bin spacing of the common grid, Hz (zero padding).
    spectrum : {"amplitude", "psd"}, default "amplitude"
        :func:`ishm.spectral.amplitude_spectrum` (units of the channel) or
        :func:`ishm.spectral.psd_welch` (units² / Hz).
    window_function : str or tuple, default "hann"
        Taper (anything :func:`scipy.signal.get_window` accepts by name).
    normalisation : {"none", "global", "per-speed"}, default "global"
        See :class:`SpeedFrequencyMap`.
    detrend : {"constant", "linear", None}, default "constant"
        Trend removed from each window (or Welch segment).
    nperseg : int, optional
        Welch segment length, samples (``spectrum="psd"`` only), shortened to
        the window's length where that is shorter; default the whole window
        as a single segment.
    spacing_m : float, optional
        Bogie spacing s, m; default the crossings' ``train.bogie_spacing_m``
        when they all agree.
    span_m : float, optional
        Span L, m; default the crossings' ``span_m`` when they all agree.
    bridge_frequency_hz : float, optional
        Bridge frequency n_1, Hz; default the first of
        ``extra["bridge_frequencies_hz"]`` (simulated crossings) when all agree.
    bogie_frequency_range_hz, carbody_frequency_range_hz : (float, float), optional
        Bands of bogie and car-body natural frequencies, Hz, for the overlays.

    Returns
    -------
    SpeedFrequencyMap

    Raises
    ------
    ishm.errors.ParameterError
        For an empty input, an unknown option, a crossing without a speed or
        without ``channel`` (the message names the crossing's index, speed and
        file), a window outside the record, or a band without bins.
    """
    if isinstance(crossings, Crossing):
        crossings = [crossings]
    if isinstance(crossings, (str, bytes)) or not isinstance(crossings, Iterable):
        raise ParameterError(f"crossings must be a sequence of Crossing objects, got {type(crossings).__name__}")
    crossings = list(crossings)
    if not crossings:
        raise ParameterError("crossings is empty: give at least one Crossing to build a speed-frequency map")
    for k, c in enumerate(crossings):
        if not isinstance(c, Crossing):
            raise ParameterError(f"crossings[{k}] is a {type(c).__name__}, not a Crossing")
    if not isinstance(channel, str):
        raise ParameterError(f"channel={channel!r} must be a channel name (str)")
    if window not in WINDOWS:
        raise ParameterError(f"window={window!r} must be one of {', '.join(repr(w) for w in WINDOWS)}")
    if spectrum not in SPECTRA:
        raise ParameterError(f"spectrum={spectrum!r} must be one of {', '.join(repr(s) for s in SPECTRA)}")
    _check_normalisation(normalisation)
    if not isinstance(window_function, (str, tuple)):
        raise ParameterError(
            f"window_function={window_function!r} must be a window name or tuple for scipy.signal.get_window "
            "(windows differ in length from crossing to crossing, so arrays are not accepted)"
        )
    try:
        scipy.signal.get_window(window_function, 16, fftbins=True)
    except (ValueError, TypeError):
        raise ParameterError(
            f"window_function={window_function!r} is not a window scipy.signal.get_window knows; "
            "use e.g. 'hann', 'boxcar', 'flattop', 'hamming' or ('tukey', 0.25)"
        ) from None
    res = _optional_positive(resolution_hz, "resolution_hz", "Hz")
    if res is None:
        raise ParameterError("resolution_hz=None must be a finite number > 0 (Hz)")
    fmax = _optional_positive(fmax_hz, "fmax_hz", "Hz")
    if bogie is not None and window not in ("on-bridge", "approach"):
        raise ParameterError(f"bogie={bogie!r} applies only to window='on-bridge' or 'approach', not {window!r}")
    if nperseg is not None:
        if spectrum != "psd":
            raise ParameterError("nperseg is a Welch option: give it only with spectrum='psd'")
        if isinstance(nperseg, (bool, np.bool_)) or not isinstance(nperseg, (int, np.integer)) or nperseg < 2:
            raise ParameterError(f"nperseg={plain(nperseg)} must be an integer >= 2 (samples)")

    # ---- the windows
    segments, bogies = [], set()
    for k, c in enumerate(crossings):
        name = _describe(c, k)
        if c.speed_kmh is None:
            raise ParameterError(f"{name} has no speed_kmh; every crossing of a speed-frequency map needs its speed")
        if channel not in c.channel_names:
            raise ParameterError(
                f"{name} has no channel {channel!r}; it has {', '.join(c.channel_names)}"
            )
        try:
            x, b = _window_segment(c, channel, window, bogie, name)
        except ParameterError as exc:
            msg = str(exc)
            raise ParameterError(msg if msg.startswith(name) else f"{name}: {msg}") from None
        if x.size < MIN_WINDOW_SAMPLES:
            raise ParameterError(
                f"{name}: the {window} window holds {x.size} sample(s); at least {MIN_WINDOW_SAMPLES} are needed"
            )
        segments.append(x)
        bogies.add(b)
    if len(bogies) > 1:
        raise ParameterError(
            f"channel {channel!r} sits on different bogies {sorted(bogies)} in different crossings; give bogie="
        )
    used_bogie = bogies.pop()
    label = {"on-bridge": f"on-bridge b{used_bogie}", "approach": f"approach b{used_bogie}",
             "whole": "whole record", "free-decay": "free-decay"}[window]

    # ---- spectra on one grid
    fs = np.array([c.fs_hz for c in crossings])
    lengths = [x.size if nperseg is None else min(int(nperseg), x.size) for x in segments]

    def one(x, fs_k, nfft):
        if spectrum == "amplitude":
            return amplitude_spectrum(x, fs_k, window=window_function, nfft=nfft, detrend=detrend)
        return psd_welch(x, fs_k, nperseg=x.size if nperseg is None else min(int(nperseg), x.size),
                         window=window_function, nfft=nfft, detrend=detrend)

    def kept(f_all):
        keep = np.ones(f_all.size, dtype=bool) if fmax is None else f_all <= fmax + 1e-12
        if np.count_nonzero(keep) < 2:
            raise ParameterError(f"fmax_hz={plain(fmax_hz)} keeps fewer than 2 frequency bins (step {f_all[1]:.4g} Hz)")
        return keep

    spectra = []
    if np.all(fs == fs[0]):
        grid = "zero-padded"
        nfft = _pow2_at_least(max(max(lengths), math.ceil(fs[0] / res)))
        keep = None
        for x in segments:
            f_all, s = one(x, fs[0], nfft)     # the same grid for all: same fs, same nfft
            if keep is None:
                keep = kept(f_all)
                f_hz = f_all[keep]
            spectra.append(s[keep])     # crop at once: long records give long spectra
    else:
        grid = "interpolated"
        nfft = None
        nyq = float(np.min(fs)) / 2.0
        f_all = np.arange(0.0, nyq + 0.5 * res, res)
        f_all = f_all[f_all <= nyq + 1e-12]
        f_hz = f_all[kept(f_all)]
        for x, n, fs_k in zip(segments, lengths, fs):
            f_k, s = one(x, fs_k, _pow2_at_least(max(n, math.ceil(fs_k / res))))
            spectra.append(np.interp(f_hz, f_k, s))
    spectra = np.array(spectra)

    # ---- average equal speeds, sort
    keys = np.round(np.array([c.speed_kmh for c in crossings]), SPEED_DECIMALS)
    speeds, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    raw = np.zeros((speeds.size, f_hz.size))
    np.add.at(raw, inverse, spectra)
    raw /= counts[:, None]
    scale = _row_scale(raw, normalisation)

    # ---- overlay metadata
    if spacing_m is None:
        spacing_m = _common([None if c.train is None else c.train.bogie_spacing_m for c in crossings])
    if span_m is None:
        span_m = _common([c.span_m for c in crossings])
    if bridge_frequency_hz is None:
        bridge_frequency_hz = _common([_bridge_frequency(c) for c in crossings])
    families = _common_families(crossings)
    if spacing_m is not None and (not families or families[0].key != "spacing"
                                  or abs(families[0].distance_m - spacing_m) > 1e-9):
        families = (ExcitationFamily("spacing", "regular bogie spacing s", float(spacing_m), 0),) + tuple(
            f for f in families if f.key != "spacing" and abs(f.distance_m - spacing_m) >= 0.005)
    units = crossings[0].channel(channel).units
    if spectrum == "psd":
        units = f"({units})^2/Hz" if units else "1/Hz"

    return SpeedFrequencyMap(
        speeds_kmh=speeds,
        frequencies_hz=f_hz,
        amplitude=raw / scale[:, None],
        channel=channel,
        window=label,
        normalisation=normalisation,
        spectrum=spectrum,
        window_function=window_function,
        resolution_hz=res,
        grid=grid,
        nfft=nfft,
        units=units,
        scale=scale,
        n_averaged=counts,
        averaging=_AVERAGING.format(kind=spectrum),
        detrend=detrend,
        nperseg=None if nperseg is None else int(nperseg),
        bogie=used_bogie,
        spacing_m=spacing_m,
        span_m=span_m,
        bridge_frequency_hz=bridge_frequency_hz,
        bogie_frequency_range_hz=bogie_frequency_range_hz,
        carbody_frequency_range_hz=carbody_frequency_range_hz,
        excitation_families=families,
    )


# ---------------------------------------------------------------------------
# overlays
# ---------------------------------------------------------------------------
def map_overlays(
    fmap: SpeedFrequencyMap,
    *,
    orders: int | Iterable[int] = 3,
    speed_orders: int | Iterable[int] = 5,
) -> dict[str, Any]:
    """Lines to draw over a speed–frequency map, where the needed values are known.

    Parameters
    ----------
    fmap : SpeedFrequencyMap
    orders : int or iterable of int, default 3
        Orders ``i`` of the excitation lines ``i · v / s``.
    speed_orders : int or iterable of int, default 5
        Orders ``i`` of the resonance (``s n_1 / i``) and cancellation
        (``2 L n_1 / (2 i + 1)``) speeds; only those inside the map's speed
        range are returned.

    Returns
    -------
    dict
        ``"excitation"``: list of ``{"order", "speeds_kmh", "frequencies_hz",
        "label"}`` (frequencies in Hz at the map's speeds; needs ``spacing_m``);
        ``"families"``: one per :attr:`SpeedFrequencyMap.excitation_families`,
        ``{"key", "name", "distance_m", "count", "symbol", "lines"}`` with
        ``lines`` as ``"excitation"`` but ``i · v / d`` for its distance d;
        ``"bridge_frequency"``: list of ``{"frequency_hz", "label"}`` (needs
        ``bridge_frequency_hz``); ``"bogie_band"`` / ``"carbody_band"``: lists
        of ``{"low_hz", "high_hz", "label"}``; ``"resonance_speeds"`` (needs
        ``spacing_m`` and n_1) and ``"cancellation_speeds"`` (needs ``span_m``
        and n_1): lists of ``{"order", "speed_kmh", "label"}``.  Every key is
        present; a list is empty when its inputs are unknown.
    """
    ords = _orders(orders, "orders")
    sords = _orders(speed_orders, "speed_orders")
    vmin, vmax = float(fmap.speeds_kmh[0]), float(fmap.speeds_kmh[-1])
    out: dict[str, Any] = {"excitation": [], "families": [], "bridge_frequency": [], "bogie_band": [],
                           "carbody_band": [], "resonance_speeds": [], "cancellation_speeds": []}
    if fmap.spacing_m is not None:
        for i, f in fmap.excitation_lines(ords).items():
            out["excitation"].append({"order": i, "speeds_kmh": fmap.speeds_kmh, "frequencies_hz": f,
                                      "label": f"{i}·v/s" if i > 1 else "v/s"})
    for fam in fmap.excitation_families:
        out["families"].append({**fam.to_dict(), "symbol": fam.symbol, "lines": [
            {"order": i, "speeds_kmh": fmap.speeds_kmh, "frequencies_hz": i * fmap.speeds_m_s / fam.distance_m,
             "label": fam.label(i)} for i in ords]})
    n1 = fmap.bridge_frequency_hz
    if n1 is not None:
        out["bridge_frequency"].append({"frequency_hz": n1, "label": f"n1 = {n1:.2f} Hz"})
    if fmap.bogie_frequency_range_hz is not None:
        lo, hi = fmap.bogie_frequency_range_hz
        out["bogie_band"].append({"low_hz": lo, "high_hz": hi, "label": f"n_b {lo:g}-{hi:g} Hz"})
    if fmap.carbody_frequency_range_hz is not None:
        lo, hi = fmap.carbody_frequency_range_hz
        out["carbody_band"].append({"low_hz": lo, "high_hz": hi, "label": f"n_c {lo:g}-{hi:g} Hz"})

    def inside(v):
        return vmin - 1e-9 <= v <= vmax + 1e-9

    if n1 is not None and fmap.spacing_m is not None:
        for c in resonance_speeds(n1, fmap.spacing_m, orders=sords):
            if inside(c.speed_kmh):
                out["resonance_speeds"].append({"order": c.order, "speed_kmh": c.speed_kmh,
                                                "label": f"v_crit,{c.order} = {c.speed_kmh:.0f} km/h"})
    if n1 is not None and fmap.span_m is not None:
        for c in cancellation_speeds(n1, fmap.span_m, orders=sords):
            if inside(c.speed_kmh):
                out["cancellation_speeds"].append({"order": c.order, "speed_kmh": c.speed_kmh,
                                                   "label": f"v_canc,{c.order} = {c.speed_kmh:.0f} km/h"})
    return out
