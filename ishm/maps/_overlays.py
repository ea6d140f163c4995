"""Lines to draw over a speed–frequency map: excitation lines, natural frequencies, critical speeds."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from ishm.maps._result import SpeedFrequencyMap
from ishm.speeds import _orders, cancellation_speeds, resonance_speeds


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
