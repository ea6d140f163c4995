"""Identify the bridge frequency from bogie accelerations of one or more crossings.

Methods
-------
``cross-run-model`` (default) and ``cross-run-spectrum`` use what a campaign
holds beyond one crossing: every run rides the same track over the same
bridge.  :func:`ishm.crossrun.cancel_track` refines each run's speed and
position frame from the data (GPS metadata are metres off), forms the train
mean of all bogie channels aligned by axle position, and predicts each run's
train mean from the other runs' by a filter in position fitted off the
bridge.  The residual is what differs between runs — on the bridge, the
bridge's speed-dependent response; off it, the floor (wheel roughness,
noise), measured in a held-out control window.  A run is evidence if its
residual power on the bridge exceeds the control window's (F test at
:data:`CROSS_RUN_LEVEL`); at least three evidence runs are needed.

* ``cross-run-model``: :func:`ishm.bridgefit.fit_bridge` fits a bridge
  (first mode under the train's axles as moving forces, their weight and
  their dynamic loads as the bogies measure them, seen through a smooth
  vehicle transmissibility fitted alongside and through the same
  cancellation) to all runs' residuals, every run counting equally; the
  frequency with the least misfit is the estimate.  It must explain the
  residuals distinctly better than any candidate more than 10 % away, with
  the bridge at its fitted place or anywhere the GPS error allows (F test
  at :data:`DISTINCT_LEVEL`); the uncertainty combines the jackknife over
  runs with the precision of the misfit's curvature, with the doubt of the
  bridge's place (the frequencies a bridge anywhere the GPS error allows fits
  as well, :attr:`ishm.bridgefit.BridgeFit.place_rel_std`), and with half the
  difference to the plain least-squares estimate (runs weighted by their
  residual power) when that fit significantly prefers its own (the strongest
  runs telling another story than the rest).  Given the masses (the unsprung
  mass per axle and the bridge's mass per length, or the train's model for
  its apparent mass, with the bridge's mass), the fit is repeated with the
  axles as moving masses for the unloaded frequency; with the bridge weighed
  from its response, too where the loaded frequency changes by more than
  :data:`CORRECTION_SPREAD` over the passage, and elsewhere the loaded answer
  is corrected by the train's mean added mass.
* ``cross-run-spectrum``: the peak of the sum of the evidence runs'
  residual power spectra on the bridge; jackknife over runs.

Either refuses when the uncertainty exceeds ``max_rel_uncertainty`` of the
estimate; the refused estimate stays in the result as the *candidate*.

``aligned-residual`` and ``spectral-consensus`` work run by run (kept for
comparison; see :func:`_run_curve_aligned`, :func:`_run_curve_spectral`):
the first removes what all bogies of a run meet at the same place, the
second contrasts each bogie's on-bridge power with its approach power;
both combine per-run peaks by consensus (the largest cluster within one
window resolution, with tests for chance agreement, lines moving with
speed, scatter and presence off the bridge).

Measured accuracy: ``benchmarks/identify_accuracy.py`` (see the README).

The bogies see the **loaded** bridge while the train is on the span (the
train's mass lowers its frequency by a few per cent; reference 004
identified 4.38 Hz against 4.52 Hz measured unloaded).  The unloaded n1
needs the ratio of the train's to the bridge's modal mass, which the bogie
data alone do not give (fitted as a free parameter, the misfit on long spans
does not change with it): the train's model (by default the one the
crossings describe, :data:`FROM_CROSSINGS`) or the unsprung mass per axle,
with the bridge's mass per length given or, with the train's model, weighed:
the level of the bridge's fitted response to the train's weight, against
what the train's suspension passes from rail to bogie, gives its modal mass
(:func:`_weighed_moving_mass`).  With them the answer is the unloaded n1 and
the loaded one is kept beside it; without, the answer is the loaded frequency
(``Identification.refers_to`` says which).

Search band: by default the EN 1991-2 (Fig. 6.10) band of first bending
frequencies for the span, widened by a factor 1.25 on both sides; a
``band_hz`` given by the user replaces it.
"""

from __future__ import annotations

import dataclasses
import json
import numbers
from dataclasses import dataclass, field

import numpy as np
from scipy.special import fdtrc          # F distribution's survival function (scipy.stats is slow to import)

from ishm.crossing import Crossing
from ishm.errors import IshmError, ParameterError
from ishm.loading import ASSUMES as _LOADING_ASSUMES
from ishm.loading import ASSUMES_MODEL as _LOADING_ASSUMES_MODEL
from ishm.spectral import fourier, peak_frequency
from ishm.speeds import speed_report
from ishm.windows import approach_window, bogie_window

__all__ = ["identify", "Identification", "en1991_frequency_band", "METHODS", "FROM_CROSSINGS", "LOADED", "UNLOADED"]

FORMAT_VERSION = 2         # 2: frequency_hz is the unloaded n1 when the masses are at hand; "loaded" added
#: Level of the test that a run shows bridge-induced power at all (aligned-residual).
SIGNIFICANCE = 0.01
#: Level of the per-run test that the cross-run residual on the bridge exceeds its control floor.
CROSS_RUN_LEVEL = 1e-3
METHODS = ("cross-run-model", "cross-run-spectrum", "aligned-residual", "spectral-consensus")
DEFAULT_METHOD = "cross-run-model"
#: Level of the test that the best bridge model explains the residuals better than any other >10 % away.
DISTINCT_LEVEL = 0.05
#: How the unloaded estimate is made: the bridge model with the axles as moving masses too
#: (cross-run-model; with the bridge weighed, where the loaded frequency moves over the passage or the
#: loaded fit refused), or the loaded answer corrected by the axles' mean added mass (the other methods,
#: and a weighed bridge's loaded frequency that stays put).
MOVING_MASS, MASS_CORRECTION = "moving-mass fit", "added-mass correction"
#: With the bridge weighed: below this spread of the loaded frequency over the passage (1σ, relative;
#: :func:`ishm.loading.loaded_frequency_spread`) the unloaded estimate is the loaded answer corrected by
#: the train's mean added mass, above it the moving-mass fit, which models the change and costs more
#: than the loaded fit (the README gives the figures, measured on the benchmark).
CORRECTION_SPREAD = 0.01
#: What ``Identification.frequency_hz`` is: the loaded frequency (no masses for the unloaded estimate) ...
LOADED = "loaded bridge frequency seen by the bogies while the train is on the span"
#: ... or the unloaded n1, when the masses are at hand (given, or the train's model with the bridge weighed).
UNLOADED = "unloaded first bending frequency n1: the train's added mass taken out"
#: ``identify(train_model=FROM_CROSSINGS)`` (the default): the train's model from the crossings' metadata.
FROM_CROSSINGS = "from-crossings"
#: Why there is no unloaded estimate when no masses were given (the default reason).
NO_MASSES = ("give the train's model (or the unsprung mass per axle with the bridge's mass per length) for an "
             "unloaded estimate")
#: Why the added-mass correction made no unloaded estimate.
NO_LOADED = "no loaded frequency was identified"
#: Where the unloaded estimate's bridge mass came from when it was not given.
WEIGHED = "weighed: the level of the fitted bridge response against the train model's transmissibility"
#: The same where the loaded fit refused and the moving-mass fit weighed the bridge itself.
WEIGHED_BY_FIT = ("weighed: the level of the moving-mass fit's own bridge response against the train model's "
                  "transmissibility, refitted until the mass it gives is the mass it was fitted with (or swings "
                  "within the weighing's own model uncertainty)")
#: The moving-mass fit's own weighing has settled when the mass its level gives is within this relative
#: difference of the mass it was fitted with (small against :data:`ishm.loading.WEIGHING_MODEL_STD`).
SELF_WEIGHING_TOL = 0.02
#: The moving-mass fits its own weighing may take to settle.
SELF_WEIGHING_FITS = 4
#: The two run weightings of the bridge fit differ when their estimates are this many combined jackknife
#: standard errors apart.
WEIGHTING_SIGMAS = 2.0
#: Runs an estimate's jackknife must have for the estimate to be answered.  With 3 the jackknife's
#: standard error has 2 degrees of freedom (it falls below a third of the truth one time in ten), and
#: each run's dynamic-load stand-in comes from the 2 others: on campaigns made of the first 3 runs of
#: the benchmark's seeds 1 and 2, 3 of 44 loaded answers were off by more than 5 % of the loaded
#: frequency, stated 0.2-2.2 % (of the first 4 runs, 1 of 58).  Fewer are refused, the candidate kept.
MIN_JACKKNIFE_RUNS = 4


def en1991_frequency_band(span_m: float) -> tuple:
    """Limits of the first bending frequency n0 of EN 1991-2 Fig. 6.10, Hz.

    Upper: 94.76·L^−0.748; lower: 80/L for 4 m ≤ L ≤ 20 m, 23.58·L^−0.592 for
    20 m < L ≤ 100 m.  Outside 4–100 m the formulas are extrapolated.
    """
    L = float(span_m)
    if not L > 0:
        raise ParameterError(f"span_m={span_m!r} must be > 0 m")
    upper = 94.76 * L**-0.748
    lower = 80.0 / L if L <= 20.0 else 23.58 * L**-0.592
    return lower, upper


@dataclass(frozen=True)
class BogieEvidence:
    file: str
    speed_kmh: float
    bogie: int
    channels: tuple
    window_s: tuple
    approach_s: tuple | None
    peak_hz: float
    resolution_hz: float

    def to_dict(self) -> dict:
        return {"bogie": self.bogie, "channels": list(self.channels), "window_s": list(self.window_s),
                "approach_window_s": None if self.approach_s is None else list(self.approach_s),
                "peak_hz": self.peak_hz, "resolution_hz": self.resolution_hz}


@dataclass(frozen=True)
class RunEvidence:
    file: str
    speed_kmh: float
    peak_hz: float | None
    peak_ratio: float | None
    consistent: bool
    near_excitation: bool
    bogies: tuple
    speed_flags: dict
    note: str | None = None
    details: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        out = {"file": self.file, "speed_kmh": self.speed_kmh, "peak_hz": self.peak_hz,
               "peak_to_median": self.peak_ratio, "consistent": self.consistent,
               "near_excitation_line": self.near_excitation, "speed_flags": self.speed_flags,
               "note": self.note, "bogies": [b.to_dict() for b in self.bogies]}
        if self.details:
            out["details"] = self.details
        return out


