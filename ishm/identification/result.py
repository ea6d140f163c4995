"""What identification answers: the estimates, the evidence they rest on, and the result.

An :class:`Estimate` is one answer (a frequency, Hz, with its standard uncertainty, or None
with the reason why not), for the loaded bridge or the unloaded one.  The
:class:`Identification` is built once from the loaded and the unloaded estimates and the
answer made of them (:mod:`ishm.identification.answer`); its flat attributes
(``frequency_hz``, ``unloaded_hz``, ``bridge_mass_kg_m``, ...) are views of those parts.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ishm.loading import ASSUMES as _LOADING_ASSUMES
from ishm.loading import ASSUMES_MODEL as _LOADING_ASSUMES_MODEL
from ishm.refers_to import LOADED, UNLOADED

__all__ = ["Estimate", "Candidate", "LoadedEvidence", "UnloadedEvidence", "BogieEvidence", "RunEvidence",
           "Identification", "LOADED", "UNLOADED", "NO_MASSES", "NO_LOADED", "WEIGHED", "WEIGHED_BY_FIT",
           "MOVING_MASS", "MASS_CORRECTION", "FORMAT_VERSION"]

FORMAT_VERSION = 2         # 2: frequency_hz is the unloaded n1 when the masses are at hand; "loaded" added
#: How the unloaded estimate is made: the bridge model with the axles as moving masses too
#: (cross-run-model; with the bridge weighed, where the loaded frequency moves over the passage or the
#: loaded fit refused), or the loaded answer corrected by the axles' mean added mass (the other methods,
#: and a weighed bridge's loaded frequency that stays put).
MOVING_MASS, MASS_CORRECTION = "moving-mass fit", "added-mass correction"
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


@dataclass(frozen=True)
class BogieEvidence:
    """One bogie's window of one run (times in s, frequencies in Hz)."""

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
    """What one run (crossing) contributed: its peak (Hz), whether it agrees, its speed flags and notes."""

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
class Candidate:
    """An estimate the refusal rules judged (Hz): kept beside a refusal so the user sees what was refused."""

    frequency_hz: float
    uncertainty_hz: float | None


@dataclass(frozen=True)
class LoadedEvidence:
    """What the loaded estimate rests on.

    ``runs`` per crossing; ``n_evidence`` the independent pieces of evidence (cross-run: the runs
    whose residual on the bridge exceeds its control floor) and ``n_consistent`` those that agree;
    ``spectrum_f_hz``/``spectrum`` the campaign's evidence curve (Hz, unitless) for plotting.
    """

    method: str
    band_hz: tuple
    runs: tuple = ()
    n_evidence: int = 0
    n_consistent: int = 0
    spectrum_f_hz: np.ndarray = field(repr=False, default=None)
    spectrum: np.ndarray = field(repr=False, default=None)


@dataclass(frozen=True)
class UnloadedEvidence:
    """How the unloaded estimate was made (all None/0 when it was not attempted).

    Attributes
    ----------
    method : str or None
        :data:`MOVING_MASS` or :data:`MASS_CORRECTION`.
    added_mass_ratio : float or None
        The train's mean added modal mass over the bridge's modal mass.
    loaded_frequency_spread : float or None
        The loaded frequency's relative change over the passage (1σ).
    mass_model : str or None
        What carries the train's mass: "wheelsets" (the unsprung mass per axle) or
        "train model <name>" ("... from the crossings" when the crossings' own description was used).
    mass_uncertainty : float
        The relative standard uncertainty of the masses' ratio the unloaded uncertainty includes (0: none).
    bridge_mass_kg_m : float or None
        The bridge's mass per length (kg/m) used: given, or weighed from the level of its fitted response
        to the train's weight (:func:`ishm.loading.modal_mass_from_response`).
    bridge_mass_from : str or None
        "given", :data:`WEIGHED` (by the loaded fit) or :data:`WEIGHED_BY_FIT` (by the moving-mass fit).
    bridge_mass_rel_uncertainty : float or None
        The weighed mass's relative standard uncertainty (1σ; part of ``mass_uncertainty``).
    """

    method: str | None = None
    added_mass_ratio: float | None = None
    loaded_frequency_spread: float | None = None
    mass_model: str | None = None
    mass_uncertainty: float = 0.0
    bridge_mass_kg_m: float | None = None
    bridge_mass_from: str | None = None
    bridge_mass_rel_uncertainty: float | None = None


