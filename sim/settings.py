"""What a simulation is asked for: its settings, its track irregularity and the checks of its arguments.

:class:`SimulationSettings` holds everything about a simulation except the
bridge, the train and the speeds; :class:`Irregularity` the rails' vertical
profile and what the wheels add to it (:class:`WheelOutOfRound`).  :func:`check_speeds` and :func:`check_output_options` check the
speeds (km/h) and the file options of a sweep before any work.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ishm.errors import ParameterError
from sim.bridge import Bridge
from sim.irregularity import generate_profile, psd_function
from sim.wheels import band_rms, band_rms_ratio, out_of_round_profile
from sim.solver import TrackInput, stable_step
from sim.train import Train

__all__ = ["WheelOutOfRound", "Irregularity", "SimulationSettings", "CHANNEL_GROUPS", "check_speeds", "check_output_options"]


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


#: Largest relative std of a per-run trainset's scatter (as :meth:`sim.train.Train.with_scatter` accepts).
MAX_TRAINSET_SCATTER = 0.2

#: Fewest grid samples per out-of-roundness wavelength (the cubic spline's curvature is then a few % off).
_MIN_SAMPLES_PER_WHEEL_WAVELENGTH = 8


@dataclass(frozen=True)
class WheelOutOfRound:
    """Periodic out-of-roundness of every wheelset's wheels.

    Each wheelset's radial deviation along its rolled distance is
    ``r(x) = sum_k A_k cos(n_k * 2*pi * x / (pi*D) + psi_k + n_k * theta)``
    (:func:`sim.wheels.out_of_round_profile`): the wheel's shape
    (amplitudes ``A_k`` and phases ``psi_k``) is the same in every run, the
    angle ``theta`` at which it reaches the bridge is drawn anew for every run
    (seeded by the irregularity's seed and the run's speed).  The deviation
    is added to the rail input under that wheelset.

    Parameters
    ----------
    amplitudes_m : sequence of float, or sequence of sequences
        ``A_k`` [m], one per order (the same for every wheelset), or one row
        per wheelset in the train's axle order (as it runs).  Real wheels have
        hundredths to a tenth of a millimetre (1e-5 to 1e-4 m).
    orders : sequence of int
        Harmonic orders ``n_k`` >= 1: 1 eccentricity, 2 ovality, 3 triangular,
        higher ones polygons.
    diameter_m : float
        Wheel diameter ``D`` [m].
    """

    amplitudes_m: tuple = (5.0e-5, 2.0e-5, 1.0e-5)
    orders: tuple = (1, 2, 3)
    diameter_m: float = 0.92

    def __post_init__(self):
        orders = tuple(self.orders)
        if not orders or not all(isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n >= 1
                                 for n in orders):
            raise ParameterError(f"out-of-roundness orders={list(orders)} must be integers >= 1")
        object.__setattr__(self, "orders", tuple(int(n) for n in orders))
        amp = np.asarray(self.amplitudes_m, dtype=float)
        if amp.ndim not in (1, 2) or amp.shape[-1] != len(orders) or not np.all(np.isfinite(amp) & (amp >= 0)):
            raise ParameterError(f"out-of-roundness amplitudes_m must be finite values >= 0 m, one per order "
                                 f"({len(orders)}), or one such row per wheelset; got shape {amp.shape}")
        object.__setattr__(self, "amplitudes_m", tuple(map(tuple, amp)) if amp.ndim == 2 else tuple(amp.tolist()))
        if not (_finite(self.diameter_m) and self.diameter_m > 0):
            raise ParameterError(f"wheel diameter_m={_show(self.diameter_m)} must be a finite diameter > 0 m")

    def amplitudes_per_wheelset(self, n_wheelsets: int) -> np.ndarray:
        """``A_k`` [m] as an array (n_wheelsets, n_orders)."""
        amp = np.asarray(self.amplitudes_m, dtype=float)
        if amp.ndim == 1:
            return np.broadcast_to(amp, (n_wheelsets, amp.size))
        if amp.shape[0] != n_wheelsets:
            raise ParameterError(f"out-of-roundness amplitudes_m has {amp.shape[0]} rows but the train has "
                                 f"{n_wheelsets} wheelsets; give one row per wheelset or a single row")
        return amp

    def check_grid(self, dx_m: float) -> None:
        """Refuse orders whose wavelength ``pi*D/n`` [m] has fewer than 8 samples of the grid ``dx_m`` [m]."""
        shortest = math.pi * self.diameter_m / max(self.orders)
        if shortest < _MIN_SAMPLES_PER_WHEEL_WAVELENGTH * dx_m:
            raise ParameterError(
                f"out-of-roundness order {max(self.orders)} has the wavelength {shortest:.3g} m, under "
                f"{_MIN_SAMPLES_PER_WHEEL_WAVELENGTH} samples of the irregularity grid dx_m={dx_m:g} m; "
                f"set dx_m <= {shortest / _MIN_SAMPLES_PER_WHEEL_WAVELENGTH:.3g} m")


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
        :func:`sim.wheels.band_rms_ratio` measures the level in a
        wavelength band.
    wheel_roughness_psd : str or None
        PSD of the wheels' roughness (names as ``psd``, drawn in
        ``wavelength_band_m``); None for the track's own ``psd``.
    wheel_roughness_level_band_m : (float, float) or None
        If given, each wheel's roughness is scaled so that its rms in this
        wavelength band [m] over the shared profile's rms in the same band
        (:func:`sim.wheels.band_rms_ratio`, over the whole generated
        profile) is exactly ``wheel_roughness``; None: ``wheel_roughness`` is
        the amplitude factor on the PSD.
    wheel_roughness_per_run : bool
        False: each wheel's roughness is the same in every run of a sweep;
        True: it is drawn anew for every run (seeded by ``seed`` and the run's
        speed), so no two runs meet the same input under a wheel.
    out_of_round : WheelOutOfRound or None
        Periodic wheel out-of-roundness added under every wheelset, at an
        angle drawn per run; None for round wheels.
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
    wheel_roughness_per_run: bool = False
    out_of_round: WheelOutOfRound | None = None
    wheel_roughness_psd: str | None = None
    wheel_roughness_level_band_m: tuple | None = None

    def __post_init__(self):
        psd_function(self.psd)
        if self.wheel_roughness_psd is not None:
            psd_function(self.wheel_roughness_psd)
        level_band = self.wheel_roughness_level_band_m
        if level_band is not None:
            level_band = tuple(level_band)
            if not (len(level_band) == 2 and all(_finite(x) for x in level_band)
                    and 2 * self.dx_m <= level_band[0] < level_band[1]):
                raise ParameterError(f"wheel_roughness_level_band_m={_show(level_band)} must be two wavelengths "
                                     f"2*dx_m <= MIN < MAX in m, or None")
            object.__setattr__(self, "wheel_roughness_level_band_m", tuple(float(x) for x in level_band))
        if not isinstance(self.wheel_roughness_per_run, (bool, np.bool_)):
            raise ParameterError(f"wheel_roughness_per_run={_show(self.wheel_roughness_per_run)} must be True or False")
        if self.out_of_round is not None:
            if not isinstance(self.out_of_round, WheelOutOfRound):
                raise ParameterError("out_of_round must be a WheelOutOfRound or None")
            self.out_of_round.check_grid(self.dx_m)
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

    @property
    def varies_per_run(self) -> bool:
        """True if the input under some wheel differs from run to run (per-run roughness or out-of-roundness)."""
        return self.out_of_round is not None or bool(self.wheel_roughness_per_run and self.wheel_roughness)

    def track_input(self, x_start_m: float, x_end_m: float, n_wheels: int, speeds_kmh=None, *,
                    trainset_scatter: float = 0.0) -> TrackInput:
        """Profiles covering [x_start_m, x_end_m] (one per wheel if wheel_roughness).

        With :attr:`varies_per_run`, ``speeds_kmh`` (the runs, in the order
        the solver integrates them) is required and there is one profile per
        run and wheel (:meth:`run_profiles`, which ``trainset_scatter`` is
        passed to).
        """
        if self.varies_per_run:
            if speeds_kmh is None:
                raise ParameterError("this irregularity differs from run to run; give the runs' speeds_kmh")
            x, rows = self.run_profiles(x_start_m, x_end_m, n_wheels, speeds_kmh, trainset_scatter=trainset_scatter)
            runs = np.arange(rows.shape[0] * n_wheels).reshape(rows.shape[0], n_wheels)
            return TrackInput.from_samples(x, rows.reshape(-1, x.size), runs, self.fade_m)
        length = x_end_m - x_start_m + 2 * self.dx_m
        seeds = np.random.SeedSequence(self.seed).spawn(1 + (n_wheels if self.wheel_roughness else 0))
        shared = generate_profile(self.psd, length, self.dx_m, self.wavelength_band_m,
                                  np.random.default_rng(seeds[0]), scale=self.scale, x_start_m=x_start_m)
        x = shared.x_m
        rows = [shared.r_m]
        for s in seeds[1:]:
            rows.append(shared.r_m + self._wheel_roughness(s, shared.r_m, length, x_start_m))
        r = np.array(rows)
        if self.wheel_roughness:
            return TrackInput.from_samples(x, r[1:], np.arange(n_wheels), self.fade_m)
        return TrackInput.from_samples(x, r, np.zeros(n_wheels, dtype=int), self.fade_m)

    def run_profiles(self, x_start_m: float, x_end_m: float, n_wheels: int, speeds_kmh, *,
                     trainset_scatter: float = 0.0) -> tuple:
        """The rail input under every wheel in every run, before the fade-in.

        Returns ``(x_m, r_m)``: the grid [m] and ``r_m`` [m] of shape
        (n_runs, n_wheels, n_grid), the shared profile plus each wheel's
        roughness (the same in every run unless ``wheel_roughness_per_run``)
        plus its out-of-roundness at the run's angle.  A run's draws depend
        only on ``seed`` and its speed (to 0.001 km/h), not on the other runs.

        ``trainset_scatter`` > 0 (a relative std) makes every run's wheels
        those of a trainset of its own: each wheelset's out-of-roundness
        phases ``psi_k`` are drawn for the run, and its amplitudes multiplied
        by factors 1 + ``trainset_scatter``·N(0, 1) (one per wheelset and
        order; a factor below 0 is the same shape turned by half a period of
        that order).  0: the same wheels in every run.
        """
        length = x_end_m - x_start_m + 2 * self.dx_m
        speeds = np.atleast_1d(np.asarray(speeds_kmh, dtype=float))
        seeds = np.random.SeedSequence(self.seed).spawn(1 + n_wheels)
        shared = generate_profile(self.psd, length, self.dx_m, self.wavelength_band_m,
                                  np.random.default_rng(seeds[0]), scale=self.scale, x_start_m=x_start_m)
        x = shared.x_m
        rows = np.broadcast_to(shared.r_m, (speeds.size, n_wheels, x.size)).copy()
        runs = [self._run_seed(s).spawn(3) for s in speeds]      # roughness, wheel angles, trainset's wheels
        if self.wheel_roughness:
            fixed = None if self.wheel_roughness_per_run else [self._wheel_roughness(s, shared.r_m, length, x_start_m)
                                                               for s in seeds[1:]]
            for i in range(speeds.size):
                rows[i] += fixed if fixed is not None else [self._wheel_roughness(s, shared.r_m, length, x_start_m)
                                                            for s in runs[i][0].spawn(n_wheels)]
        if self.out_of_round is not None:
            rows += self._out_of_round_rows(x, n_wheels, [r[1] for r in runs], [r[2] for r in runs], trainset_scatter)
        return x, rows

    def _wheel_roughness(self, seq, shared_m: np.ndarray, length_m: float, x_start_m: float) -> np.ndarray:
        """One wheel's roughness [m] on the shared profile's grid, at the level asked for."""
        psd = self.psd if self.wheel_roughness_psd is None else self.wheel_roughness_psd
        band = self.wheel_roughness_level_band_m
        scale = self.scale * self.wheel_roughness if band is None else 1.0
        r = generate_profile(psd, length_m, self.dx_m, self.wavelength_band_m, np.random.default_rng(seq),
                             scale=scale, x_start_m=x_start_m).r_m
        if band is None:
            return r
        if band_rms(shared_m, self.dx_m, band) == 0 or band_rms(r, self.dx_m, band) == 0:
            raise ParameterError(f"wheel_roughness_level_band_m={_show(band)}: the shared profile or the wheel "
                                 f"roughness has no content in that band (wavelength_band_m="
                                 f"{_show(self.wavelength_band_m)}, scale={_show(self.scale)}); choose a band "
                                 "inside wavelength_band_m and a scale > 0")
        return r * (self.wheel_roughness / band_rms_ratio(r, shared_m, self.dx_m, band))

    def _run_seed(self, speed_kmh: float) -> np.random.SeedSequence:
        """The seed of one run's draws: the irregularity's seed and the speed in m km/h."""
        if self.seed is None:
            return np.random.SeedSequence()
        return np.random.SeedSequence([int(self.seed), 0x5EED, int(round(float(speed_kmh) * 1000))])

    def _out_of_round_rows(self, x: np.ndarray, n_wheels: int, angle_seeds, wheel_seeds,
                           trainset_scatter: float) -> np.ndarray:
        """Out-of-roundness (n_runs, n_wheels, n_grid) [m]: the wheels' shapes, an angle per run and wheelset.

        The shapes are the same in every run, or with ``trainset_scatter`` > 0
        those of each run's own trainset (drawn from ``wheel_seeds``).
        """
        oor = self.out_of_round
        amp = oor.amplitudes_per_wheelset(n_wheels)
        orders = np.asarray(oor.orders, dtype=float)
        shape_seed = None if self.seed is None else [int(self.seed), 0x0D0C]
        psi = np.random.default_rng(shape_seed).uniform(0.0, 2 * math.pi, size=(n_wheels, orders.size))
        out = np.empty((len(angle_seeds), n_wheels, x.size))
        for i, (seq, wheels) in enumerate(zip(angle_seeds, wheel_seeds)):
            theta = np.random.default_rng(seq).uniform(0.0, 2 * math.pi, size=n_wheels)
            run_amp, run_psi = amp, psi
            if trainset_scatter > 0:
                rng = np.random.default_rng(wheels)
                run_psi = rng.uniform(0.0, 2 * math.pi, size=psi.shape)
                run_amp = amp * (1.0 + trainset_scatter * rng.standard_normal(psi.shape))
            for j in range(n_wheels):
                out[i, j] = out_of_round_profile(x, run_amp[j], orders, oor.diameter_m,
                                                 run_psi[j] + orders * theta[j])
        return out

    def to_dict(self) -> dict:
        d = asdict(self)
        d["wavelength_band_m"] = list(self.wavelength_band_m)
        # the run-to-run options appear only when used, so a record of today's settings is unchanged
        for key in ("wheel_roughness_per_run", "wheel_roughness_psd", "wheel_roughness_level_band_m"):
            if not d[key]:
                del d[key]
        if self.wheel_roughness_level_band_m is not None:
            d["wheel_roughness_level_band_m"] = list(self.wheel_roughness_level_band_m)
        if self.out_of_round is None:
            del d["out_of_round"]
        else:
            d["out_of_round"]["amplitudes_m"] = np.asarray(self.out_of_round.amplitudes_m).tolist()
            d["out_of_round"]["orders"] = list(self.out_of_round.orders)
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
        Seed of the sensor noise and of the payload (each speed draws its own
        stream from it).
    payload_kg : (float, float) or None
        ``(min, max)`` mass added to each car body, kg, drawn uniformly and
        anew for every run and car body (:meth:`run_payload_kg`; equal bounds
        for a fixed payload); None for none.  Each run with a payload is
        integrated on its own, with its own loaded train.
    trainset_scatter_per_run : float
        Relative standard deviation (0.03 = 3 %, at most 0.2) of a trainset of
        its own in every run: each run's train is the given one with its body
        masses, inertias and suspension constants scattered
        (:meth:`Train.with_scatter`, seeded by :attr:`seed` and the run's
        speed; :meth:`run_train`), and, with out-of-roundness, its wheels'
        shapes drawn for that trainset (:meth:`Irregularity.run_profiles`).
        0 for the same train in every run.  Each run is then integrated on its
        own, like a run with a payload.
    acceleration_m_s2 : float or sequence of float
        Constant acceleration of the train along the track, m/s² (negative
        when braking; 0 for a constant speed): one value for every run, or
        one per speed, in the order the speeds are given
        (:meth:`run_accelerations_m_s2`).  A run's speed is then its speed
        when the leading axle reaches the bridge's first support, and the
        crossing carries the leading axle's speed profile
        (:class:`ishm.crossing.SpeedProfile`; :mod:`sim.motion`).  A run
        whose speed would reach 0 before its record ends is refused.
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
    payload_kg: tuple | None = None
    trainset_scatter_per_run: float = 0.0
    acceleration_m_s2: float | tuple = 0.0

    def __post_init__(self):
        object.__setattr__(self, "acceleration_m_s2", _acceleration(self.acceleration_m_s2))
        rel = self.trainset_scatter_per_run
        if isinstance(rel, (bool, np.bool_)) or not (_finite(rel) and 0 <= rel <= MAX_TRAINSET_SCATTER):
            raise ParameterError(f"trainset_scatter_per_run={_show(rel)} must be a relative std in "
                                 f"[0, {MAX_TRAINSET_SCATTER:g}] (0.03 means 3 %; 0 for the same train in every run)")
        object.__setattr__(self, "trainset_scatter_per_run", float(rel))
        if self.payload_kg is not None:
            load = tuple(self.payload_kg)
            if not (len(load) == 2 and all(_finite(x) for x in load) and 0 <= load[0] <= load[1]):
                raise ParameterError(f"payload_kg={_show(load)} must be (MIN, MAX) with 0 <= MIN <= MAX kg, or None")
            object.__setattr__(self, "payload_kg", tuple(float(x) for x in load))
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

    def run_payload_kg(self, train: Train, speed_kmh: float) -> np.ndarray:
        """The payload of each car body in the run at ``speed_kmh``, kg (seeded by :attr:`seed` and the speed)."""
        n_cars = sum(b.kind == "carbody" for b in train.bodies)
        low, high = self.payload_kg
        rng = np.random.default_rng([int(self.seed), 0xA10AD, int(round(float(speed_kmh) * 1000))])
        return rng.uniform(low, high, size=n_cars)

    def run_accelerations_m_s2(self, speeds_kmh) -> np.ndarray:
        """Each run's acceleration, m/s², in the order of ``speeds_kmh`` (km/h, the speeds as given).

        One value for every run, or :attr:`acceleration_m_s2`'s values in
        turn; ParameterError if it holds one per speed and their numbers differ.
        """
        speeds = np.atleast_1d(np.asarray(speeds_kmh, dtype=float))
        a = self.acceleration_m_s2
        if not isinstance(a, tuple):
            return np.full(speeds.shape, a)
        if len(a) != speeds.size:
            raise ParameterError(f"acceleration_m_s2 has {len(a)} values but {speeds.size} speed(s) are given; "
                                 "give one acceleration for every run or one per speed, in the speeds' order")
        return np.array(a, dtype=float)

    @property
    def accelerates(self) -> bool:
        """True if some run's acceleration is not 0."""
        a = self.acceleration_m_s2
        return any(x != 0.0 for x in a) if isinstance(a, tuple) else a != 0.0

    @property
    def runs_one_by_one(self) -> bool:
        """True if every run has a train of its own (a payload or a trainset per run), so is integrated alone."""
        return self.payload_kg is not None or self.trainset_scatter_per_run > 0

    def run_train(self, train: Train, speed_kmh: float) -> Train:
        """The train of the run at ``speed_kmh`` (km/h): ``train`` itself, or its trainset and payload for that run.

        With :attr:`trainset_scatter_per_run`, ``train`` scattered by it
        (:meth:`Train.with_scatter`, seeded by :attr:`seed` and the speed to
        0.001 km/h); with :attr:`payload_kg`, that train carrying the run's
        payload (:meth:`run_payload_kg`).  The copy keeps the nominal design
        (:attr:`Train.spec`).
        """
        run = train
        if self.trainset_scatter_per_run > 0:
            seed = [int(self.seed), 0x7A15E7, int(round(float(speed_kmh) * 1000))]
            run = run.with_scatter(self.trainset_scatter_per_run, seed=seed)
        if self.payload_kg is not None:
            run = run.with_payload(self.run_payload_kg(train, speed_kmh))
        return run

    def to_dict(self) -> dict:
        d = asdict(self)
        if not self.trainset_scatter_per_run:     # appears only when used, as payload_kg
            del d["trainset_scatter_per_run"]
        if not self.accelerates:          # appears only when used, as payload_kg
            del d["acceleration_m_s2"]
        elif isinstance(self.acceleration_m_s2, tuple):
            d["acceleration_m_s2"] = list(self.acceleration_m_s2)
        if self.payload_kg is None:      # appears only when used, so a record of today's settings is unchanged
            del d["payload_kg"]
        else:
            d["payload_kg"] = list(self.payload_kg)
        d["irregularity"] = None if self.irregularity is None else self.irregularity.to_dict()
        d["channels"] = list(self.channels)
        d["bridge_points"] = list(self.bridge_points)
        return d


def _acceleration(value):
    """``acceleration_m_s2`` as a float, or a tuple of floats (one per speed); ParameterError unless finite."""
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise ParameterError(f"acceleration_m_s2={_show(value)} must be a finite acceleration in m/s² (negative "
                             "when braking), or one per speed")
    if np.ndim(value) == 0:
        if not _finite(value):
            raise ParameterError(f"acceleration_m_s2={_show(value)} must be a finite acceleration in m/s² "
                                 "(negative when braking; 0 for a constant speed)")
        return float(value)
    try:
        values = tuple(float(x) for x in np.asarray(value, dtype=float).ravel())
    except (TypeError, ValueError):
        values = ()
    if np.ndim(value) != 1 or not values or not all(np.isfinite(values)):
        raise ParameterError(f"acceleration_m_s2={_show(value)} must be one finite acceleration in m/s² or a list "
                             "of them, one per speed")
    return values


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