@dataclass(frozen=True)
class Identification:
    """Result of :func:`identify`; ``frequency_hz`` is None when the evidence is insufficient."""

    frequency_hz: float | None
    uncertainty_hz: float | None
    reason: str | None
    method: str
    band_hz: tuple
    runs: tuple
    n_evidence: int
    n_consistent: int
    spectrum_f_hz: np.ndarray = field(repr=False, default=None)
    spectrum: np.ndarray = field(repr=False, default=None)
    refers_to: str = LOADED
    candidate_hz: float | None = None
    candidate_uncertainty_hz: float | None = None
    unloaded_hz: float | None = None
    unloaded_uncertainty_hz: float | None = None
    added_mass_ratio: float | None = None
    loaded_frequency_spread: float | None = None
    unloaded_method: str | None = None
    unloaded_reason: str | None = NO_MASSES
    #: What carries the train's mass in the unloaded estimate: "wheelsets" (the unsprung mass per axle) or
    #: "train model <name>" (its apparent mass through the suspension; "... from the crossings" when the
    #: crossings' own description was used).
    unloaded_mass_model: str | None = None
    #: The relative standard uncertainty of the masses' ratio that the unloaded uncertainty includes (0: none).
    mass_uncertainty: float = 0.0
    #: The bridge's mass per length (kg/m) the unloaded estimate used: given, or weighed from the level of the
    #: bridge's fitted response to the train's weight (:func:`ishm.loading.modal_mass_from_response`), by the
    #: loaded fit (``bridge_mass_from`` :data:`WEIGHED`) or, where it refused, by the moving-mass fit
    #: (:data:`WEIGHED_BY_FIT`).
    bridge_mass_kg_m: float | None = None
    bridge_mass_from: str | None = None
    #: The weighed mass's relative standard uncertainty (1σ; part of ``mass_uncertainty``).
    bridge_mass_rel_uncertainty: float | None = None
    #: When ``frequency_hz`` is the unloaded n1 (``refers_to`` is :data:`UNLOADED`): the loaded answer, its
    #: uncertainty, why it was refused and the refused candidate (Hz); None when ``frequency_hz`` is the
    #: loaded answer itself (:attr:`loaded` gives it either way).
    loaded_hz: float | None = None
    loaded_uncertainty_hz: float | None = None
    loaded_reason: str | None = None
    loaded_candidate_hz: float | None = None
    loaded_candidate_uncertainty_hz: float | None = None
    #: A refused moving-mass estimate and its uncertainty (Hz): the answer's candidate when the answer is the
    #: unloaded n1.
    unloaded_candidate_hz: float | None = None
    unloaded_candidate_uncertainty_hz: float | None = None

    @property
    def loaded(self) -> dict:
        """The loaded answer, whichever frequency ``frequency_hz`` is: ``{"frequency_hz",
        "uncertainty_hz", "reason", "candidate_hz", "candidate_uncertainty_hz"}`` (Hz)."""
        if self.refers_to != UNLOADED:
            return {"frequency_hz": self.frequency_hz, "uncertainty_hz": self.uncertainty_hz, "reason": self.reason,
                    "candidate_hz": self.candidate_hz, "candidate_uncertainty_hz": self.candidate_uncertainty_hz}
        return {"frequency_hz": self.loaded_hz, "uncertainty_hz": self.loaded_uncertainty_hz,
                "reason": self.loaded_reason, "candidate_hz": self.loaded_candidate_hz,
                "candidate_uncertainty_hz": self.loaded_candidate_uncertainty_hz}

    def to_dict(self) -> dict:
        loaded = self.loaded
        return _json_safe({
            "format": "ishm-identification",
            "version": FORMAT_VERSION,
            "frequency_hz": self.frequency_hz,
            "uncertainty_hz": self.uncertainty_hz,
            "reason": self.reason,
            "refers_to": self.refers_to,
            "method": self.method,
            "search_band_hz": list(self.band_hz),
            "evidence": {"independent": self.n_evidence, "consistent": self.n_consistent},
            "candidate": _candidate(self.frequency_hz, self.candidate_hz, self.candidate_uncertainty_hz),
            "loaded": {"frequency_hz": loaded["frequency_hz"], "uncertainty_hz": loaded["uncertainty_hz"],
                       "reason": loaded["reason"], "refers_to": LOADED,
                       "candidate": _candidate(loaded["frequency_hz"], loaded["candidate_hz"],
                                               loaded["candidate_uncertainty_hz"])},
            "unloaded": {"frequency_hz": self.unloaded_hz, "uncertainty_hz": self.unloaded_uncertainty_hz,
                         "method": self.unloaded_method,
                         "added_mass_ratio": self.added_mass_ratio,
                         "loaded_frequency_spread": self.loaded_frequency_spread,
                         "mass_model": self.unloaded_mass_model,
                         "mass_uncertainty": self.mass_uncertainty,
                         "bridge_mass_kg_m": self.bridge_mass_kg_m,
                         "bridge_mass_from": self.bridge_mass_from,
                         "bridge_mass_rel_uncertainty": self.bridge_mass_rel_uncertainty,
                         "assumes": (None if self.unloaded_hz is None else
                                     _LOADING_ASSUMES if self.unloaded_mass_model == "wheelsets" else
                                     _LOADING_ASSUMES_MODEL),
                         "reason": self.unloaded_reason},
            "runs": [r.to_dict() for r in self.runs],
        })

    def summary(self) -> str:
        lines = []
        if self.frequency_hz is None:
            lines.append(f"bridge frequency: not identified — {self.reason}")
            if self.candidate_hz is not None:
                lines.append(f"  (refused candidate: {self.candidate_hz:.3f} ± "
                             f"{self.candidate_uncertainty_hz:.3f} Hz, {self.refers_to})")
        else:
            support = (f"{self.n_evidence} of {len(self.runs)} runs with a significant bridge-induced residual"
                       if self.method.startswith("cross-run")
                       else f"{self.n_consistent} of {self.n_evidence} pieces of evidence agree")
            lines.append(f"bridge frequency: {self.frequency_hz:.3f} ± {self.uncertainty_hz:.3f} Hz "
                         f"({self.refers_to}; method {self.method}, {support})")
        if self.refers_to == UNLOADED:
            loaded = self.loaded
            if loaded["frequency_hz"] is not None:
                lines.append(f"loaded: {loaded['frequency_hz']:.3f} ± {loaded['uncertainty_hz']:.3f} Hz ({LOADED})")
            elif not (self.reason or "").startswith(str(loaded["reason"])):
                lines.append(f"loaded: not identified — {loaded['reason']}" + (
                    "" if loaded["candidate_hz"] is None else
                    f" (refused candidate {loaded['candidate_hz']:.3f} ± {loaded['candidate_uncertainty_hz']:.3f} Hz)"))
        if self.unloaded_hz is not None:
            what = "unloaded by" if self.refers_to == UNLOADED else (
                f"unloaded estimate: {self.unloaded_hz:.3f} ± {self.unloaded_uncertainty_hz:.3f} Hz (")
            lines.append(f"{what}{'' if self.refers_to != UNLOADED else ' the'} {self.unloaded_method}"
                         + ("" if self.unloaded_mass_model in (None, "wheelsets") else f" with the {self.unloaded_mass_model}")
                         + f"; the {'wheelsets add' if self.unloaded_mass_model == 'wheelsets' else 'train adds'} "
                         f"{100 * self.added_mass_ratio:.1f} % of the "
                         "modal mass on average and the loaded "
                         f"frequency changes by {100 * self.loaded_frequency_spread:.1f} % (1σ) over the passage; "
                         + ("the masses' own uncertainty is not included" if not self.mass_uncertainty else
                            f"with the masses' ratio known to ±{100 * self.mass_uncertainty:.3g} % (1σ)")
                         + ("" if self.refers_to == UNLOADED else ")"))
        elif ((self.added_mass_ratio is not None or self.unloaded_mass_model is not None
               or self.unloaded_reason not in (None, NO_MASSES))
              and str(self.unloaded_reason) not in (self.reason or "")):
            lines.append(f"unloaded estimate: none ({self.unloaded_reason})")
        if self.bridge_mass_from in (WEIGHED, WEIGHED_BY_FIT):
            by = "" if self.bridge_mass_from == WEIGHED else " in the moving-mass fit (the loaded fit refused)"
            lines.append(f"  the bridge weighed from its response to the train's weight{by}: "
                         f"{self.bridge_mass_kg_m:.0f} kg/m ± {100 * self.bridge_mass_rel_uncertainty:.0f} % (1σ)")
        lines.append(f"search band {self.band_hz[0]:.2f}-{self.band_hz[1]:.2f} Hz")
        for r in self.runs:
            pk = "—" if r.peak_hz is None else f"{r.peak_hz:.2f} Hz"      # cross-run: the residual's own peak
            flags = [k.replace("_", " ") for k in ("near_resonance", "near_cancellation") if r.speed_flags.get(k)]
            extra = [] if r.consistent else ["not consistent"]
            if r.near_excitation:
                extra.append("on an excitation line")
            if r.note:
                extra.append(r.note)
            elif "on_to_control_power" in r.details:
                extra.append(f"bridge/control residual power {r.details['on_to_control_power']:.0f}")
            label = "residual peak" if self.method.startswith("cross-run") else "peak"
            lines.append(f"  {r.speed_kmh:6.1f} km/h  {label} {pk:>9}  {', '.join(flags + extra)}  [{r.file}]")
        return "\n".join(lines)


def _candidate(f_hz, candidate_hz, candidate_uncertainty_hz):
    """The JSON ``candidate`` of an answer: the refused estimate (Hz) when there is one and no answer."""
    if candidate_hz is None or f_hz is not None:
        return None
    return {"frequency_hz": candidate_hz, "uncertainty_hz": candidate_uncertainty_hz}


def _json_safe(obj):
    """``obj`` with every NaN or infinite float replaced by None (JSON has no NaN)."""
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    return obj


def _bogie_channels(c: Crossing) -> dict:
    out = {}
    for ch in c.channels:
        if ch.body == "bogie" and ch.quantity == "acceleration" and ch.index is not None:
            out.setdefault(int(ch.index), []).append(ch.name)
    return out


def _summed_power(segments, fs: float, nfft: int, f_grid: np.ndarray) -> np.ndarray:
    """Sum of the Hann-windowed power spectra of ``segments``, on ``f_grid``."""
    total = np.zeros_like(f_grid)
    for x in segments:
        f, X = fourier(x, fs, window="hann", nfft=nfft, detrend="constant")
        total += np.interp(f_grid, f, np.abs(X) ** 2)
    return total


def identify(crossings, *, band_hz=None, resolution_hz: float = 0.05, method: str = DEFAULT_METHOD,
             files=None, max_chance: float = 0.05, max_spread: float = 0.5,
             max_rel_uncertainty: float = 0.025, unsprung_mass_kg: float | None = None,
             bridge_mass_kg_m: float | None = None, train_model=FROM_CROSSINGS,
             mass_uncertainty: float = 0.0) -> Identification:
    """Identify the bridge frequency from bogie channels of crossings of one bridge.

    The answer, ``frequency_hz``, is the bridge's unloaded first bending frequency n1 when the
    masses for it are at hand: the train's model (by default the one the crossings describe) or
    the unsprung mass per axle, with the bridge's mass per length given or (``cross-run-model``,
    the train's model) weighed from its response.  Otherwise it is the loaded frequency the
    bogies see.  ``refers_to`` says which (:data:`UNLOADED`, :data:`LOADED`);
    :attr:`Identification.loaded` gives the loaded answer either way.

    Parameters
    ----------
    crossings : sequence of Crossing
        Crossings of the same bridge, with speed, entry time, span and train
        geometry, and at least one bogie acceleration channel.
    band_hz : (float, float) or None
        Search band, Hz (default: EN 1991-2 band for the span, widened ×1.25).
    resolution_hz : float
        Frequency grid spacing after zero padding, Hz.
    method : str
        One of :data:`METHODS`.
    files : sequence of str or None
        Names to report per crossing (default: "run 1", "run 2", …).
    max_chance, max_spread : float
        Refusal thresholds: the largest accepted probability that the
        agreement of the estimates is chance (:func:`_chance_agreement`), and
        the largest standard deviation of the agreeing estimates as a fraction
        of the window resolution 1/T (aligned-residual, spectral-consensus).
    max_rel_uncertainty : float
        cross-run: the largest accepted uncertainty as a fraction of the
        frequency; a larger one is reported as a refusal with the estimate in
        the reason.  For the moving-mass unloaded estimate only its evidence
        (the fit's own uncertainty, half the load models' difference and half
        its difference from the loaded answer corrected) is held against it:
        the loaded frequency's spread
        over the passage and the masses' uncertainty widen the stated
        uncertainty, which may then exceed it (see :func:`_with_unloaded`).
    unsprung_mass_kg, bridge_mass_kg_m : float or None
        Both or neither (or the bridge's mass with ``train_model``): the unsprung
        mass per axle (a wheelset with what moves with it, kg) and the bridge's
        mass per length (kg/m).  With them the answer is the unloaded n1 (the
        loaded one kept beside it): cross-run-model fits the bridge model again
        with the axles as moving masses (:func:`ishm.bridgefit.fit_bridge`), the
        other methods correct their loaded answer by the wheelsets' mean added
        mass (:mod:`ishm.loading`).
    train_model : str, path, mapping, sim.Train, FROM_CROSSINGS or None
        Instead of ``unsprung_mass_kg``: the model of the train that made the
        crossings (a preset name, a train TOML file, a train description in
        the train-file schema or a :class:`sim.train.Train`).  By default
        (:data:`FROM_CROSSINGS`) the crossings' own: the description their train
        geometry carries (``TrainGeometry.model``: ``ishm simulate`` writes the
        train's nominal design, and a column map's ``train`` or ``train_file``
        gives the file's), when every crossing carries the same one and
        ``unsprung_mass_kg`` is not given; without one (or with one that is no
        full model: a geometry alone) there is no unloaded estimate, and
        ``unloaded_reason`` says why.  With a model the axles carry the train's
        apparent mass where the loaded bridge vibrates
        (:func:`ishm.loading.apparent_mass`): the wheelsets and the share of the
        bogie frames and car bodies that their suspension passes on at that
        frequency.  Without ``bridge_mass_kg_m`` (cross-run-model only) the
        bridge is weighed from the level of its fitted response to the train's
        weight: the loaded fit's where it answered, else the moving-mass fit's
        own, refitted until the mass settles or swings within the weighing's own uncertainty
        (:func:`_weighed_moving_mass`;
        ``Identification.bridge_mass_kg_m`` and ``bridge_mass_from``, its
        relative uncertainty joining ``mass_uncertainty``).  ``None``: no
        model (the loaded answer, unless ``unsprung_mass_kg`` is given).
    mass_uncertainty : float
        With the masses: the relative standard uncertainty (1σ) of the ratio
        of the train's mass to the bridge's (0.1: the bridge's mass per length
        known to 10 %).  The unloaded frequency scales with sqrt(1 + r), so it
        adds (f/2)·r/(1 + r)·mass_uncertainty to the unloaded estimate's
        uncertainty, r the mean added-mass ratio.  0 (default): the masses are
        taken as exact, and the summary says so.  With a weighed bridge (the train's model
        alone) its own uncertainty is always added, and ``mass_uncertainty`` is an extra one of
        the ratio (e.g. of the train model's masses against its suspension; the train's overall
        mass cancels, as the weighing scales with the axle load).
    """
    return _headline(_identify_masses(crossings, band_hz=band_hz, resolution_hz=resolution_hz, method=method,
                                      files=files, max_chance=max_chance, max_spread=max_spread,
                                      max_rel_uncertainty=max_rel_uncertainty, unsprung_mass_kg=unsprung_mass_kg,
                                      bridge_mass_kg_m=bridge_mass_kg_m, train_model=train_model,
                                      mass_uncertainty=mass_uncertainty))


