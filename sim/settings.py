"""What a simulation is asked for: its settings, its track irregularity and the checks of its arguments.

:class:`SimulationSettings` holds everything about a simulation except the
bridge, the train and the speeds; :class:`Irregularity` the rails' vertical
profile.  :func:`check_speeds` and :func:`check_output_options` check the
speeds (km/h) and the file options of a sweep before any work.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ishm.errors import ParameterError
from sim.bridge import Bridge
from sim.irregularity import generate_profile, psd_function
from sim.solver import TrackInput, stable_step
from sim.train import Train

__all__ = ["Irregularity", "SimulationSettings", "CHANNEL_GROUPS", "check_speeds", "check_output_options"]


def _show(value) -> str:
    """``repr`` of a parameter for a message, with numpy scalars shown as plain numbers."""
    return repr(value.item() if isinstance(value, np.generic) else value)


def _finite(value) -> bool:
    """True if ``value`` is a finite real number (not nan, not ±inf)."""
    try:
        return bool(np.isfinite(value))
    except TypeError:
        return False


CHANNEL_GROUPS = ("bogies", "carbodies", "masses", "wheelsets", "bridge", "forces", "default", "all")


@dataclass(frozen=True)
class Irregularity:
    """Vertical track irregularity for a simulation.

    Parameters
    ----------
    psd : str
        PSD name (:func:`sim.irregularity.psd_function`): ``german-low``,
        ``german-high``, ``fra-1`` … ``fra-6``.
    wavelength_band_m : (float, float)
        Shortest and longest wavelength, m.
    scale : float
        Amplitude factor on the profile (PSD × scale²).
    wheel_roughness : float
        Amplitude of an independent profile (same PSD) added under each wheel,
        relative to the shared one (0.1 → 1 % of its PSD); 0 for none.
    seed : int or None
        Seed of the profiles (the same track under every speed).
    dx_m : float
        Profile grid spacing, m.
    fade_m : float
        Distance run by the train over which the irregularity grows in from
        zero (a C²-smooth ramp), so the run starts in static equilibrium on a
        flat rail without a jolt; lead-in distances should be longer.
    """

    psd: str = "german-low"
    wavelength_band_m: tuple = (1.0, 80.0)
    scale: float = 1.0
    wheel_roughness: float = 0.0
    seed: int | None = 0
    dx_m: float = 0.05
    fade_m: float = 20.0

    def __post_init__(self):
        psd_function(self.psd)
        object.__setattr__(self, "wavelength_band_m", tuple(float(x) for x in self.wavelength_band_m))
        if not (_finite(self.scale) and self.scale >= 0):
            raise ParameterError(f"irregularity scale={_show(self.scale)} must be a finite number >= 0")
        if not (_finite(self.wheel_roughness) and self.wheel_roughness >= 0):
            raise ParameterError(f"wheel_roughness={_show(self.wheel_roughness)} must be a finite number >= 0")
        if not (_finite(self.fade_m) and self.fade_m > 0):
            raise ParameterError(f"fade_m={_show(self.fade_m)} must be a finite distance > 0 m")
        if not (_finite(self.dx_m) and self.dx_m > 0):
            raise ParameterError(f"dx_m={_show(self.dx_m)} must be a finite grid spacing > 0 m")
        band = self.wavelength_band_m
        if not (len(band) == 2 and all(_finite(x) for x in band) and 0 < band[0] < band[1]):
            shown = ", ".join(f"{x:g}" for x in band)
            raise ParameterError(f"wavelength_band_m=({shown}) must be two finite wavelengths 0 < MIN < MAX in m")

    def track_input(self, x_start_m: float, x_end_m: float, n_wheels: int) -> TrackInput:
        """Profiles covering [x_start_m, x_end_m] (one per wheel if wheel_roughness)."""
        length = x_end_m - x_start_m + 2 * self.dx_m
        seeds = np.random.SeedSequence(self.seed).spawn(1 + (n_wheels if self.wheel_roughness else 0))
        shared = generate_profile(self.psd, length, self.dx_m, self.wavelength_band_m,
                                  np.random.default_rng(seeds[0]), scale=self.scale, x_start_m=x_start_m)
        x = shared.x_m
        rows = [shared.r_m]
        for s in seeds[1:]:
            extra = generate_profile(self.psd, length, self.dx_m, self.wavelength_band_m,
                                     np.random.default_rng(s), scale=self.scale * self.wheel_roughness,
                                     x_start_m=x_start_m)
            rows.append(shared.r_m + extra.r_m)
        r = np.array(rows)
        if self.wheel_roughness:
            return TrackInput.from_samples(x, r[1:], np.arange(n_wheels), self.fade_m)
        return TrackInput.from_samples(x, r, np.zeros(n_wheels, dtype=int), self.fade_m)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["wavelength_band_m"] = list(self.wavelength_band_m)
        return d


@dataclass(frozen=True)
class SimulationSettings:
    """Everything about a simulation except the bridge, the train and the speeds.

    Parameters
    ----------
    fs_hz : float
        Output sampling rate, Hz.
    max_step_s : float
        Largest integration step, s.  The step is the output interval divided
        by the smallest integer that brings it below both this and the
        stability limit of the integrator for the bridge and train
        (:func:`sim.solver.stable_step`); the step used is recorded in each
        crossing's history and ``extra["dt_s"]``.
    irregularity : Irregularity or None
        ``None`` for perfectly smooth rails.
    channels : sequence of str
        Channel names and/or groups (:data:`CHANNEL_GROUPS`).
    bridge_points : sequence of float
        Bridge sensor positions as fractions of the span (0.5 = midspan).
    noise_rms_m_s2 : float
        White sensor noise added to acceleration channels, m/s² rms
        (0.0005 g ≈ 0.0049 m/s² for the reference study's accelerometers).
    quantisation_m_s2 : float or None
        Resolution (LSB) of the acceleration channels, m/s²; ``None`` for none.
    anti_alias : bool
        Low-pass (zero-phase Butterworth, 0.4·fs_hz) before decimating from the
        integration rate to fs_hz.
    lead_in_m : float or None
        Distance from the leading axle to the bridge at t = 0, m;
        ``None`` → span + 60 m (room for approach windows and the fade-in).
    lead_out_s : float
        Time recorded after the last axle leaves the bridge, s.
    direction : str
        ``forward`` (the train's first end leads) or ``reverse``.
    seed : int
        Seed of the sensor noise (each speed draws its own stream from it).
    """

    fs_hz: float = 1000.0
    max_step_s: float = 1.0e-3
    irregularity: Irregularity | None = None
    channels: tuple = ("default",)
    bridge_points: tuple = (0.25, 0.5, 0.75)
    noise_rms_m_s2: float = 0.0
    quantisation_m_s2: float | None = None
    anti_alias: bool = True
    lead_in_m: float | None = None
    lead_out_s: float = 2.0
    direction: str = "forward"
    seed: int = 0

    def __post_init__(self):
        if not (_finite(self.fs_hz) and self.fs_hz > 0):
            raise ParameterError(f"fs_hz={_show(self.fs_hz)} must be a finite sampling rate > 0 Hz")
        if not (_finite(self.max_step_s) and self.max_step_s > 0):
            raise ParameterError(f"max_step_s={_show(self.max_step_s)} must be a finite step > 0 s")
        if not (_finite(self.noise_rms_m_s2) and self.noise_rms_m_s2 >= 0):
            raise ParameterError(f"noise_rms_m_s2={_show(self.noise_rms_m_s2)} must be a finite rms >= 0 m/s² "
                                 "(0 for none)")
        q = self.quantisation_m_s2
        if q is not None and not (_finite(q) and q > 0):
            raise ParameterError(f"quantisation_m_s2={_show(q)} must be a finite resolution > 0 m/s², or None")
        if self.lead_in_m is not None and not (_finite(self.lead_in_m) and self.lead_in_m >= 0):
            raise ParameterError(f"lead_in_m={_show(self.lead_in_m)} must be a finite distance >= 0 m, or None")
        if not (_finite(self.lead_out_s) and self.lead_out_s >= 0):
            raise ParameterError(f"lead_out_s={_show(self.lead_out_s)} must be a finite time >= 0 s")
        if self.direction not in ("forward", "reverse"):
            raise ParameterError(f"direction={self.direction!r} must be 'forward' or 'reverse'")
        for p in self.bridge_points:
            if not 0 < p < 1:
                raise ParameterError(f"bridge point {_show(p)} must be a fraction of the span in (0, 1)")
        object.__setattr__(self, "channels", tuple(self.channels))
        object.__setattr__(self, "bridge_points", tuple(float(p) for p in self.bridge_points))

    def oversampling(self, bridge: Bridge, train: Train) -> int:
        """Integration steps per output sample."""
        limit = min(self.max_step_s, stable_step(bridge, train))
        return max(1, math.ceil((1.0 / self.fs_hz) / limit - 1e-9))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["irregularity"] = None if self.irregularity is None else self.irregularity.to_dict()
        d["channels"] = list(self.channels)
        d["bridge_points"] = list(self.bridge_points)
        return d


def check_speeds(speeds_kmh) -> np.ndarray:
    """``speeds_kmh`` as a float array, km/h; ParameterError unless all are finite, > 0 and distinct."""
    s = np.atleast_1d(np.asarray(speeds_kmh, dtype=float))
    if s.size == 0:
        raise ParameterError("no speed given; give at least one speed in km/h")
    bad = s[~(np.isfinite(s) & (s > 0))]
    if bad.size:
        raise ParameterError(f"speed {float(bad[0]):g} km/h is not valid: speeds must be > 0 km/h")
    if s.size != np.unique(s).size:
        raise ParameterError("speeds must not repeat (one crossing per speed)")
    return s


def check_output_options(file_format: str, precision: int | None) -> None:
    """Raise ParameterError unless ``file_format`` is csv or npz and ``precision`` 1-17 digits or None."""
    if file_format not in ("csv", "npz"):
        raise ParameterError(f"file_format={file_format!r} must be 'csv' or 'npz'")
    if precision is not None and not (isinstance(precision, (int, np.integer)) and 1 <= precision <= 17):
        raise ParameterError(f"precision={_show(precision)} must be between 1 and 17 significant digits, or None")