@dataclass(frozen=True)
class Estimate:
    """One answer: ``frequency_hz`` ± ``uncertainty_hz`` (Hz, 1σ), or None with the ``reason`` why not.

    ``candidate`` is the estimate the refusal rules judged (kept whether or not it stood; the JSON
    shows it only beside a refusal); ``evidence`` what the estimate rests on
    (:class:`LoadedEvidence` or :class:`UnloadedEvidence`).

    Examples
    --------
    >>> from ishm import Estimate
    >>> e = Estimate(4.52, 0.02, None, None, None)
    >>> e.frequency_hz, e.uncertainty_hz, e.candidate_hz
    (4.52, 0.02, None)
    """

    frequency_hz: float | None
    uncertainty_hz: float | None
    reason: str | None
    candidate: Candidate | None
    evidence: object

    @property
    def candidate_hz(self) -> float | None:
        return None if self.candidate is None else self.candidate.frequency_hz

    @property
    def candidate_uncertainty_hz(self) -> float | None:
        return None if self.candidate is None else self.candidate.uncertainty_hz


def _view(part: str, name: str, doc: str) -> property:
    """A read-only attribute of the result that is attribute ``name`` of its part ``part``."""
    return property(lambda self: getattr(getattr(self, part), name), doc=doc)


@dataclass(frozen=True)
class Identification:
    """Result of :func:`ishm.identification.identify`; ``frequency_hz`` is None when the evidence is insufficient.

    Built once from its parts: ``answer`` (what ``frequency_hz``, ``uncertainty_hz``, ``reason``
    and ``candidate_hz`` give: the unloaded estimate when its masses were at hand, else the
    loaded one; ``refers_to`` says which, :data:`UNLOADED` or :data:`LOADED`), the
    ``loaded_estimate`` and the ``unloaded_estimate``.

    Examples
    --------
    >>> import ishm
    >>> result = ishm.identify(ishm.read("runs/"))                          # doctest: +SKIP
    >>> result.frequency_hz, result.uncertainty_hz, result.refers_to        # doctest: +SKIP
    (4.516, 0.023, 'unloaded first bending frequency n1: ...')
    >>> result.loaded["frequency_hz"], result.unloaded_method               # doctest: +SKIP
    (4.46, 'moving-mass fit')
    >>> print(result.summary())                                             # doctest: +SKIP
    """

    answer: Estimate
    refers_to: str
    loaded_estimate: Estimate
    unloaded_estimate: Estimate
    corroboration: object | None = None     # ishm.identification.corroborate.Corroboration

    frequency_hz = _view("answer", "frequency_hz", "The answer, Hz (None: refused).")
    uncertainty_hz = _view("answer", "uncertainty_hz", "The answer's standard uncertainty, Hz.")
    reason = _view("answer", "reason", "Why there is no answer (None when there is one).")
    candidate_hz = _view("answer", "candidate_hz", "The estimate judged for the answer, Hz.")
    candidate_uncertainty_hz = _view("answer", "candidate_uncertainty_hz", "Its uncertainty, Hz.")
    method = _view("_loaded_evidence", "method", "The identification method (one of METHODS).")
    band_hz = _view("_loaded_evidence", "band_hz", "The search band (low, high), Hz.")
    runs = _view("_loaded_evidence", "runs", "Per crossing, a RunEvidence.")
    n_evidence = _view("_loaded_evidence", "n_evidence", "Independent pieces of evidence.")
    n_consistent = _view("_loaded_evidence", "n_consistent", "Pieces of evidence that agree.")
    spectrum_f_hz = _view("_loaded_evidence", "spectrum_f_hz", "Frequencies of the evidence curve, Hz.")
    spectrum = _view("_loaded_evidence", "spectrum", "The campaign's evidence curve.")
    unloaded_hz = _view("unloaded_estimate", "frequency_hz", "The unloaded n1, Hz (None: none).")
    unloaded_uncertainty_hz = _view("unloaded_estimate", "uncertainty_hz", "Its uncertainty, Hz.")
    unloaded_reason = _view("unloaded_estimate", "reason", "Why there is no unloaded estimate.")
    unloaded_method = _view("_unloaded_evidence", "method", "MOVING_MASS or MASS_CORRECTION.")
    added_mass_ratio = _view("_unloaded_evidence", "added_mass_ratio", "The train's mean added-mass ratio.")
    loaded_frequency_spread = _view("_unloaded_evidence", "loaded_frequency_spread",
                                    "The loaded frequency's relative spread over the passage (1σ).")
    unloaded_mass_model = _view("_unloaded_evidence", "mass_model", "What carries the train's mass.")
    mass_uncertainty = _view("_unloaded_evidence", "mass_uncertainty", "The masses' ratio's relative uncertainty.")
    bridge_mass_kg_m = _view("_unloaded_evidence", "bridge_mass_kg_m", "The bridge's mass per length used, kg/m.")
    bridge_mass_from = _view("_unloaded_evidence", "bridge_mass_from", "Given or weighed (how).")
    bridge_mass_rel_uncertainty = _view("_unloaded_evidence", "bridge_mass_rel_uncertainty",
                                        "The weighed mass's relative uncertainty (1σ).")

    @property
    def _loaded_evidence(self) -> LoadedEvidence:
        return self.loaded_estimate.evidence

    @property
    def _unloaded_evidence(self) -> UnloadedEvidence:
        return self.unloaded_estimate.evidence

    @property
    def loaded(self) -> dict:
        """The loaded answer, whichever frequency ``frequency_hz`` is: ``{"frequency_hz",
        "uncertainty_hz", "reason", "candidate_hz", "candidate_uncertainty_hz"}`` (Hz)."""
        e = self.loaded_estimate
        return {"frequency_hz": e.frequency_hz, "uncertainty_hz": e.uncertainty_hz, "reason": e.reason,
                "candidate_hz": e.candidate_hz, "candidate_uncertainty_hz": e.candidate_uncertainty_hz}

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
            "evidence": {"independent": self.n_evidence, "consistent": self.n_consistent,
                         **({"coherence": self.corroboration.to_dict()} if self.corroboration is not None else {})},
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
        """The answer, the loaded and unloaded estimates and each run, as lines of text."""
        lines = self._answer_lines() + self._unloaded_lines()
        if self.corroboration is not None:
            lines.append(self.corroboration.summary())
        lines.append(f"search band {self.band_hz[0]:.2f}-{self.band_hz[1]:.2f} Hz")
        lines += [self._run_line(r) for r in self.runs]
        return "\n".join(lines)

    def _answer_lines(self) -> list:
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
        return lines

    def _unloaded_lines(self) -> list:
        lines = []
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
        return lines

    def _run_line(self, r: RunEvidence) -> str:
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
        return f"  {r.speed_kmh:6.1f} km/h  {label} {pk:>9}  {', '.join(flags + extra)}  [{r.file}]"


def loaded_estimate(evidence: LoadedEvidence, *, frequency_hz=None, uncertainty_hz=None, reason=None,
                    candidate: Candidate | None = None) -> Estimate:
    """The loaded :class:`Estimate`; a refusal drops the runs' speed flags (they need a frequency)."""
    if reason is not None:
        evidence = replace(evidence, runs=tuple(replace(run, speed_flags={}) for run in evidence.runs))
    return Estimate(frequency_hz, uncertainty_hz, reason, candidate, evidence)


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