def _identify_masses(crossings, *, band_hz, resolution_hz, method, files, max_chance, max_spread,
                     max_rel_uncertainty, unsprung_mass_kg, bridge_mass_kg_m, train_model,
                     mass_uncertainty) -> Identification:
    """:func:`identify` with the loaded answer as ``frequency_hz`` and the unloaded estimate beside it."""
    if not (isinstance(mass_uncertainty, numbers.Real) and not isinstance(mass_uncertainty, bool)
            and 0.0 <= mass_uncertainty < 1.0):
        raise ParameterError(f"mass_uncertainty={mass_uncertainty!r} must be a fraction in [0, 1) (0.1 = 10 %)")
    crossings = list(crossings)
    no_model_why, from_crossings = None, False
    if isinstance(train_model, str) and train_model == FROM_CROSSINGS:
        train_model, no_model_why = (None, None) if unsprung_mass_kg is not None else _crossings_model(crossings)
        from_crossings = train_model is not None
        if from_crossings:
            from ishm.loading import vehicle_model

            try:
                train_model = vehicle_model(train_model)
            except ParameterError as exc:       # e.g. a column map's train file that gives the geometry alone
                train_model, from_crossings = None, False
                no_model_why = f"the crossings' train description is no full model of the train ({exc})"
    if mass_uncertainty and unsprung_mass_kg is None and train_model is None:
        raise ParameterError("mass_uncertainty is the uncertainty of the masses of the unloaded estimate: give the "
                             "masses too (the train's model, or the unsprung mass with the bridge's mass per length)"
                             + (f" ({no_model_why})" if no_model_why else ""))
    if unsprung_mass_kg is not None and train_model is not None:
        raise ParameterError("give the unsprung mass per axle or the train's model for the unloaded estimate, not both")
    if unsprung_mass_kg is None and train_model is None and bridge_mass_kg_m is not None:
        raise ParameterError("the bridge's mass per length (kg/m) is for the unloaded estimate: give the unsprung mass "
                             "per axle (kg) or the train's model with it"
                             + (f" ({no_model_why})" if no_model_why else ""))
    if unsprung_mass_kg is not None and bridge_mass_kg_m is None:
        raise ParameterError("the unloaded estimate with the unsprung mass per axle (kg) needs the bridge's mass per "
                             "length (kg/m) too; give both, or the train's model instead (the bridge is then weighed "
                             "from its response)")
    if bridge_mass_kg_m is not None:
        masses = []
        for name, value in ((("unsprung_mass_kg", unsprung_mass_kg),) if train_model is None else ()) + (
                ("bridge_mass_kg_m", bridge_mass_kg_m),):
            try:
                v = float(value) if not isinstance(value, bool) else float("nan")
            except (TypeError, ValueError):
                v = float("nan")
            if not (np.isfinite(v) and v > 0):
                raise ParameterError(f"{name}={value!r} must be a positive mass (kg, kg/m)")
            masses.append(v)
        bridge_mass_kg_m = masses[-1]
        if train_model is None:
            unsprung_mass_kg = masses[0]
    axle_mass, mass_model, mass_source = None, None, None
    if train_model is not None:
        from ishm.loading import axle_apparent_mass, vehicle_model

        model = vehicle_model(train_model)
        by_layout = {}
        axle_mass = []
        for i, c in enumerate(crossings):
            if c.train is None:
                name = files[i] if files is not None else f"run {i + 1}"
                raise ParameterError(f"{name}: no train geometry, so the train model's axles cannot be placed; give "
                                     "the train in its metadata or column map")
            key = (c.train.axle_distances_m.tobytes(), c.train.axle_bogies)
            if key not in by_layout:
                by_layout[key] = axle_apparent_mass(model, c.train)
            axle_mass.append(by_layout[key])
        mass_model, mass_source = f"train model {model.name}" + (" from the crossings" if from_crossings else ""), model
    elif unsprung_mass_kg is not None:
        axle_mass, mass_model = unsprung_mass_kg, "wheelsets"
    result = _identify(crossings, band_hz=band_hz, resolution_hz=resolution_hz, method=method, files=files,
                       max_chance=max_chance, max_spread=max_spread, max_rel_uncertainty=max_rel_uncertainty,
                       masses=None if axle_mass is None else (axle_mass, bridge_mass_kg_m, mass_source))
    if axle_mass is None:
        return result if no_model_why is None else dataclasses.replace(
            result, unloaded_reason=f"{no_model_why}; {NO_MASSES}")
    if bridge_mass_kg_m is not None:
        result = dataclasses.replace(result, bridge_mass_kg_m=bridge_mass_kg_m, bridge_mass_from="given")
    elif result.bridge_mass_kg_m is None:            # not weighed: the reason says why
        why = result.unloaded_reason
        if why == NO_MASSES:                           # no bridge fit was made
            why = ("the bridge's mass per length was not given, and without a bridge fit it was not weighed"
                   + (f": {result.reason}" if result.reason else ""))
        return dataclasses.replace(result, unloaded_mass_model=mass_model, unloaded_hz=None,
                                   unloaded_uncertainty_hz=None, unloaded_reason=why,
                                   mass_uncertainty=float(mass_uncertainty))
    # the weighed mass's uncertainty joins the user's of the masses' ratio
    total = float(np.hypot(mass_uncertainty, result.bridge_mass_rel_uncertainty or 0.0))
    result = dataclasses.replace(result, unloaded_mass_model=mass_model, mass_uncertainty=total)
    return _with_unloaded(result, crossings, axle_mass, result.bridge_mass_kg_m, max_rel_uncertainty)


def _headline(result: Identification) -> Identification:
    """``result`` with the unloaded n1 as its answer (``frequency_hz``, ``refers_to`` :data:`UNLOADED`)
    when its masses were at hand — the bridge's mass given or weighed — and the loaded answer kept
    beside it; otherwise ``result`` as it is, the loaded answer (and why there is no unloaded one).

    The unloaded n1 is the bridge's own frequency, whatever train measured it, and the one a design
    or an earlier campaign states; the loaded one moves with the train's mass.  A refused unloaded
    estimate makes the answer null even where the loaded one stands: the reason says both."""
    if result.unloaded_mass_model is None or result.bridge_mass_kg_m is None:
        return result
    if result.unloaded_hz is not None:
        reason = None
    elif result.frequency_hz is None:
        reason = result.reason + (f"; and the unloaded estimate: {result.unloaded_reason}"
                                  if result.unloaded_reason and result.unloaded_reason != NO_LOADED else "")
    else:
        reason = (f"the loaded frequency {result.frequency_hz:.3f} ± {result.uncertainty_hz:.3f} Hz stands, but not "
                  f"the unloaded one: {result.unloaded_reason}")
    refused = result.unloaded_hz is None and result.unloaded_candidate_hz is not None
    return dataclasses.replace(
        result, frequency_hz=result.unloaded_hz, uncertainty_hz=result.unloaded_uncertainty_hz, reason=reason,
        refers_to=UNLOADED, candidate_hz=result.unloaded_candidate_hz if refused else None,
        candidate_uncertainty_hz=result.unloaded_candidate_uncertainty_hz if refused else None,
        loaded_hz=result.frequency_hz, loaded_uncertainty_hz=result.uncertainty_hz, loaded_reason=result.reason,
        loaded_candidate_hz=result.candidate_hz, loaded_candidate_uncertainty_hz=result.candidate_uncertainty_hz)


def _crossings_model(crossings) -> tuple:
    """The train description every crossing's geometry carries (``TrainGeometry.model``), or None with
    why not: ``(model, None)`` or ``(None, reason)``."""
    models = [None if c.train is None else c.train.model for c in crossings]
    if not models or any(m is None for m in models):
        missing = sum(m is None for m in models)
        return None, ("the crossings do not describe their train" if missing == len(models) else
                      f"{missing} of {len(models)} crossings do not describe their train")
    first = json.dumps(models[0], sort_keys=True)
    if any(json.dumps(m, sort_keys=True) != first for m in models[1:]):
        names = sorted({str(m.get("name")) for m in models})
        return None, f"the crossings describe different trains ({', '.join(names)})"
    return models[0], None


def _passage(crossings, axle_mass, bridge_mass_kg_m: float, f_hz: float) -> tuple:
    """Per crossing with an instrumented bogie, the added-mass ratio and the loaded frequency's spread
    over the passage (:func:`ishm.loading.added_mass_ratio`, :func:`ishm.loading.loaded_frequency_spread`)
    with the axles' mass ``axle_mass`` (kg per axle, or per crossing a function of frequency, Hz, taken
    at ``f_hz``) on a bridge of ``bridge_mass_kg_m`` (kg/m): two lists."""
    from ishm.loading import added_mass_ratio, loaded_frequency_spread

    ratios, spreads = [], []
    seen = {}                     # crossings of one layout, bogies, span and axle masses give the same pair
    for i, c in enumerate(crossings):
        firsts = []
        for b in _bogie_channels(c):
            try:
                axles = c.train.axles_of_bogie(b)
            except IshmError:
                continue
            if axles.size:
                firsts.append(float(c.train.axle_distances_m[axles[0]]))
        if firsts:
            fun = axle_mass[i] if isinstance(axle_mass, list) else None
            key = (c.train.axle_distances_m.tobytes(), tuple(firsts), c.span_m, id(fun))
            if key not in seen:
                mass = fun(f_hz) if fun is not None else axle_mass
                geometry = (c.train.axle_distances_m, firsts, c.span_m, mass, bridge_mass_kg_m)
                seen[key] = (added_mass_ratio(*geometry), loaded_frequency_spread(*geometry))
            ratios.append(seen[key][0])
            spreads.append(seen[key][1])
    return ratios, spreads


