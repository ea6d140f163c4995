"""From the loaded frequency the bogies see to the bridge's unloaded first frequency.

While a train is on the span, its wheelsets ride the deck in rigid contact and
add their mass to the bridge's first mode; the bogie frames and car bodies sit
on suspensions tuned well below or near typical bridge frequencies and, on
average, add little (on the project's benchmark the unsprung mass alone
explains the bias: median |error| 1.06 % → 0.7 %, see the README).  With the
mode shape φ(x) = sin(πx/L) and modal mass μL/2, the added modal mass of the
axles at x_a is Σ_a m_u·φ²(x_a); averaged over the passage it gives

    f_unloaded = f_loaded · sqrt(1 + r),   r = ⟨Σ_a m_u·φ²(x_a)⟩ / (μ·L/2).

The loaded frequency itself changes as axles come and go (on a 5 m span by
about 2 %, on a 50 m span by 0.2-0.3 %): a single fitted loaded frequency is
an average of it whose weights the fit does not state, so the spread of
sqrt(1 + r) over the passage (:func:`loaded_frequency_spread`) joins the
unloaded estimate's uncertainty.

The default method does better than this correction when the masses are given:
it fits the bridge model with the axles as moving masses
(:func:`ishm.bridgefit.fit_bridge` with ``axle_mass_ratio``), and uses the
correction of its loaded answer, when it gave one, as a second model of the
same effect in its uncertainty.

Masses in kg, lengths in m, frequencies in Hz.
"""

from __future__ import annotations

import numpy as np

from ishm.errors import ParameterError

__all__ = ["added_mass_ratio", "loaded_frequency_spread", "unloaded_frequency"]

#: What the unloaded estimate assumes, for the JSON.
ASSUMES = ("the wheelsets' unsprung mass moves with the deck and the suspended masses add nothing; "
           "axle positions from the train geometry; the bridge's first mode sin(pi x/L) with modal mass mu L/2")


def added_mass_ratio(axle_distances_m, bogie_first_axles_m, span_m: float, unsprung_mass_kg: float,
                     bridge_mass_kg_m: float, n_positions: int = 2000) -> float:
    """Mean added modal mass of the axles over the bridge's modal mass (dimensionless).

    The mean is over the leading axle's positions s (m past the bridge's
    start) while the instrumented bogies are on the span: from the first of
    ``bogie_first_axles_m`` (distances behind the leading axle, m) reaching the
    bridge to the last of them leaving it.
    """
    return float(_ratio_over_passage(axle_distances_m, bogie_first_axles_m, span_m, unsprung_mass_kg,
                                     bridge_mass_kg_m, n_positions).mean())


def loaded_frequency_spread(axle_distances_m, bogie_first_axles_m, span_m: float, unsprung_mass_kg: float,
                            bridge_mass_kg_m: float, n_positions: int = 2000) -> float:
    """Relative standard deviation of the instantaneous unloaded-to-loaded factor over the passage.

    While the axles move on and off the span the loaded frequency f_u/sqrt(1 + r(s)) changes
    with the added mass r(s); a single fitted loaded frequency is some average of it, so the
    unloaded estimate from it is uncertain by about std(sqrt(1 + r)) / mean(sqrt(1 + r)) over
    the same passage as :func:`added_mass_ratio` (dimensionless; 0.01 = 1 %).
    """
    g = np.sqrt(1.0 + _ratio_over_passage(axle_distances_m, bogie_first_axles_m, span_m, unsprung_mass_kg,
                                          bridge_mass_kg_m, n_positions))
    return float(g.std() / g.mean())


def _ratio_over_passage(axle_distances_m, bogie_first_axles_m, span_m, unsprung_mass_kg, bridge_mass_kg_m,
                        n_positions):
    """Added modal mass ratio r(s) at each leading-axle position s of the instrumented passage."""
    for name, value in (("span_m", span_m), ("unsprung_mass_kg", unsprung_mass_kg),
                        ("bridge_mass_kg_m", bridge_mass_kg_m)):
        if not (np.isfinite(value) and value > 0):
            raise ParameterError(f"{name}={value!r} must be positive and finite")
    d = np.asarray(axle_distances_m, dtype=float)
    b = np.asarray(bogie_first_axles_m, dtype=float)
    if d.size == 0 or b.size == 0:
        raise ParameterError("the unloaded estimate needs the train's axle distances and its instrumented bogies")
    L = float(span_m)
    s = np.linspace(b.min(), b.max() + L, n_positions)
    x = s[:, None] - d[None, :]
    phi2 = np.where((x >= 0) & (x <= L), np.sin(np.pi * x / L) ** 2, 0.0)
    return unsprung_mass_kg * phi2.sum(axis=1) / (bridge_mass_kg_m * L / 2.0)


def unloaded_frequency(loaded_hz: float, ratio: float) -> float:
    """The unloaded first frequency, Hz, from the loaded one and :func:`added_mass_ratio`."""
    return float(loaded_hz * np.sqrt(1.0 + ratio))
