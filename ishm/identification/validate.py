"""The first stage: check identify's arguments and the crossings, and fix the search band."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from ishm.errors import ParameterError
from ishm.methods import DEFAULT_METHOD, METHODS
from ishm.identification.masses import Masses, resolve_masses
from ishm.identification.spectra import bogie_channels
from ishm.messages import plain

__all__ = ["Setup", "validate", "en1991_frequency_band", "METHODS", "DEFAULT_METHOD"]

logger = logging.getLogger(__name__)

#: Largest relative speed range (max - min) / mean over a crossing's record that identify accepts (0.1 is
#: 10 %): each sample is read at its position from the crossing's speed profile, while the vehicle's
#: transmissibility and the evidence spectrum are taken at the run's mean speed (docs/method.md).
MAX_SPEED_VARIATION = 0.10



@dataclass(frozen=True)
class Setup:
    """What the stages work on, checked.

    ``crossings`` of one bridge of span ``span_m`` (m), named ``files``; ``band_hz`` the search band
    (Hz); ``resolution_hz`` the frequency grid's spacing (Hz); the refusal thresholds given by the
    user; ``masses`` for the unloaded estimate.
    """

    crossings: list
    files: list
    span_m: float
    band_hz: tuple
    method: str
    resolution_hz: float
    max_rel_uncertainty: float
    max_chance: float
    max_spread: float
    masses: Masses


def en1991_frequency_band(span_m: float) -> tuple:
    """Limits of the first bending frequency n0 of EN 1991-2 Fig. 6.10, Hz.

    Upper: 94.76·L^−0.748; lower: 80/L for 4 m ≤ L ≤ 20 m, 23.58·L^−0.592 for
    20 m < L ≤ 100 m.  Outside 4–100 m the formulas are extrapolated.
    """
    L = float(span_m)
    if not L > 0:
        raise ParameterError(f"span_m={plain(span_m)} must be > 0 m")
    upper = 94.76 * L**-0.748
    lower = 80.0 / L if L <= 20.0 else 23.58 * L**-0.592
    return lower, upper


def validate(crossings, *, band_hz, resolution_hz, method, files, max_chance, max_spread, max_rel_uncertainty,
             unsprung_mass_kg, bridge_mass_kg_m, train_model, mass_uncertainty) -> Setup:
    """The validation stage: :func:`ishm.identification.identify`'s arguments checked, as a :class:`Setup`.

    The search band is ``band_hz`` or, by default, the EN 1991-2 band for the span widened by a
    factor 1.25 on both sides.  Raises ParameterError naming what is wrong and how to fix it.
    """
    start = time.perf_counter()
    crossings = list(crossings)
    masses = resolve_masses(crossings, files, unsprung_mass_kg=unsprung_mass_kg, bridge_mass_kg_m=bridge_mass_kg_m,
                            train_model=train_model, mass_uncertainty=mass_uncertainty)
    if method not in METHODS:
        raise ParameterError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    max_rel_uncertainty, resolution_hz, max_chance, max_spread = _thresholds(
        max_rel_uncertainty, resolution_hz, max_chance, max_spread)
    if not crossings:
        raise ParameterError("no crossing given: give at least one crossing file")
    files = list(files) if files is not None else [f"run {i + 1}" for i in range(len(crossings))]
    spans = {c.span_m for c in crossings}
    if None in spans:
        raise ParameterError("a crossing has no span: give span_m (m) in its metadata or column map")
    if max(spans) - min(spans) > 1e-6 * max(spans):
        raise ParameterError(f"crossings of different spans {plain(sorted(spans))} m: identify one bridge at a time")
    span = crossings[0].span_m
    for c, name in zip(crossings, files):
        missing = [k for k in ("speed_kmh", "entry_time_s", "train") if getattr(c, k) is None]
        if missing:
            raise ParameterError(f"{name}: missing {', '.join(missing)}; the bogie windows need them")
        if not bogie_channels(c):
            raise ParameterError(f"{name}: no bogie acceleration channel (a channel with body 'bogie' and an index)")
        if c.speed_variation() > MAX_SPEED_VARIATION:
            raise ParameterError(f"{name}: the speed varies by {100 * c.speed_variation():.1f} % across the record "
                                 f"(identify takes up to {100 * MAX_SPEED_VARIATION:g} %: beyond it the vehicle's response is no "
                                 "longer that at one mean speed); leave this crossing out, or cut a passage at a "
                                 "steadier speed")
    band = _search_band(span, band_hz)
    fs_min = min({c.fs_hz for c in crossings})
    if band[1] >= 0.5 * fs_min:
        raise ParameterError(f"the search band reaches {band[1]:.1f} Hz, above the Nyquist frequency "
                             f"{0.5 * fs_min:.1f} Hz of the slowest-sampled crossing")
    setup = Setup(crossings, files, span, band, method, resolution_hz, max_rel_uncertainty, max_chance, max_spread,
                  masses)
    logger.info("validation: %d crossings of a %.2f m span, band %.2f-%.2f Hz, method %s, masses: %s (%.2f s)",
                len(crossings), span, band[0], band[1], method, masses.kind, time.perf_counter() - start)
    return setup


def _thresholds(max_rel_uncertainty, resolution_hz, max_chance, max_spread) -> tuple:
    """identify's numeric thresholds as floats, checked: ParameterError names the one out of its range."""
    checks = (
        ("max_rel_uncertainty", max_rel_uncertainty, lambda v: v > 0, "must be a positive fraction (0.025 = 2.5 %)"),
        ("resolution_hz", resolution_hz, lambda v: v > 0, "must be a positive frequency step, Hz (default 0.05)"),
        ("max_chance", max_chance, lambda v: 0 < v <= 1, "must be a probability in (0, 1] (0.05 = 5 %)"),
        ("max_spread", max_spread, lambda v: v > 0,
         "must be a positive fraction of the window resolution 1/T (0.5 = half of it)"),
    )
    values = []
    for name, value, in_range, requirement in checks:
        v = _as_float(value)
        if not (np.isfinite(v) and in_range(v)):
            raise ParameterError(f"{name}={plain(value)} {requirement}")
        values.append(v)
    return tuple(values)


def _as_float(value) -> float:
    """``value`` as a float, nan for a bool or anything that is no number."""
    if isinstance(value, bool):
        return float("nan")
    try:
        return float(value)
    except (TypeError, ValueError):
        return float("nan")


def _search_band(span_m: float, band_hz) -> tuple:
    """The search band, Hz: ``band_hz`` checked, or the EN 1991-2 band widened ×1.25 on both sides."""
    if band_hz is None:
        lo, hi = en1991_frequency_band(span_m)
        return (lo / 1.25, hi * 1.25)
    band = (float(band_hz[0]), float(band_hz[1]))
    if not (0 < band[0] < band[1]):
        raise ParameterError(f"band_hz={plain(band_hz)} must be (low, high) with 0 < low < high, Hz")
    return band