def _with_unloaded(result: Identification, crossings, axle_mass, bridge_mass_kg_m: float,
                   max_rel_uncertainty: float):
    """The result with the unloaded estimate attached.

    ``axle_mass`` is the unsprung mass per axle (kg) or, per crossing, a function of frequency
    (Hz) giving the axles' mass matrix (kg, the train's apparent mass): then the ratio is taken
    where the loaded bridge vibrates: at f_u/sqrt(1 + r) from the unloaded estimate f_u, or at the
    loaded answer (or the refused candidate) when there is none.
    The added-mass ratio of :mod:`ishm.loading` is computed for every crossing with its own train
    geometry and instrumented bogies, and averaged (runs of different trains or orientations each
    count).  With the moving-mass fit (cross-run-model) its estimate is the answer: the loaded
    answer corrected by that ratio is a second model of the same mass effect, and half their
    difference joins its uncertainty (near a bogie frequency the two part) when the
    loaded fit answered (a refused one's candidate can sit in another valley), with
    the loaded frequency's spread over the passage (the size of the mass effect the models
    describe) and the masses' own uncertainty (``result.mass_uncertainty``, relative, of their
    ratio: (f/2)·r/(1 + r) per unit).  Only the evidence — the fit's own uncertainty (with half the
    load models' difference, :func:`_model_dependence`) and the two mass models' difference — is held
    against ``max_rel_uncertainty``: the spread and the masses' doubt
    widen the answer's uncertainty without refusing it, as they do for the other methods, whose
    answer is the correction itself.
    """
    from ishm.loading import unloaded_frequency

    at_hz = next((f for f in (result.unloaded_hz, result.frequency_hz, result.candidate_hz) if f is not None), None)
    if isinstance(axle_mass, list) and at_hz is None:
        return dataclasses.replace(result, unloaded_hz=None, unloaded_uncertainty_hz=None,
                                   unloaded_reason="no frequency was identified at which to weigh the train's "
                                                   "apparent mass")

    ratios, spreads = _passage(crossings, axle_mass, bridge_mass_kg_m, at_hz)
    if ratios and isinstance(axle_mass, list) and result.unloaded_hz is not None:
        # the train's apparent mass where the loaded bridge vibrates: one fixed-point step from the unloaded f
        at_hz = at_hz / np.sqrt(1.0 + float(np.mean(ratios)))
        ratios, spreads = _passage(crossings, axle_mass, bridge_mass_kg_m, at_hz)
    if not ratios:
        return dataclasses.replace(result, unloaded_hz=None, unloaded_uncertainty_hz=None,
                                   unloaded_reason="no crossing has an instrumented bogie of its train "
                                                   "geometry: the added mass cannot be placed")
    ratio, spread = float(np.mean(ratios)), float(np.mean(spreads))
    scale = unloaded_frequency(1.0, ratio)
    # f_u ∝ sqrt(1 + r) and r ∝ the masses' ratio: its relative uncertainty ε moves f_u by (f_u/2)·r/(1 + r)·ε
    masses_rel = 0.5 * ratio / (1.0 + ratio) * result.mass_uncertainty
    result = dataclasses.replace(result, added_mass_ratio=ratio, loaded_frequency_spread=spread)
    if result.unloaded_method == MOVING_MASS:
        f_u, unc_u = result.unloaded_hz, result.unloaded_uncertainty_hz
        if f_u is None or result.unloaded_reason is not None:
            return dataclasses.replace(result, unloaded_hz=None, unloaded_uncertainty_hz=None,
                                       unloaded_candidate_hz=f_u, unloaded_candidate_uncertainty_hz=unc_u,
                                       unloaded_reason=f"the moving-mass fit: {result.unloaded_reason}")
        # the loaded answer corrected is a second model of the mass effect; a refused loaded fit is no
        # such model (its candidate may sit in another valley, at another place) and the moving-mass
        # fit stands on its own tests and on the masses' own evidence (:func:`_masses_decide`)
        if result.frequency_hz is None:
            models, second = 0.0, "the loaded fit refused, so there is no second model"
        else:
            corrected = result.frequency_hz * scale
            models = (f_u - corrected) / 2.0
            whose = "train's" if isinstance(axle_mass, list) else "wheelsets'"
            second = f"the loaded answer corrected by the {whose} added mass gives {corrected:.2f} Hz"
        # the evidence: the fit's own uncertainty (with the load-model term) and the two mass models'
        # disagreement.  Too much of it is
        # a refusal, as for the loaded answer
        evidence = float(np.hypot(unc_u, models))
        if evidence > max_rel_uncertainty * f_u:
            with_second = (f" with its second model of the mass effect: {second}" if result.frequency_hz is not None
                           else f" ({second})")
            reason = (f"the moving-mass fit's {f_u:.2f} ± {unc_u:.2f} Hz is uncertain by {evidence:.2f} Hz "
                      f"({100 * evidence / f_u:.1f} %, more than {100 * max_rel_uncertainty:g} %){with_second}")
            return dataclasses.replace(result, unloaded_hz=None, unloaded_uncertainty_hz=None, unloaded_reason=reason,
                                       unloaded_candidate_hz=f_u, unloaded_candidate_uncertainty_hz=evidence)
        # the correction's own doubts widen the answer but are not weak evidence (as with the other
        # methods' correction): the model of the mass effect (frozen positions, constant loads) is
        # uncertain by about the change of frequency it makes over the passage, and the masses by theirs
        unc = float(np.sqrt(evidence ** 2 + (spread * f_u) ** 2 + (masses_rel * f_u) ** 2))
        return dataclasses.replace(result, unloaded_uncertainty_hz=unc)
    if result.frequency_hz is None:
        return dataclasses.replace(result, unloaded_reason=NO_LOADED)
    # the loaded frequency's own change over the passage is the correction's model error
    unloaded = result.frequency_hz * scale
    uncertainty = float(np.sqrt((result.uncertainty_hz * scale) ** 2 + (spread * unloaded) ** 2
                                + (masses_rel * unloaded) ** 2))
    return dataclasses.replace(result, unloaded_hz=unloaded, unloaded_uncertainty_hz=uncertainty,
                               unloaded_method=MASS_CORRECTION, unloaded_reason=None)


def _identify(crossings, *, band_hz, resolution_hz, method, files, max_chance, max_spread,
              max_rel_uncertainty, masses=None) -> Identification:
    if method not in METHODS:
        raise ParameterError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    if not (np.isfinite(max_rel_uncertainty) and max_rel_uncertainty > 0):
        raise ParameterError(f"max_rel_uncertainty={max_rel_uncertainty!r} must be a positive fraction (0.025 = 2.5 %)")
    crossings = list(crossings)
    if not crossings:
        raise ParameterError("no crossing given: give at least one crossing file")
    files = list(files) if files is not None else [f"run {i + 1}" for i in range(len(crossings))]
    spans = {c.span_m for c in crossings}
    if None in spans:
        raise ParameterError("a crossing has no span: give span_m (m) in its metadata or column map")
    if max(spans) - min(spans) > 1e-6 * max(spans):
        raise ParameterError(f"crossings of different spans {sorted(spans)} m: identify one bridge at a time")
    span = crossings[0].span_m
    # each axle's unsprung mass (or each crossing's axle mass matrix) over the first mode's modal mass μL/2
    # (the moving-mass fit)
    if masses is None:
        axle_mass_ratio = None
    elif masses[1] is None:                       # the train's model without the bridge's mass: weigh it first
        axle_mass_ratio = _WeighFirst(masses[0], masses[2])
        if method != "cross-run-model":
            return dataclasses.replace(
                _identify(crossings, band_hz=band_hz, resolution_hz=resolution_hz, method=method, files=files,
                          max_chance=max_chance, max_spread=max_spread, max_rel_uncertainty=max_rel_uncertainty),
                unloaded_reason=f"the bridge's mass per length is needed: {method} does not weigh the bridge "
                                "(cross-run-model does, from its fitted response)")
    elif isinstance(masses[0], list):
        modal = masses[1] * span / 2.0
        axle_mass_ratio = _over_modal_mass(masses[0], modal)
    else:
        axle_mass_ratio = masses[0] / (masses[1] * span / 2.0)
    for c, name in zip(crossings, files):
        missing = [k for k in ("speed_kmh", "entry_time_s", "train") if getattr(c, k) is None]
        if missing:
            raise ParameterError(f"{name}: missing {', '.join(missing)}; the bogie windows need them")
        if not _bogie_channels(c):
            raise ParameterError(f"{name}: no bogie acceleration channel (a channel with body 'bogie' and an index)")
    if band_hz is None:
        lo, hi = en1991_frequency_band(span)
        band = (lo / 1.25, hi * 1.25)
    else:
        band = (float(band_hz[0]), float(band_hz[1]))
        if not (0 < band[0] < band[1]):
            raise ParameterError(f"band_hz={band_hz!r} must be (low, high) with 0 < low < high, Hz")
    fs_all = {c.fs_hz for c in crossings}
    fs_min = min(fs_all)
    if band[1] >= 0.5 * fs_min:
        raise ParameterError(f"the search band reaches {band[1]:.1f} Hz, above the Nyquist frequency "
                             f"{0.5 * fs_min:.1f} Hz of the slowest-sampled crossing")
    nfft_for = {fs: int(2 ** np.ceil(np.log2(fs / resolution_hz))) for fs in fs_all}
    f_grid = np.arange(0.0, band[1] * 1.2, resolution_hz)
    in_band = (f_grid >= band[0]) & (f_grid <= band[1])

    if method.startswith("cross-run"):
        return _identify_cross_run(crossings, files, span, band, resolution_hz, max_rel_uncertainty,
                                   estimator=method.split("-")[-1], axle_mass_ratio=axle_mass_ratio)
    run_curve_of = {"spectral-consensus": _run_curve_spectral, "aligned-residual": _run_curve_aligned}[method]
    run_spectra, runs_info, contrast = [], [], []
    for c, name in zip(crossings, files):
        groups = _bogie_channels(c)
        run_curve, evidence, notes, raw = run_curve_of(c, name, groups, f_grid, in_band, band,
                                                       max(nfft_for[c.fs_hz], 1))
        if run_curve is not None:
            run_spectra.append(run_curve)
        if raw is not None and np.sum(raw[1][in_band]) > 0:
            scale = np.sum(raw[1][in_band])
            contrast.append((raw[0] / scale, raw[1] / scale))
        runs_info.append((c, name, run_curve, tuple(evidence), "; ".join(notes) or None))

    empty = Identification(None, None, None, method, band, (), 0, 0, f_grid, None)
    if not run_spectra:
        return _with(empty, reason="no bogie window could be cut from any crossing",
                     runs=_runs(runs_info, None, span, band, f_grid))
    campaign = np.mean(run_spectra, axis=0)
    pk = _interior_peak(f_grid, campaign, band)
    if pk is None:
        return _with(empty, reason="the campaign spectrum has no peak inside the search band "
                                   f"{band[0]:.2f}-{band[1]:.2f} Hz", runs=_runs(runs_info, None, span, band, f_grid),
                     spectrum=campaign)
    f_hat = float(pk.frequency_hz)

    # independent evidence: one peak per run, or per bogie when there is a single run
    runs0 = _runs(runs_info, None, span, band, f_grid)
    usable = [r for r in runs0 if r.peak_hz is not None]
    if len(usable) >= 2 or method == "aligned-residual":
        # (aligned-residual yields one estimate per run: its bogies share it and are no evidence of their own)
        pieces = [(r.peak_hz, _resolution(r), r.speed_kmh) for r in usable]
    else:
        pieces = [(b.peak_hz, b.resolution_hz, r.speed_kmh) for r in usable for b in r.bogies]
    result = _with(empty, runs=runs0, n_evidence=len(pieces), spectrum=campaign)
    if len(pieces) < 2:
        return _with(result, reason=f"{len(pieces)} independent estimate(s); at least 2 are needed")
    # the estimate: the largest cluster of independent peaks (within one window resolution)
    peaks = np.array([p for p, _, _ in pieces])
    speeds = np.array([v for _, _, v in pieces])
    res = float(np.mean([r for _, r, _ in pieces]))
    counts = [(np.count_nonzero(np.abs(peaks - p) <= res), -np.std(peaks[np.abs(peaks - p) <= res]), p)
              for p in peaks]
    _, _, centre = max(counts)
    members = peaks[np.abs(peaks - centre) <= res]
    f_hat = float(np.mean(members))
    consistent = peaks[np.abs(peaks - f_hat) <= res]
    n_ev, n_ok = len(pieces), int(consistent.size)
    runs = _runs(runs_info, f_hat, span, band, f_grid)
    result = _with(result, runs=runs, n_consistent=n_ok)
    if n_ok < 2 or n_ok < 0.5 * n_ev:
        return _with(result, reason=f"only {n_ok} of {n_ev} independent estimates agree (within the "
                                    f"{res:.2f} Hz window resolution) near {f_hat:.2f} Hz")
    p_chance = _chance_agreement(n_ok, n_ev, res, band)
    if p_chance > max_chance:
        return _with(result, reason=f"{n_ok} of {n_ev} estimates agree near {f_hat:.2f} Hz, but peaks scattered "
                                    f"at random over the band would agree as well with probability "
                                    f"{p_chance:.2f} (> {max_chance:g})")
    moving = _moving_line(peaks[np.abs(peaks - f_hat) <= res], speeds[np.abs(peaks - f_hat) <= res], res)
    if moving:
        return _with(result, reason=f"the estimates that agree near {f_hat:.2f} Hz {moving}")
    spread = float(np.std(consistent, ddof=1))
    if spread > max_spread * res:
        return _with(result, reason=f"the agreeing estimates scatter by {spread:.2f} Hz, more than "
                                    f"{max_spread:g} of the {res:.2f} Hz window resolution")
    f_hat = float(np.mean(consistent))
    off_line = _present_off_bridge(contrast, f_grid, f_hat, res)
    if off_line:
        return _with(result, reason=off_line)
    unc = max(spread / np.sqrt(n_ok), 0.1 * res / np.sqrt(n_ok))
    return _with(result, frequency_hz=f_hat, uncertainty_hz=float(unc), runs=_runs(runs_info, f_hat, span,
                                                                                    band, f_grid))


