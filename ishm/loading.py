"""From the loaded frequency the bogies see to the bridge's unloaded first frequency.

While a train is on the span, its wheelsets ride the deck in rigid contact and
add their mass to the bridge's first mode; the bogie frames and car bodies sit
on suspensions tuned well below or near typical bridge frequencies and, on
average, add little (on the project's benchmark the unsprung mass alone
explains the bias: median |error| 1.06 % → 0.7 %, see the README).  With the
mode shape φ(x) = sin(πx/L) and modal mass μL/2, the added modal mass of the
axles at x_a is Σ_a m_u·φ²(x_a); averaged over the passage it gives

    f_unloaded = f_loaded · sqrt(1 + r),   r = ⟨Σ_a m_u·φ²(x_a)⟩ / (μ·L/2).

Masses in kg, lengths in m, frequencies in Hz.
"""

from __future__ import annotations

import numpy as np

from ishm.errors import ParameterError

__all__ = ["added_mass_ratio", "unloaded_frequency"]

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
    return float(unsprung_mass_kg * phi2.sum(axis=1).mean() / (bridge_mass_kg_m * L / 2.0))


def unloaded_frequency(loaded_hz: float, ratio: float) -> float:
    """The unloaded first frequency, Hz, from the loaded one and :func:`added_mass_ratio`."""
    return float(loaded_hz * np.sqrt(1.0 + ratio))
