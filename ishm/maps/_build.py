"""Building a speed–frequency map from a sweep of crossings (see :mod:`ishm.maps`)."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
import scipy.signal

from ishm.crossing import Crossing
from ishm.errors import ParameterError
from ishm.maps._families import ExcitationFamily, excitation_families
from ishm.maps._result import (
    _AVERAGING,
    SPECTRA,
    SpeedFrequencyMap,
    _check_normalisation,
    _optional_positive,
    _row_scale,
)
from ishm.messages import plain
from ishm.numerics import pow2_at_least
from ishm.spectral import amplitude_spectrum, psd_welch
from ishm.windows import approach_window, bogie_window, free_decay_window, window_samples

#: Valid ``window`` kinds of :func:`speed_frequency_map`.
WINDOWS = ("on-bridge", "approach", "whole", "free-decay")
#: Crossings whose speeds agree to this many decimals (km/h) are averaged.
SPEED_DECIMALS = 6
#: Fewest samples a window must hold to give a spectrum.
MIN_WINDOW_SAMPLES = 4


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

    Examples
    --------
    >>> import ishm
    >>> m = ishm.speed_frequency_map(ishm.read("runs/"), "b2_front", fmax_hz=20.0)   # doctest: +SKIP
    >>> m.shape, m.resolution_hz                                                    # doctest: +SKIP
    ((6, 401), 0.05)
    """
    crossings = _checked_crossings(crossings)
    res, fmax = _checked_options(channel, window, spectrum, normalisation, window_function, resolution_hz,
                                 fmax_hz, bogie, nperseg)
    segments, used_bogie = _window_segments(crossings, channel, window, bogie)
    label = {"on-bridge": f"on-bridge b{used_bogie}", "approach": f"approach b{used_bogie}",
             "whole": "whole record", "free-decay": "free-decay"}[window]
    f_hz, spectra, grid, nfft = _spectra_on_grid(crossings, segments, spectrum, window_function, detrend,
                                                 nperseg, res, fmax, fmax_hz)
    speeds, counts, raw = _average_equal_speeds(crossings, spectra, f_hz.size)
    scale = _row_scale(raw, normalisation)
    spacing_m, span_m, bridge_frequency_hz, families = _overlay_metadata(crossings, spacing_m, span_m,
                                                                         bridge_frequency_hz)
    units = crossings[0].channel(channel).units
    if spectrum == "psd":
        units = f"({units})^2/Hz" if units else "1/Hz"
    return SpeedFrequencyMap(
        speeds_kmh=speeds, frequencies_hz=f_hz, amplitude=raw / scale[:, None], channel=channel, window=label,
        normalisation=normalisation, spectrum=spectrum, window_function=window_function, resolution_hz=res,
        grid=grid, nfft=nfft, units=units, scale=scale, n_averaged=counts, averaging=_AVERAGING.format(kind=spectrum),
        detrend=detrend, nperseg=None if nperseg is None else int(nperseg), bogie=used_bogie, spacing_m=spacing_m,
        span_m=span_m, bridge_frequency_hz=bridge_frequency_hz, bogie_frequency_range_hz=bogie_frequency_range_hz,
        carbody_frequency_range_hz=carbody_frequency_range_hz, excitation_families=families,
    )


def _checked_crossings(crossings) -> list:
    """``crossings`` as a non-empty list of Crossing (a single Crossing is accepted)."""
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
    return crossings


def _checked_options(channel, window, spectrum, normalisation, window_function, resolution_hz, fmax_hz, bogie,
                     nperseg) -> tuple[float, float | None]:
    """Check the options of :func:`speed_frequency_map`; return ``(resolution_hz, fmax_hz or None)``, Hz."""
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
    return res, fmax


def _window_segments(crossings, channel: str, window: str, bogie: int | None):
    """The samples of ``channel`` in each crossing's window and the one bogie they all use -> ``(segments, bogie)``."""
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
    return segments, used_bogie


def _spectra_on_grid(crossings, segments, spectrum, window_function, detrend, nperseg, res, fmax, fmax_hz):
    """Spectrum of each window on one frequency grid -> ``(f_hz, spectra, grid, nfft)`` (see :mod:`ishm.maps`)."""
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
        nfft = pow2_at_least(max(max(lengths), math.ceil(fs[0] / res)))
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
            f_k, s = one(x, fs_k, pow2_at_least(max(n, math.ceil(fs_k / res))))
            spectra.append(np.interp(f_hz, f_k, s))
    spectra = np.array(spectra)
    return f_hz, spectra, grid, nfft


def _average_equal_speeds(crossings, spectra, n_freq: int):
    """Mean spectrum of the crossings at each speed, by increasing speed -> ``(speeds_kmh, counts, raw)``."""
    keys = np.round(np.array([c.speed_kmh for c in crossings]), SPEED_DECIMALS)
    speeds, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    raw = np.zeros((speeds.size, n_freq))
    np.add.at(raw, inverse, spectra)
    raw /= counts[:, None]
    return speeds, counts, raw


def _overlay_metadata(crossings, spacing_m, span_m, bridge_frequency_hz):
    """Spacing s (m), span L (m), n1 (Hz) and excitation families: as given, else what all crossings agree on."""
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
    return spacing_m, span_m, bridge_frequency_hz, families