def _present_off_bridge(contrast: list, f_grid: np.ndarray, f_hz: float, resolution_hz: float) -> str | None:
    """Why a line at ``f_hz`` may be the vehicle's own rather than the bridge's, or None.

    ``contrast`` holds per run the bogies' summed on-bridge and approach
    powers (each run scaled to unit approach power in the band).  A bridge
    line is stronger on the bridge than off it; a vehicle or track line is as
    strong on the approach.  With n runs the two powers near ``f_hz`` have
    about 2n degrees of freedom each (the bogies of one run see the same
    track and are not independent), so their ratio is tested against F(2n, 2n)
    at the 1 % level.
    """

    if not contrast:
        return "no approach window to tell the bridge from the vehicle's own lines"
    near = np.abs(f_grid - f_hz) <= 0.5 * resolution_hz
    on = float(sum(np.sum(p_on[near]) for p_on, _ in contrast))
    off = float(sum(np.sum(p_off[near]) for _, p_off in contrast))
    if off <= 0:
        return None
    ratio = on / off
    dof = 2 * len(contrast)
    p = float(fdtrc(dof, dof, ratio))
    if p > 0.01:
        return (f"the line near {f_hz:.2f} Hz is about as strong on the approach as on the bridge "
                f"(power ratio {ratio:.2f}, p = {p:.2f} over {len(contrast)} runs): it may be the vehicle's "
                "own or the track's, not the bridge's")
    return None


def _moving_line(peaks_hz: np.ndarray, speeds_kmh: np.ndarray, resolution_hz: float) -> str | None:
    """Why agreeing peaks cannot be told from a line that moves with speed (f = v/λ), or None.

    A bridge line stays put across speeds; a track or excitation line moves
    in proportion to speed.  The runs can tell the two apart only if such a
    line would have moved by more than the window resolution over their speed
    range, and then the peaks must fit a fixed frequency better than f ∝ v.
    """
    v = np.asarray(speeds_kmh, dtype=float)
    f = np.asarray(peaks_hz, dtype=float)
    if np.unique(v).size < 2:
        return "all come from one speed: a line moving with speed (f = v/λ) would look the same"
    f_mean = float(np.mean(f))
    shift = f_mean * (v.max() - v.min()) / v.mean()
    if shift <= resolution_hz:
        return (f"come from speeds {v.min():.0f}-{v.max():.0f} km/h, over which a line moving with speed "
                f"would shift by only {shift:.2f} Hz, less than the {resolution_hz:.2f} Hz resolution; "
                "add runs at more different speeds")
    fixed_rms = float(np.sqrt(np.mean((f - f_mean) ** 2)))
    k = float(np.sum(f * v) / np.sum(v * v))
    moving_rms = float(np.sqrt(np.mean((f - k * v) ** 2)))
    if moving_rms < fixed_rms:
        return (f"move with speed (f ∝ v fits with rms {moving_rms:.2f} Hz, a fixed line with {fixed_rms:.2f} Hz): "
                f"a track or excitation line of wavelength {1 / k / 3.6 * 1:.1f} m, not the bridge")
    return None


def _chance_agreement(n_ok: int, n: int, resolution_hz: float, band: tuple) -> float:
    """Probability that ``n_ok`` of ``n`` peaks fall within ±resolution of a common frequency by chance.

    Under the null hypothesis the ``n`` independent peaks are spread uniformly
    over the band of width W; one lands within ±r of a given frequency with
    p = 2r/W, and there are about W/(2r) distinct places for a cluster
    (Bonferroni).  Returns min(1, W/(2r) · P[Binomial(n, p) ≥ n_ok]).
    """
    from scipy.stats import binom

    width = band[1] - band[0]
    p = min(1.0, 2.0 * resolution_hz / width)
    places = max(1.0, width / (2.0 * resolution_hz))
    return float(min(1.0, places * binom.sf(n_ok - 1, n, p)))


def _normalised_excess(p_on, p_off, in_band):
    """On-bridge power in excess of the contrast power, negative part set to 0, unit area in band."""
    excess = np.clip(p_on - p_off, 0.0, None)
    area = excess[in_band].sum()
    return excess / area if area > 0 else None


def _run_curve_spectral(c, name, groups, f_grid, in_band, band, nfft):
    """spectral-consensus: every bogie's on-bridge power in excess of its approach power."""
    bogie_curves, evidence, notes = [], [], []
    sum_on = sum_off = 0.0
    n_contrast = 0
    for b, names in sorted(groups.items()):
        try:
            w = bogie_window(c, b)
        except ParameterError as exc:
            notes.append(str(exc))
            continue
        if not w.covered_by(c):
            notes.append(f"bogie {b}'s window is not inside the record")
            continue
        a = approach_window(c, b)
        has_app = a.covered_by(c)
        p_on = _summed_power([c.samples(nm)[w.indices(c)] for nm in names], c.fs_hz, nfft, f_grid)
        p_app = (_summed_power([c.samples(nm)[a.indices(c)] for nm in names], c.fs_hz, nfft, f_grid)
                 if has_app else 0.0)
        if has_app:
            sum_on, sum_off, n_contrast = sum_on + p_on, sum_off + p_app, n_contrast + 1
        curve = _normalised_excess(p_on, p_app, in_band)
        if curve is None:
            notes.append(f"bogie {b}: no excess power on the bridge in the band")
            continue
        pk = _interior_peak(f_grid, curve, band)
        if pk is None:
            notes.append(f"bogie {b}: no peak inside the band")
            continue
        evidence.append(BogieEvidence(name, c.speed_kmh, b, tuple(names), (w.start_s, w.end_s),
                                      (a.start_s, a.end_s) if has_app else None,
                                      float(pk.frequency_hz), 1.0 / w.duration_s))
        bogie_curves.append(curve)
    raw = (sum_on, sum_off) if n_contrast else None
    return (np.mean(bogie_curves, axis=0) if bogie_curves else None), evidence, notes, raw


def _excess_significance(p_on, p_off, in_band, n_windows: int, duration_s: float, width_hz: float) -> float:
    """Probability that the largest on/approach power ratio in the band arises with no bridge.

    Valid when the ``n_windows`` windows summed into each power are
    independent realisations (true for aligned residuals, *not* for raw bogie
    spectra, which all see the same track): then on-bridge and approach powers
    have roughly χ² distributions with 2·n_windows degrees of freedom and their
    ratio is F(2n, 2n); about width·T independent bins are searched
    (Bonferroni).
    """

    on, off = np.asarray(p_on)[in_band], np.asarray(p_off)[in_band]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(off > 0, on / off, np.inf)
    r_max = float(np.max(ratio))
    if not np.isfinite(r_max):
        return 0.0
    dof = 2 * max(1, n_windows)
    return float(min(1.0, max(1.0, width_hz * duration_s) * fdtrc(dof, dof, r_max)))


def _run_curve_aligned(c, name, groups, f_grid, in_band, band, nfft):
    """aligned-residual: remove what every bogie meets at the same place, keep what the bridge adds.

    Each bogie passes the same track and the same quasi-static bridge bump at
    the same position, so its response from its own entry onwards is, up to
    bogie-to-bogie differences, the same for all bogies; the bridge's free
    vibration continues in absolute time and reaches each bogie with another
    phase.  The mean over bogies of their entry-aligned windows (per sensor
    position) is subtracted from each; the residual's power, in excess of the
    residual power of the same alignment on the approach, is the evidence.
    Needs at least three bogies with the same sensor position.
    """
    by_position = {}
    for b, names in groups.items():
        for nm in names:
            by_position.setdefault(c.channel(nm).position, []).append((b, nm))
    windows = {}
    for b in groups:
        try:
            w = bogie_window(c, b)
        except ParameterError:
            continue
        windows[b] = w
    notes, evidence = [], []
    if len(windows) < 3:
        return None, evidence, [f"{name}: the aligned-residual method needs >= 3 bogies with windows"], None
    # a common length: the typical window (the last bogie's is shorter: no next axle follows it)
    T = float(np.median([w.duration_s for w in windows.values()]))
    n = int(np.floor(T * c.fs_hz))
    p_on = p_off = 0.0
    raw_on = raw_off = 0.0
    count = 0
    for pos, members in by_position.items():
        segs_on, segs_off, used = [], [], []
        for b, nm in members:
            if b not in windows:
                continue
            i0 = int(np.ceil((windows[b].start_s - c.t0_s) * c.fs_hz - 1e-9))
            j0 = i0 - n
            if j0 < 0 or i0 + n > c.n_samples:
                continue
            x = c.samples(nm)
            segs_on.append(x[i0:i0 + n])
            segs_off.append(x[j0:i0])
            used.append((b, nm))
        if len(used) < 3:
            continue
        X_on, X_off = np.array(segs_on), np.array(segs_off)
        raw_on = raw_on + _summed_power(X_on, c.fs_hz, nfft, f_grid)
        raw_off = raw_off + _summed_power(X_off, c.fs_hz, nfft, f_grid)
        p_on = p_on + _summed_power(X_on - X_on.mean(axis=0), c.fs_hz, nfft, f_grid)
        p_off = p_off + _summed_power(X_off - X_off.mean(axis=0), c.fs_hz, nfft, f_grid)
        count += len(used)
        for b, nm in used:
            evidence.append(BogieEvidence(name, c.speed_kmh, b, (nm,), (windows[b].start_s, windows[b].start_s + T),
                                          (windows[b].start_s - T, windows[b].start_s), float("nan"), 1.0 / T))
    if count == 0:
        return None, [], notes + ["fewer than 3 bogies share a sensor position with complete windows"], None
    raw = (raw_on, raw_off)
    # the residuals of different bogies are independent (the shared track has been removed), so
    # their powers can be tested against the approach's with ~2 degrees of freedom per bogie
    p_value = _excess_significance(p_on, p_off, in_band, count // max(1, len(by_position)), T,
                                   band[1] - band[0])
    if p_value > SIGNIFICANCE:
        return None, evidence, notes + [f"no significant bridge-induced residual power (on/approach test "
                                        f"p = {p_value:.2f})"], raw
    curve = _normalised_excess(p_on, p_off, in_band)
    if curve is None:
        return None, [], notes + ["no excess residual power on the bridge in the band"], raw
    pk = _interior_peak(f_grid, curve, band)
    if pk is None:
        return None, [], notes + ["no peak inside the band"], raw
    evidence = [dataclasses.replace(e, peak_hz=float(pk.frequency_hz)) for e in evidence]
    return curve, evidence, notes, raw


def _interior_peak(f_grid: np.ndarray, curve: np.ndarray, band: tuple):
    """Highest local maximum strictly inside the band (a maximum at a band edge is no peak), or None."""
    idx = np.flatnonzero((f_grid >= band[0]) & (f_grid <= band[1]))
    y = curve[idx]
    inner = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
    if inner.size == 0:
        return None
    k = idx[inner[np.argmax(y[inner])]]
    lo, hi = f_grid[max(k - 1, 0)], f_grid[min(k + 1, f_grid.size - 1)]
    return peak_frequency(f_grid, curve, lo, hi)


def _with(r: Identification, **changes) -> Identification:
    """A copy with changes; a refusal drops the runs' speed flags (they need a frequency)."""
    out = dataclasses.replace(r, **changes)
    if out.reason is not None:
        out = dataclasses.replace(out, runs=tuple(dataclasses.replace(run, speed_flags={}) for run in out.runs))
    return out


def _resolution(run: RunEvidence) -> float:
    return float(np.mean([b.resolution_hz for b in run.bogies]))


