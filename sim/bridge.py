"""Simply supported Euler–Bernoulli bridge by modal superposition.

w_B(x, t) = Σ_i q_i(t) φ_i(x),  φ_i(x) = sin(iπx/L),  i = 1 … n_modes,

with modal mass μL/2, natural frequencies n_i = (i²π / 2L²)·√(EI/μ) Hz and
the same damping ratio ζ in every mode (Reiterer et al. 2023, §2.1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ishm.errors import ParameterError
from ishm.messages import plain

__all__ = ["Bridge", "BRIDGE_PRESETS", "bridge_preset"]


def _positive(name: str, value, unit: str) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}={plain(value)} must be a number in {unit}") from None
    if not (np.isfinite(value) and value > 0):
        raise ParameterError(f"{name}={plain(value)} must be > 0 ({unit})")
    return value


@dataclass(frozen=True)
class Bridge:
    """A simply supported beam.

    Parameters
    ----------
    span_m : float
        Span L, m.
    bending_stiffness_nm2 : float
        EI, N·m².
    mass_per_length_kg_m : float
        μ, kg/m (structure and track).
    damping_ratio : float
        ζ, dimensionless (0.0188 for 1.88 %), applied to every mode.
    n_modes : int
        Number of bending modes (default 5).
    name : str or None
    """

    span_m: float
    bending_stiffness_nm2: float
    mass_per_length_kg_m: float
    damping_ratio: float
    n_modes: int = 5
    name: str | None = None

    def __post_init__(self):
        object.__setattr__(self, "span_m", _positive("span_m", self.span_m, "m"))
        object.__setattr__(self, "bending_stiffness_nm2",
                           _positive("bending_stiffness_nm2", self.bending_stiffness_nm2, "N·m²"))
        object.__setattr__(self, "mass_per_length_kg_m",
                           _positive("mass_per_length_kg_m", self.mass_per_length_kg_m, "kg/m"))
        zeta = float(self.damping_ratio)
        if not (np.isfinite(zeta) and 0 <= zeta < 1):
            raise ParameterError(
                f"damping_ratio={plain(self.damping_ratio)} must be in [0, 1) (a ratio: 0.0188 means 1.88 %)"
            )
        object.__setattr__(self, "damping_ratio", zeta)
        if int(self.n_modes) != self.n_modes or self.n_modes < 1:
            raise ParameterError(f"n_modes={plain(self.n_modes)} must be a positive integer")
        object.__setattr__(self, "n_modes", int(self.n_modes))

    @classmethod
    def from_frequency(cls, span_m: float, frequency_hz: float, mass_per_length_kg_m: float,
                       damping_ratio: float, n_modes: int = 5, name: str | None = None) -> "Bridge":
        """Bridge with first bending frequency ``frequency_hz`` (Hz): EI = μ(2 n_1 L²/π)²."""
        L = _positive("span_m", span_m, "m")
        f1 = _positive("frequency_hz", frequency_hz, "Hz")
        mu = _positive("mass_per_length_kg_m", mass_per_length_kg_m, "kg/m")
        ei = mu * (2.0 * f1 * L**2 / np.pi) ** 2
        return cls(L, ei, mu, damping_ratio, n_modes, name)

    # ----------------------------------------------------------- derived
    @property
    def mode_numbers(self) -> np.ndarray:
        return np.arange(1, self.n_modes + 1)

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Natural frequencies n_i, Hz."""
        i = self.mode_numbers
        return i**2 * np.pi / (2 * self.span_m**2) * np.sqrt(self.bending_stiffness_nm2 / self.mass_per_length_kg_m)

    @property
    def frequency_hz(self) -> float:
        """First bending frequency n_1, Hz."""
        return float(self.frequencies_hz[0])

    @property
    def modal_mass_kg(self) -> float:
        """Modal mass of every mode, μL/2, kg."""
        return 0.5 * self.mass_per_length_kg_m * self.span_m

    @property
    def mass_kg(self) -> float:
        return self.mass_per_length_kg_m * self.span_m

    def mode_shapes(self, x_m) -> np.ndarray:
        """φ_i(x), shape (n_modes,) + shape(x); zero outside [0, L]."""
        x = np.asarray(x_m, dtype=float)
        on = (x >= 0) & (x <= self.span_m)
        i = self.mode_numbers.reshape((-1,) + (1,) * x.ndim)
        return np.sin(i * np.pi * x / self.span_m) * on

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "span_m": self.span_m,
            "bending_stiffness_nm2": self.bending_stiffness_nm2,
            "mass_per_length_kg_m": self.mass_per_length_kg_m,
            "damping_ratio": self.damping_ratio,
            "n_modes": self.n_modes,
            "frequency_hz": self.frequency_hz,
        }


#: Reference bridges of Reiterer et al. (2023), Tables 1–2, five modes each.
BRIDGE_PRESETS = {
    "steel-33": dict(span_m=33.3, bending_stiffness_nm2=73.18e9, mass_per_length_kg_m=7188.0,
                     damping_ratio=0.0188,
                     description="existing steel deck bridge, Reiterer et al. 2023 Table 1 (n1 = 4.52 Hz)"),
    "fictitious-11": dict(span_m=11.0, bending_stiffness_nm2=5.70e9, mass_per_length_kg_m=7253.0,
                          damping_ratio=0.0163,
                          description="fictitious bridge no. 1, Reiterer et al. 2023 Table 2 (n1 = 11.51 Hz)"),
    "fictitious-5": dict(span_m=5.0, bending_stiffness_nm2=1.64e9, mass_per_length_kg_m=12040.0,
                         damping_ratio=0.0255,
                         description="fictitious bridge no. 2, Reiterer et al. 2023 Table 2 (n1 = 23.17 Hz)"),
}


def bridge_preset(name: str, n_modes: int = 5) -> Bridge:
    """One of :data:`BRIDGE_PRESETS` (``steel-33``, ``fictitious-11``, ``fictitious-5``)."""
    try:
        p = dict(BRIDGE_PRESETS[name])
    except KeyError:
        raise ParameterError(
            f"unknown bridge preset {name!r}; choose one of {', '.join(BRIDGE_PRESETS)} "
            "or give span, EI (or frequency), mass per length and damping"
        ) from None
    p.pop("description")
    return Bridge(**p, n_modes=n_modes, name=name)