def _runs(runs_info, f_hat, span, band, f_grid) -> tuple:
    out = []
    for c, name, curve, evidence, note in runs_info:
        spacing = c.train.bogie_spacing_m if c.train is not None else None
        flags = _speed_flags(c.speed_kmh, f_hat, span, c.train)
        if curve is None:
            out.append(RunEvidence(name, c.speed_kmh, None, None, False, False, evidence, flags, note))
            continue
        pk = _interior_peak(f_grid, curve, band)
        if pk is None:
            out.append(RunEvidence(name, c.speed_kmh, None, None, False, False, evidence, flags,
                                   "no peak inside the band"))
            continue
        in_band = (f_grid >= band[0]) & (f_grid <= band[1])
        med = float(np.median(curve[in_band]))
        ratio = float(pk.amplitude / med) if med > 0 else float("inf")
        res = float(np.mean([b.resolution_hz for b in evidence]))
        near_exc = False
        if spacing:
            v = c.speed_kmh / 3.6
            lines = v * np.arange(1, 200) / spacing
            near_exc = bool(np.min(np.abs(lines - pk.frequency_hz)) < 0.5 * res)
        consistent = f_hat is not None and abs(pk.frequency_hz - f_hat) <= res
        out.append(RunEvidence(name, c.speed_kmh, float(pk.frequency_hz), ratio, bool(consistent), near_exc,
                               evidence, flags, note))
    return tuple(out)


def _identify_cross_run(crossings, files, span, band, resolution_hz, max_rel_uncertainty,
                        min_runs: int = 3, estimator: str = "model", axle_mass_ratio=None) -> Identification:
    """cross-run: the bridge's dynamic response left after cancelling the shared track across runs.

    :func:`ishm.crossrun.cancel_track` predicts each run's train-mean bogie
    response from the other runs' by a filter in position fitted off the
    bridge; the residual on the bridge is what the bridge added at that
    run's speed.  Per run, the residual's power spectrum on the bridge window
    is compared with that in a held-out control window of the same length off
    the bridge: the run is evidence if the band power ratio exceeds the F
    distribution's 1 − :data:`CROSS_RUN_LEVEL` point with B·T degrees of
    freedom (half the 2·B·T of a rectangular window: Hann and coloured
    residuals).  ``estimator="model"`` then fits the bridge model
    (:func:`_cross_run_model`); ``"spectrum"`` sums the evidence runs'
    on-bridge spectra, each scaled to unit power in the band (one run, one
    vote), and takes the peak as the estimate and the jackknife over runs
    (leave one run out, find the peak again) as its uncertainty.  An
    estimate whose uncertainty exceeds ``max_rel_uncertainty`` is not the
    answer; it is kept as the candidate and named in the reason.
    """

    from ishm.crossrun import cancel_track

    method = f"cross-run-{estimator}"
    empty = Identification(None, None, None, method, band, (), 0, 0, None, None)
    if len(crossings) < min_runs:
        runs = []
        for c, name in zip(crossings, files):
            bogies = []
            for b, names in sorted(_bogie_channels(c).items()):
                try:
                    w = bogie_window(c, b)
                except ParameterError:
                    continue
                bogies.append(BogieEvidence(name, c.speed_kmh, b, tuple(names), (w.start_s, w.end_s), None,
                                            float("nan"), 1.0 / w.duration_s))
            runs.append(RunEvidence(name, c.speed_kmh, None, None, False, False, tuple(bogies), {},
                                    "not used: too few crossings for the cross-run method"))
        return _with(empty, runs=tuple(runs),
                     reason=f"{len(crossings)} crossing(s): the cross-run method needs at least {min_runs} "
                            f"crossings of the bridge over the same track ({MIN_JACKKNIFE_RUNS} to answer; or choose "
                            "another --method)")
    # the model's transmissibility reaches 1.5× the band's top: keep up to three times it
    try:
        cc = cancel_track(crossings, max_frequency_hz=3.0 * band[1])
    except ParameterError as exc:          # records too short for the cancellation: the data cannot tell
        return _with(empty, reason=f"no cross-run cancellation: {exc}")
    if np.count_nonzero(cc.used) < min_runs:
        return _with(empty, reason=f"only {np.count_nonzero(cc.used)} of {len(crossings)} runs share the track "
                                   f"(at least {min_runs} needed, {MIN_JACKKNIFE_RUNS} to answer): " + "; ".join(cc.notes))
    x, dx = cc.x_m, float(cc.x_m[1] - cc.x_m[0])
    on_mask = (x >= cc.bridge_m[0]) & (x <= cc.bridge_m[1])
    f_grid = np.arange(0.0, band[1] * 1.2, resolution_hz)
    in_band = (f_grid >= band[0]) & (f_grid <= band[1])
    width = band[1] - band[0]
    runs, spectra = [], []
    for k, (c, name) in enumerate(zip(crossings, files)):
        v = float(cc.speed_m_s[k])
        details = {"speed_correction": float(cc.speed_correction[k]), "position_offset_m": float(cc.offset_m[k]),
                   "track_match": None if not np.isfinite(cc.match[k]) else float(cc.match[k])}
        bogies = _cross_run_bogies(c, name, cc, k)
        if not cc.used[k]:
            runs.append(RunEvidence(name, c.speed_kmh, None, None, False, False, bogies, {},
                                    "left out: it shares no track with the other runs", details))
            continue
        fs_x = v / dx
        nfft = int(2 ** np.ceil(np.log2(fs_x / resolution_hz)))
        p_on = _summed_power([cc.residual[k][on_mask]], fs_x, nfft, f_grid)
        duration = on_mask.sum() * dx / v
        if cc.control_m is None:
            runs.append(RunEvidence(name, c.speed_kmh, None, None, False, False, bogies, {},
                                    "no control window off the bridge", details))
            continue
        ctl = (x >= cc.control_m[0]) & (x <= cc.control_m[1])
        p_ctl = _summed_power([cc.residual[k][ctl]], fs_x, nfft, f_grid)
        ratio = float(p_on[in_band].sum() / p_ctl[in_band].sum()) if p_ctl[in_band].sum() > 0 else float("inf")
        dof = max(2.0, width * duration)
        p_value = float(fdtrc(dof, dof, ratio))
        details.update({"on_to_control_power": ratio, "p_value": p_value,
                        "window_m": [float(cc.bridge_m[0]), float(cc.bridge_m[1])],
                        "control_window_m": [float(cc.control_m[0]), float(cc.control_m[1])]})
        pk = _interior_peak(f_grid, p_on, band)
        peak = None if pk is None else float(pk.frequency_hz)
        if p_value > CROSS_RUN_LEVEL:
            runs.append(RunEvidence(name, c.speed_kmh, peak, None, False, False, bogies, {},
                                    f"no significant bridge-induced residual (power ratio {ratio:.1f} to the "
                                    f"control window, p = {p_value:.2g})", details))
            continue
        area = float(p_on[in_band].sum())
        spectra.append(p_on / area)
        runs.append(RunEvidence(name, c.speed_kmh, peak, None, True, False, bogies, {}, None, details))
    n_ev = len(spectra)
    result = _with(empty, runs=tuple(runs), n_evidence=n_ev)
    notes = "; ".join(cc.notes)
    if n_ev < min_runs:
        return _with(result, reason=f"only {n_ev} of {len(crossings)} runs show bridge-induced response above the "
                                    f"track floor (at least {min_runs} needed, {MIN_JACKKNIFE_RUNS} to answer)" + (f"; {notes}" if notes else ""))
    if estimator == "model":
        return _cross_run_model(result, cc, crossings, runs, span, band, max_rel_uncertainty, axle_mass_ratio)
    spectra = np.array(spectra)

    def peak_of(sel):
        s = np.sum(spectra[sel], axis=0)
        pk = _interior_peak(f_grid, s, band)
        return None if pk is None else float(pk.frequency_hz), s

    f_hat, campaign = peak_of(np.ones(n_ev, bool))
    result = _with(result, spectrum_f_hz=f_grid, spectrum=campaign)
    if f_hat is None:
        return _with(result, reason="the campaign's residual spectrum has no peak inside the search band "
                                    f"{band[0]:.2f}-{band[1]:.2f} Hz")
    loo = []
    for k in range(n_ev):
        sel = np.ones(n_ev, bool)
        sel[k] = False
        fk, _ = peak_of(sel)
        loo.append(np.nan if fk is None else fk)
    loo = np.array(loo)
    if np.isnan(loo).any():
        return _with(result, reason="without one of the runs the residual spectrum has no peak in the band")
    unc = max(_jackknife_std(loo), resolution_hz / np.sqrt(12.0))
    runs = tuple(dataclasses.replace(r, speed_flags=_speed_flags(r.speed_kmh, f_hat, span, crossings[i].train))
                 for i, r in enumerate(runs))
    result = _with(result, runs=runs, n_consistent=n_ev)
    result = _with(result, candidate_hz=f_hat, candidate_uncertainty_hz=unc)
    if n_ev < MIN_JACKKNIFE_RUNS:
        return _with(result, reason=_too_few_for_jackknife(n_ev, f_hat, unc))
    if unc > max_rel_uncertainty * f_hat:
        return _with(result, reason=f"the runs disagree: the estimate {f_hat:.2f} Hz has a jackknife uncertainty of "
                                    f"{unc:.2f} Hz ({100 * unc / f_hat:.1f} %, more than {100 * max_rel_uncertainty:g} "
                                    "%)")
    return _with(result, frequency_hz=f_hat, uncertainty_hz=unc)


def _cross_run_model(result, cc, crossings, runs, span, band, max_rel_uncertainty,
                     axle_mass_ratio=None) -> Identification:
    """cross-run-model: the bridge frequency whose moving-load response best explains the residuals.

    The model is fitted to the residuals of every run that shares the track
    (the evidence test only decides whether there is enough to go on).

    :func:`ishm.bridgefit.fit_bridge` fits, for every candidate frequency,
    the first mode's response to the train's axles (their weight, and their
    dynamic loads as the bogies measure them), seen through a vehicle
    transmissibility fitted alongside and through the same cancellation as
    the data.  The answer must be *distinct*: the explained share of the
    residual power must exceed that of the best candidate more than 10 %
    away, at the fitted place of the bridge or any other of the place search
    (a bridge 2 m off at another frequency is as much a rival), by more than
    the noise allows (F test at :data:`DISTINCT_LEVEL`,
    with the residuals' effective number of independent samples as the
    degrees of freedom), and its uncertainty must stay within
    ``max_rel_uncertainty``: the jackknife standard error over runs, combined
    with half the difference between the estimate and the power-weighted one
    when the power-weighted fit significantly prefers its own estimate (F test
    at :data:`DISTINCT_LEVEL`) and the two differ by more than
    :data:`WEIGHTING_SIGMAS` of their combined jackknife errors, and with the
    standard error from the misfit's curvature (the noise all runs share,
    which the jackknife cannot see) and with the doubt of the bridge's place
    (its error is shared too: :attr:`ishm.bridgefit.BridgeFit.place_rel_std`).
    With the axles' dynamic loads in the
    model, the fit with their weight alone is a second model: where it answers
    too, half the difference joins the uncertainty (:func:`_model_dependence`).  The
    moving-mass fit that follows (the masses known) carries the same term: from its own
    weight-only fit, or, when it reuses the loaded fit's bridge response and so has none, from
    the loaded fit's relative difference.
    """

    from ishm.bridgefit import BridgeFitOptions, fit_bridge

    try:
        bf = fit_bridge(cc, crossings, span, band)
    except ParameterError as exc:
        return _with(result, reason=f"no bridge fit: {exc}")
    f_hat = bf.frequency_hz
    unc, reason = _judged(bf, band, max_rel_uncertainty)
    runs = tuple(dataclasses.replace(r, speed_flags=_speed_flags(r.speed_kmh, f_hat, span, crossings[i].train),
                                     details={**r.details, "bridge_shift_m": bf.shift_m,
                                              "power_weighted_estimate_hz": bf.power_weighted_hz})
                 for i, r in enumerate(runs))
    result = _with(result, runs=runs, n_consistent=result.n_evidence, spectrum_f_hz=bf.frequencies_hz,
                   spectrum=1.0 - bf.profile, candidate_hz=f_hat, candidate_uncertainty_hz=unc)
    result = _with(result, reason=reason) if reason else _with(result, frequency_hz=f_hat, uncertainty_hz=unc)
    if axle_mass_ratio is None:
        return result
    if np.size(bf.jackknife_hz) < MIN_JACKKNIFE_RUNS:    # the moving-mass fit has the same runs
        return dataclasses.replace(result, unloaded_method=MOVING_MASS,
                                   unloaded_reason=f"not fitted: only {np.size(bf.jackknife_hz)} runs, as above")
    # where the moving-force answer stands, its bridge response leaves the dynamic loads' stand-in (no
    # weight-only fit again); a refused fit's response (its bridge can sit at the wrong place) is no
    # evidence of what the bridge added: the moving-mass model then makes its own weight-only fit (and
    # its load-model term comes from that; given the response, from the loaded fit's: _model_dependence),
    # and with the bridge's mass not given it weighs the bridge itself (_self_weighed_moving_mass)
    response = bf.bridge_response_m_s2 if reason is None else None
    if isinstance(axle_mass_ratio, _WeighFirst):
        return _weighed_moving_mass(result, bf, response, cc, crossings, span, band, max_rel_uncertainty,
                                    axle_mass_ratio)
    # the axles as moving masses too: the unloaded frequency from the fit itself
    mass = ({"axle_mass_matrices": axle_mass_ratio} if isinstance(axle_mass_ratio, list)
            else {"axle_mass_ratio": axle_mass_ratio})
    try:
        bf_u = fit_bridge(cc, crossings, span, band,
                          BridgeFitOptions(scan_all_shifts=True, bridge_response_m_s2=response, **mass))
    except ParameterError as exc:
        return dataclasses.replace(result, unloaded_method=MOVING_MASS, unloaded_reason=str(exc))
    unc_u, reason_u = _judged(bf_u, band, max_rel_uncertainty, loaded=bf if reason is None else None)
    if reason is not None and reason_u is None:
        reason_u = _masses_decide(bf_u, cc, crossings, span, band)
    return dataclasses.replace(result, unloaded_method=MOVING_MASS, unloaded_hz=bf_u.frequency_hz,
                               unloaded_uncertainty_hz=unc_u, unloaded_reason=reason_u)


def _masses_decide(bf_u, cc, crossings, span, band):
    """Why a moving-mass answer cannot stand where the loaded fit refused (or None when it can).

    The two fits see the same residuals with nearly the same model; the masses add no free
    parameter.  So where the loaded fit could not tell the bridge (a rival as good, runs that
    disagree), the moving-mass fit settles it only if the masses themselves explain the residuals
    significantly better than the same fit without them (F test at :data:`DISTINCT_LEVEL` with
    all the fit's parameters in the numerator, the distinctness test's conservative count), as
    on short spans, where the loaded frequency swings over the passage.  Otherwise its answer is
    the loaded fit's ambiguity resolved by chance: on campaigns outside the benchmark's grid
    (``benchmarks/identify_offgrid.py``) such answers were off by up to 14 % with a stated 0.7 %.
    """
    from ishm.bridgefit import BridgeFitOptions, better_fit_p_value, fit_bridge

    try:
        # its misfit alone, but searched as bf_u was (the place's scan also restarts the search; on the 4
        # benchmark campaigns of grid seeds 1-3 and off-grid seed 1 that reach this the misfit is the same)
        bf_0 = fit_bridge(cc, crossings, span, band, BridgeFitOptions(scan_all_shifts=True))
    except ParameterError as exc:
        return f"the loaded fit refused, and the same fit without the masses, to test theirs, failed: {exc}"
    p = bf_u.n_parameters + 2                          # as for distinctness: all the parameters, conservative
    p_value = better_fit_p_value(bf_0.unexplained, bf_u.unexplained, p, p, bf_u.dof)
    if p_value <= DISTINCT_LEVEL:
        return None
    return (f"the loaded fit refused, and the moving-mass fit's {bf_u.frequency_hz:.2f} Hz leaves "
            f"{100 * bf_u.unexplained:.1f} % of the residual unexplained against {100 * bf_0.unexplained:.1f} % "
            f"without the masses (p = {p_value:.2f}): the masses do not decide what the loaded fit could not")


def _weighed_moving_mass(result, bf, response, cc, crossings, span, band, max_rel_uncertainty, weigh):
    """The moving-mass fit with the bridge weighed from its own response (its mass per length not given).

    The fitted level of the bridge's response to the train's weight, against the level the train's
    model passes from rail to bogie, gives the modal mass (:func:`ishm.loading.modal_mass_from_response`),
    and the moving-mass fit uses it.  The loaded fit weighs the bridge where it answered (the
    moving-mass fit's own level, at another place, was no check of it: it disagreed with the loaded
    fit's by more than twice the weighing's uncertainty on a fifth of the campaigns, answered or not).
    A refused fit's level belongs to a candidate that may sit in another valley (on the benchmark such
    levels were off by up to 10×): there the moving-mass fit weighs the bridge itself, from that level
    as a start only (:func:`_self_weighed_moving_mass`).  The moving-force fit's level is that of the loaded mode,
    P/(M + m_a), and the weighing takes the train's added modal mass m_a off.  The mass's uncertainty
    is the jackknife over runs combined with the weighing's model uncertainty
    (:data:`ishm.loading.WEIGHING_MODEL_STD`); :func:`identify` adds it to the unloaded estimate's.
    """
    from ishm.bridgefit import BridgeFitOptions, fit_bridge
    from ishm.loading import WEIGHING_MODEL_STD, modal_mass_from_response

    if response is None:
        return _self_weighed_moving_mass(result, bf, cc, crossings, span, band, max_rel_uncertainty, weigh)
    used = [c for c, u in zip(crossings, cc.used) if u]
    try:
        modal, jack = modal_mass_from_response(bf.transmissibility, used, weigh.train, bf.frequency_hz)
    except ParameterError as exc:
        return dataclasses.replace(result, unloaded_reason=f"the bridge was not weighed: {exc}")
    result = dataclasses.replace(result, unloaded_method=MOVING_MASS, bridge_mass_kg_m=2.0 * modal / span,
                                 bridge_mass_from=WEIGHED,
                                 bridge_mass_rel_uncertainty=float(np.hypot(jack, WEIGHING_MODEL_STD)))
    # where the loaded frequency stays put over the passage, the loaded answer corrected by the train's
    # mean added mass describes the mass effect as well as the fit that models its change, for a
    # fraction of the cost (:func:`_with_unloaded` makes it)
    _, spreads = _passage(crossings, weigh.axle_mass, result.bridge_mass_kg_m, bf.frequency_hz)
    if spreads and float(np.mean(spreads)) < CORRECTION_SPREAD:
        return dataclasses.replace(result, unloaded_method=MASS_CORRECTION)
    ratio = _over_modal_mass(weigh.axle_mass, modal)
    try:
        bf_u = fit_bridge(cc, crossings, span, band,
                          BridgeFitOptions(scan_all_shifts=True, bridge_response_m_s2=response, axle_mass_matrices=ratio))
    except ParameterError as exc:
        return dataclasses.replace(result, unloaded_reason=str(exc))
    unc_u, reason_u = _judged(bf_u, band, max_rel_uncertainty, loaded=bf)
    return dataclasses.replace(result, unloaded_hz=bf_u.frequency_hz, unloaded_uncertainty_hz=unc_u,
                               unloaded_reason=reason_u)


def _self_weighed_moving_mass(result, bf, cc, crossings, span, band, max_rel_uncertainty, weigh):
    """The moving-mass fit weighing the bridge itself, where the loaded fit refused (no level to weigh with).

    A refused loaded fit's level belongs to its candidate, which may sit in another valley (on the
    benchmark such levels were off by up to 10×), so it only starts the search: the moving-mass fit
    is made with the mass it gives, its own fitted level weighs the bridge again (its mode is the
    unloaded one: :func:`ishm.loading.modal_mass_from_response` with ``loaded=False``), and the fit is
    made again with that mass until the two agree within :data:`SELF_WEIGHING_TOL` (at most
    :data:`SELF_WEIGHING_FITS` fits).  The frequency depends on the mass only through the train's
    share of it, so a start 10× off settles in one or two refits where the fit finds one valley;
    where the fit moves between valleys as the mass changes (seen: 21.3 and 23.3 Hz in turn on a 5 m
    span) the weighing does not settle and nothing is answered.  Where it swings without settling but
    the masses the fits' own levels gave stay within :data:`ishm.loading.WEIGHING_MODEL_STD` of each
    other in log (seen: 7306-7723 kg/m on a 5 m span, its frequency 26.89-26.91 Hz), it has settled
    as far as the weighing can tell: the last fit stands, with half the masses' swing in the mass's
    uncertainty and half its frequencies' swing in the answer's.  The answer is then judged as the
    moving-mass fit's always is where the loaded fit refused: its own verdict with its own
    weight-only fit's load-model term (:func:`_judged`), and only if the masses themselves explain
    the residuals significantly better than the same fit without them (:func:`_masses_decide`).
    The mass carries its jackknife and :data:`ishm.loading.WEIGHING_MODEL_STD`, like the loaded
    fit's weighing.  A start so light that the train would add more of the modal mass than the
    moving-mass model carries (90 %) is refused with the fit's reason, as any fit that fails is.
    Each fit makes its own weight-only fit (the load-model term), so a campaign refused this way
    costs up to :data:`SELF_WEIGHING_FITS` moving-mass fits and the test of the masses.
    """
    from ishm.bridgefit import BridgeFitOptions, fit_bridge
    from ishm.loading import WEIGHING_MODEL_STD, modal_mass_from_response

    if bf is None:
        return dataclasses.replace(result, unloaded_reason="the bridge was not weighed (its mass per length was not "
                                                           "given): there is no bridge fit to weigh it with")
    used = [c for c, u in zip(crossings, cc.used) if u]
    try:
        modal, _ = modal_mass_from_response(bf.transmissibility, used, weigh.train, bf.frequency_hz)
    except ParameterError as exc:
        return dataclasses.replace(result, unloaded_reason=f"the bridge was not weighed: the loaded fit refused, and "
                                                           f"its candidate's level gives no mass to start from: {exc}")
    tried = []                                                    # (mass per length the fit used, its answer)

    def listed() -> str:
        return ", ".join(f"{mu:.0f} kg/m: {f:.2f} Hz" for mu, f in tried)

    weighed = modal
    swing = None                                     # (log mass range, frequency range, Hz) of a weighing that swung
    for _ in range(SELF_WEIGHING_FITS):
        ratio = _over_modal_mass(weigh.axle_mass, modal)
        try:
            bf_u = fit_bridge(cc, crossings, span, band,
                              BridgeFitOptions(scan_all_shifts=True, axle_mass_matrices=ratio))
            weighed, jack = modal_mass_from_response(bf_u.transmissibility, used, weigh.train, bf_u.frequency_hz,
                                                     loaded=False)
        except ParameterError as exc:
            before = f"{listed()}, " if tried else ""
            return dataclasses.replace(result, unloaded_reason=(
                f"the bridge was not weighed by the moving-mass fit (the loaded fit refused; {before}then "
                f"{2.0 * modal / span:.0f} kg/m): {exc}"))
        tried.append((2.0 * modal / span, bf_u.frequency_hz))
        if abs(np.log(weighed / modal)) <= SELF_WEIGHING_TOL:
            break
        modal = weighed
    else:
        # the masses the fits' own levels gave (the first fit's came from the refused candidate's): where they
        # swing by less than the weighing's own model uncertainty, the weighing has settled as far as it can
        # tell, and half the swing (in the mass and in the fits' frequencies) joins the uncertainties
        own = np.log([mu for mu, _ in tried[1:]] + [2.0 * weighed / span])
        freqs = [f for _, f in tried[1:]]
        if own.max() - own.min() <= WEIGHING_MODEL_STD and freqs:
            swing = (float(own.max() - own.min()), float(max(freqs) - min(freqs)))
            modal = tried[-1][0] * span / 2.0                       # the mass the last fit was made with
        else:
            return dataclasses.replace(result, unloaded_reason=(
                f"the bridge was not weighed: the loaded fit refused, and the moving-mass fit's own level does not "
                f"settle on a mass ({listed()}, then {2.0 * weighed / span:.0f} kg/m): give the bridge's mass per "
                "length (--bridge-mass)"))
    mass_unc = float(np.hypot(jack, WEIGHING_MODEL_STD))
    if swing is not None:
        mass_unc = float(np.hypot(mass_unc, swing[0] / 2.0))
    result = dataclasses.replace(result, unloaded_method=MOVING_MASS, bridge_mass_kg_m=2.0 * modal / span,
                                 bridge_mass_from=WEIGHED_BY_FIT, bridge_mass_rel_uncertainty=mass_unc)
    unc_u, reason_u = _judged(bf_u, band, max_rel_uncertainty)
    if reason_u is None and swing is not None:
        unc_u = float(np.hypot(unc_u, swing[1] / 2.0))
        if unc_u > max_rel_uncertainty * bf_u.frequency_hz:
            reason_u = (f"the moving-mass fit's own weighing swung within {100 * swing[0]:.1f} % ({listed()}), and with half "
                        f"its frequencies' swing the uncertainty is {unc_u:.2f} Hz ({100 * unc_u / bf_u.frequency_hz:.1f} "
                        f"%, more than {100 * max_rel_uncertainty:g} %): give the bridge's mass per length (--bridge-mass)")
    if reason_u is None:
        reason_u = _masses_decide(bf_u, cc, crossings, span, band)
    return dataclasses.replace(result, unloaded_hz=bf_u.frequency_hz, unloaded_uncertainty_hz=unc_u,
                               unloaded_reason=reason_u)


def _over_modal_mass(axle_mass, modal_kg: float) -> list:
    """Each crossing's axle mass function of frequency (kg) over the bridge's modal mass (kg): the moving-mass
    fit's ``axle_mass_matrices``."""
    return [lambda f, fun=fun: fun(f) / modal_kg for fun in axle_mass]


@dataclass(frozen=True)
class _WeighFirst:
    """The moving-mass fit's masses when the bridge's is not given: the axles' apparent mass (kg, per
    crossing a function of frequency) and the train's model; the loaded fit weighs the bridge first (where
    it refused, the moving-mass fit weighs it: :func:`_self_weighed_moving_mass`)."""

    axle_mass: list
    train: object


def _judged(bf, band, max_rel_uncertainty, loaded=None) -> tuple:
    """A bridge fit's uncertainty (Hz) and reason to refuse (or None): :func:`_fit_verdict`, then, with the
    axles' dynamic loads in its model, how much it depends on that model (:func:`_model_dependence`,
    ``loaded`` the loaded fit whose term a moving-mass fit without a weight-only fit carries)."""
    unc, reason = _fit_verdict(bf, band, max_rel_uncertainty)
    if reason is None and bf.dynamic_loads:
        unc, reason = _model_dependence(bf, unc, band, max_rel_uncertainty, loaded=loaded)
    return unc, reason


def _model_dependence(bf, unc: float, band, max_rel_uncertainty, loaded=None) -> tuple:
    """The answer of the fit with the axles' dynamic loads against the fit with their weight alone.

    Two models of the same residuals: where the weight-only fit answers too, their difference is
    how much the answer depends on how the axles' loads are modelled (the dynamic loads stand in
    through the bogies' measured acceleration, an approximation: one gain for every axle, the
    instrumented bogies for all), and half of it joins the uncertainty.  It is not tested against
    the two fits' own uncertainties first: both fit the same residuals, so the noise moves them
    together and their difference is mostly the models' (gated at twice their combined
    uncertainties, as if independent, the loaded answers' 2σ coverage of the loaded reference over
    the 126 benchmark campaigns was 68 %; without the gate 71 %, no answer lost).  A refused
    weight-only fit is no evidence either way (its candidate can sit in another valley).

    A fit made without a weight-only fit of its own (the moving-mass fit, given the loaded fit's
    bridge response) depends on the load model as the fit with the same dynamic loads did:
    ``loaded``, that fit, then gives the difference, relative to its answer, and half of it joins
    ``bf``'s uncertainty likewise (the masses change the frequency, not how well the bogies stand
    in for the axles' loads).  ``loaded`` must be a fit whose answer stood; without its weight-only
    fit, or with that refused, nothing is added.
    Returns the uncertainty (Hz) and the reason to refuse (or None).
    """
    f_hat = bf.frequency_hz
    source = bf if bf.weight_only is not None else loaded
    if source is None or source.weight_only is None:     # no second model fitted
        return unc, None
    bf_w = source.weight_only
    unc_w, reason_w = _fit_verdict(bf_w, band, max_rel_uncertainty)
    if reason_w is not None:
        return unc, None
    rel = abs(bf_w.frequency_hz - source.frequency_hz) / source.frequency_hz
    unc_0, unc = unc, float(np.hypot(unc, rel * f_hat / 2.0))
    if unc <= max_rel_uncertainty * f_hat:
        return unc, None
    limit = f"{100 * unc / f_hat:.1f} %, more than {100 * max_rel_uncertainty:g} %"
    if source is bf:
        return unc, (f"the answer depends on the model of the axles' loads: {f_hat:.2f} Hz with their dynamic "
                     f"loads (as the bogies measure them), {bf_w.frequency_hz:.2f} ± {unc_w:.2f} Hz with their weight "
                     f"alone; with half the difference the uncertainty is {unc:.2f} Hz ({limit})")
    return unc, (f"the estimate {f_hat:.2f} ± {unc_0:.2f} Hz carries the loaded fit's dependence on the model of the "
                 f"axles' loads ({source.frequency_hz:.2f} Hz with their dynamic loads, {bf_w.frequency_hz:.2f} ± "
                 f"{unc_w:.2f} Hz with their weight alone): with half that difference ({100 * rel / 2:.1f} %) its "
                 f"uncertainty is {unc:.2f} Hz ({limit})")


def _too_few_for_jackknife(n_runs: int, f_hat: float, unc: float) -> str:
    """Why an estimate from fewer than :data:`MIN_JACKKNIFE_RUNS` runs is not answered."""
    return (f"only {n_runs} runs in the estimate: its uncertainty, a jackknife over runs, needs at least "
            f"{MIN_JACKKNIFE_RUNS} to be trusted (with {n_runs} it has {n_runs - 1} degrees of freedom; the estimate "
            f"{f_hat:.2f} ± {unc:.2f} Hz is kept as the candidate): add crossings of the bridge")


def _jackknife_std(estimates) -> float:
    """Jackknife standard error of leave-one-out estimates (same unit); inf for fewer than two."""
    jk = np.asarray(estimates, dtype=float)
    n = jk.size
    return float(np.sqrt((n - 1) / n * np.sum((jk - jk.mean()) ** 2))) if n > 1 else float("inf")


def _fit_verdict(bf, band, max_rel_uncertainty) -> tuple:
    """Uncertainty of a :class:`~ishm.bridgefit.BridgeFit` estimate, Hz, and the reason to refuse it (or None)."""
    from ishm.bridgefit import better_fit_p_value

    if not np.isfinite(bf.place_rel_std):
        raise ValueError("a bridge fit made without its place scan (fit_bridge(place_doubt=False)) has no "
                         "uncertainty to judge: fit it with place_doubt=True")
    f_hat = bf.frequency_hz
    n_runs = int(np.size(bf.jackknife_hz))
    # the estimate weighs every run equally; weighted by their residual power the strongest runs decide.
    # Where the two differ by more than both jackknifes allow, the runs do not tell one story: half the
    # difference joins the uncertainty.  A power-weighted estimate that is itself ill-determined (one
    # run holding most of the power, a flat misfit) is no evidence against the estimate.
    unc_jack = _jackknife_std(bf.jackknife_hz)
    unc_power = _jackknife_std(bf.power_weighted_jackknife_hz)
    difference = abs(bf.power_weighted_hz - f_hat)
    p = bf.n_parameters + 2                              # T's knots, the dynamic loads' gain, f and ζ
    # the two fits differ in the frequency, the damping and the bridge's place
    power_prefers = better_fit_p_value(bf.power_weighted_unexplained_at_estimate, bf.power_weighted_unexplained,
                                       3, p, bf.power_weighted_dof) <= DISTINCT_LEVEL
    weightings_differ = power_prefers and difference > WEIGHTING_SIGMAS * np.hypot(unc_jack, unc_power)
    unc = float(np.hypot(unc_jack, difference / 2.0)) if weightings_differ else unc_jack
    # with the precision the noise allows (the misfit's curvature): what all runs share is not in the jackknife
    convex = bool(np.isfinite(bf.curvature_rel_std))
    if convex:
        unc = float(np.hypot(unc, bf.curvature_rel_std * f_hat))
    # and the bridge's place: its error is common to all runs (the jackknife cannot see it either)
    unc_place = bf.place_rel_std * f_hat
    unc = float(np.hypot(unc, unc_place))
    unc = max(unc, 0.1 * bf.grid_step * f_hat)           # a tenth of the searched grid's step at least
    dof = bf.dof
    explained, other = 1.0 - bf.unexplained, 1.0 - bf.second_unexplained
    if n_runs < MIN_JACKKNIFE_RUNS:
        return unc, _too_few_for_jackknife(n_runs, f_hat, unc)
    if bf.at_edge:
        return unc, (f"the best-fitting bridge frequency ({f_hat:.2f} Hz, or one with a run left out) lies at an "
                     f"edge of the search band {band[0]:.2f}-{band[1]:.2f} Hz: no minimum inside it (widen the band "
                     "with --band if the bridge may lie outside)")
    if not convex:
        return unc, (f"the misfit is not convex at the estimate {f_hat:.2f} Hz: the precision the noise allows "
                     "cannot be stated (the uncertainty given leaves it out)")
    if not np.isfinite(other):
        return unc, (f"the search band {band[0]:.2f}-{band[1]:.2f} Hz is too narrow to test that the estimate is "
                     "distinct (no candidate more than 10 % away): widen it")
    if dof - p < 2:
        return unc, (f"too little fitted track ({dof:.0f} degrees of freedom for {p} model parameters): add runs "
                     "or longer records")
    # (as tuned: the numerator's degrees of freedom are all the parameters, a conservative test)
    p_value = better_fit_p_value(bf.second_unexplained, bf.unexplained, p, p, dof) if bf.unexplained > 0 else 0.0
    if p_value > DISTINCT_LEVEL:
        moved = bf.second_shift_m - bf.shift_m
        where = (f"{bf.second_frequency_hz:.2f} Hz with the bridge {abs(moved):.1f} m "
                 f"{'further on' if moved > 0 else 'back'} from the fitted place: place and frequency trade off; "
                 if np.isfinite(moved) and abs(moved) >= 0.05 else
                 f"{bf.second_frequency_hz:.2f} Hz; " if np.isfinite(bf.second_frequency_hz) else "")
        return unc, (f"no distinct bridge frequency: a bridge at {f_hat:.2f} Hz explains {100 * explained:.0f} % of "
                     f"the residual on the bridge, the best one more than 10 % away {100 * other:.0f} % "
                     f"({where}p = {p_value:.2f})")
    if unc > max_rel_uncertainty * f_hat:
        if unc_place > unc / np.sqrt(2.0):
            lo, hi = bf.place_range_hz
            return unc, (f"the bridge's place is uncertain: with the bridge anywhere within the place search, "
                         f"frequencies from {lo:.2f} to {hi:.2f} Hz fit about as well as {f_hat:.2f} Hz at the fitted "
                         f"place, and the estimate's uncertainty "
                         f"is {unc:.2f} Hz ({100 * unc / f_hat:.1f} %, more than {100 * max_rel_uncertainty:g} %; "
                         "the runs share the GPS error of their entry times)")
        if weightings_differ:
            how = (f"every run weighted equally; {bf.power_weighted_hz:.2f} ± {unc_power:.2f} Hz weighted by "
                   "residual power")
        else:
            how = "the jackknife over runs with the misfit's curvature"
        if unc_place > 0.0:
            how += " and the bridge's place"
        return unc, (f"the runs disagree: the estimate {f_hat:.2f} Hz ({how}) has an uncertainty of {unc:.2f} Hz "
                     f"({100 * unc / f_hat:.1f} %, more than {100 * max_rel_uncertainty:g} %)")
    return unc, None


def _speed_flags(speed_kmh: float, f_hat: float | None, span: float, train) -> dict:
    """A run's resonance/cancellation flags for the estimate ``f_hat`` (none without one or a spacing)."""
    spacing = train.bogie_spacing_m if train is not None else None
    if not spacing or not f_hat:
        return {}
    rep = speed_report(f_hat, span, spacing, run_speeds_kmh=(speed_kmh,),
                       max_speed_kmh=max(420.0, 1.2 * speed_kmh))
    return rep.runs[0].to_dict() if rep.runs else {}


def _cross_run_bogies(c, name, cc, k) -> tuple:
    """Per bogie: the time window in which its first axle is inside the campaign's on-bridge window."""
    out = []
    v = float(cc.speed_m_s[k])
    entry = c.entry_time_s + float(cc.offset_m[k]) / v
    groups = _bogie_channels(c)
    for b, names in sorted(groups.items()):
        axles = c.train.axles_of_bogie(b)
        if not axles.size:
            continue
        a = float(c.train.axle_distances_m[axles[0]])
        t0, t1 = (entry + (a + cc.bridge_m[0]) / v, entry + (a + cc.bridge_m[1]) / v)
        out.append(BogieEvidence(name, c.speed_kmh, b, tuple(names), (t0, t1), None, float("nan"),
                                 v / (cc.bridge_m[1] - cc.bridge_m[0])))
    return tuple(out)
