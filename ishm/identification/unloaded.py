"""The unloaded estimate: the bridge's own first bending frequency n1, the train's added mass taken out.

The bogies see the loaded bridge while the train is on the span (the train's mass lowers its
frequency by a few per cent).  The unloaded n1 needs the ratio of the train's to the bridge's
modal mass, which the bogie data alone do not give: the train's model or the unsprung mass per
axle, with the bridge's mass per length given or, with the train's model, weighed from the level
of the bridge's fitted response to the train's weight (:func:`ishm.loading.modal_mass_from_response`).

With cross-run-model the bridge model is fitted again with the axles as moving masses
(:func:`moving_mass`); the other methods, and a weighed bridge whose loaded frequency stays put
over the passage (below :data:`~ishm.identification.refusals.CORRECTION_SPREAD`), correct the loaded
answer by the train's mean added mass (:func:`added_mass_estimate`).

A campaign of several trains carries each run's own: the moving-mass fit's a(t) of each run is that
run's train's, the added-mass ratio the mean over runs of each run's own, and the bridge is weighed
with each run's train (:func:`ishm.loading.modal_mass_from_response`).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass

import numpy as np

from ishm.errors import ParameterError
from ishm.identification import fit, judge, refusals
from ishm.identification.masses import NONE, WEIGH, over_modal_mass, passage
from ishm.identification.refusals import CORRECTION_SPREAD, SELF_WEIGHING_FITS, SELF_WEIGHING_TOL
from ishm.identification.result import (MASS_CORRECTION, MOVING_MASS, NO_LOADED, NO_MASSES, WEIGHED,
                                        WEIGHED_BY_FIT, Candidate, Estimate, UnloadedEvidence)

__all__ = ["MovingMassFit", "estimate_unloaded", "moving_mass", "weigh_each_train", "weighed_moving_mass",
           "self_weighed_moving_mass",
           "masses_decide", "added_mass_estimate"]

logger = logging.getLogger(__name__)

#: A campaign of several trains: how far (relative) each train's own loaded frequency may lie from the fit of
#: all runs (beyond three of its standard errors) for that fit to weigh the bridge and carry its moving masses:
#: the trains' added masses move their loaded frequencies apart by about this much.
FLEET_AGREEMENT = 0.02


@dataclass(frozen=True)
class MovingMassFit:
    """What the moving-mass fits gave: their estimate (Hz) and reason to refuse, how the unloaded estimate
    is to be made (``method``: :data:`~ishm.identification.result.MOVING_MASS`,
    :data:`~ishm.identification.result.MASS_CORRECTION` or None: not decided here) and, where the bridge
    was weighed, its mass per length (kg/m), how, and its relative uncertainty.  The defaults: no fit
    made (``reason`` :data:`~ishm.identification.result.NO_MASSES`)."""

    method: str | None = None
    frequency_hz: float | None = None
    uncertainty_hz: float | None = None
    reason: str | None = NO_MASSES
    bridge_mass_kg_m: float | None = None
    bridge_mass_from: str | None = None
    bridge_mass_rel_uncertainty: float | None = None


def estimate_unloaded(setup, loaded: Estimate, bf=None, cancelled=None) -> Estimate:
    """The unloaded-estimate stage: the unloaded :class:`~ishm.identification.result.Estimate`.

    ``loaded`` is the loaded estimate, ``bf`` the loaded bridge fit and ``cancelled`` the cross-run cancellation it
    was fitted to (None where no fit was made).  Without masses the estimate is None with the
    reason why.  Only the evidence is held against ``max_rel_uncertainty`` (:func:`added_mass_estimate`).
    """
    start = time.perf_counter()
    estimate = _finished(setup, loaded, moving_mass(setup, loaded, bf, cancelled))
    logger.info("unloaded estimate: %s (%.2f s)",
                f"{estimate.frequency_hz:.3f} ± {estimate.uncertainty_hz:.3f} Hz by the {estimate.evidence.method}"
                if estimate.frequency_hz is not None else f"none: {estimate.reason}", time.perf_counter() - start)
    return estimate


def moving_mass(setup, loaded: Estimate, bf, cancelled) -> MovingMassFit:
    """The moving-mass fits of cross-run-model (the masses' kind permitting) after the loaded fit ``bf``.

    Where the moving-force answer stands, its bridge response leaves the dynamic loads' stand-in (no
    weight-only fit again); a refused fit's response (its bridge can sit at the wrong place) is no
    evidence of what the bridge added: the moving-mass model then makes its own weight-only fit, and
    with the bridge's mass not given it weighs the bridge itself (:func:`self_weighed_moving_mass`).
    """
    masses = setup.masses
    if masses.kind == NONE:
        return MovingMassFit()
    if masses.kind == WEIGH and setup.method != "cross-run-model":
        return MovingMassFit(reason=f"the bridge's mass per length is needed: {setup.method} does not weigh the "
                                    "bridge (cross-run-model does, from its fitted response)")
    if bf is None:
        return MovingMassFit()
    span, band, max_rel = setup.span_m, setup.band_hz, setup.max_rel_uncertainty
    too_few = refusals.moving_mass_too_few_runs(np.size(bf.jackknife_hz))   # the moving-mass fit has the same runs
    if too_few:
        return MovingMassFit(MOVING_MASS, reason=too_few)
    reason = loaded.reason
    response = bf.bridge_response_m_s2 if reason is None else None
    if masses.kind == WEIGH:
        used = [c for c, u in zip(setup.crossings, cancelled.used) if u]
        trains = masses.train_of_runs(cancelled.used)
        if isinstance(trains, list) and len({t.name for t in trains}) > 1:
            weighed = weigh_each_train(used, trains, span, band)
            if isinstance(weighed, str):
                return MovingMassFit(reason=weighed)
            disagree = _trains_disagree(bf.frequency_hz, weighed[2])
            if disagree:
                return MovingMassFit(reason=disagree)
            weighed = weighed[:2]
        else:
            weighed = None
        return weighed_moving_mass(bf, response, cancelled, setup.crossings, span, band, max_rel, masses, weighed)
    # the axles as moving masses too: the unloaded frequency from the fit itself
    ratio = masses.axle_mass_ratio(span)
    mass = {"axle_mass_matrices": ratio} if isinstance(ratio, list) else {"axle_mass_ratio": ratio}
    try:
        bf_u = fit.fit_moving_mass(cancelled, setup.crossings, span, band, response=response, **mass)
    except ParameterError as exc:
        return MovingMassFit(MOVING_MASS, reason=str(exc))
    unc_u, reason_u = judge.judge_fit(bf_u, band, max_rel, loaded=bf if reason is None else None)
    if reason is not None and reason_u is None:
        reason_u = masses_decide(bf_u, cancelled, setup.crossings, span, band)
    return MovingMassFit(MOVING_MASS, bf_u.frequency_hz, unc_u, reason_u)


def masses_decide(bf_u, cancelled, crossings, span, band):
    """Why a moving-mass answer cannot stand where the loaded fit refused (or None when it can).

    The two fits see the same residuals with nearly the same model; the masses add no free
    parameter.  So where the loaded fit could not tell the bridge, the moving-mass fit settles it
    only if the masses themselves explain the residuals significantly better than the same fit
    without them (:func:`~ishm.identification.refusals.masses_do_not_decide`), as on short spans,
    where the loaded frequency swings over the passage.
    """
    try:
        # its misfit alone, but searched as the moving-mass fit was (over every place)
        bf_0 = fit.fit_moving_mass(cancelled, crossings, span, band)
    except ParameterError as exc:
        return f"the loaded fit refused, and the same fit without the masses, to test theirs, failed: {exc}"
    return refusals.masses_do_not_decide(bf_u, bf_0)


def weigh_each_train(crossings, trains, span, band):
    """The bridge weighed from the runs of each train fitted alone, for a campaign of several trains.

    One fitted transmissibility T cannot be of several trains' bogies (their levels and phases
    differ), so the fit of all runs weighs no bridge.  Each train's runs (by name, ``trains`` the
    model of each of ``crossings``) are cancelled across and fitted on their own
    (:func:`ishm.crossrun.cancel_track`, :func:`ishm.identification.fit.fit_loaded`) and weighed with
    their own models (:func:`ishm.loading.modal_mass_from_response`).  The modal mass is the
    geometric mean over the trains weighed; the relative standard error of its log combines their
    jackknifes and the standard error of their mean.  ``span`` in m, ``band`` (Hz) the search band.
    Returns ``(modal mass kg, relative standard error, fits)`` with ``fits`` each train's own fit (name,
    loaded frequency Hz, its jackknife standard error Hz), or why the bridge was not weighed (a str).
    """
    from ishm.crossrun import cancel_track
    from ishm.loading import modal_mass_from_response

    names = [t.name for t in trains]
    logs, jacks, why, fits = [], [], [], []
    for name in dict.fromkeys(names):
        runs = [c for c, n in zip(crossings, names) if n == name]
        own = [t for t, n in zip(trains, names) if n == name]
        too_few = refusals.too_few_crossings(len(runs))
        if too_few:
            why.append(f"{name}: {too_few}")
            continue
        try:
            cc = cancel_track(runs, max_frequency_hz=3.0 * band[1])
            bf = fit.fit_loaded(cc, runs, span, band)
            modal, jack = modal_mass_from_response(bf.transmissibility, [c for c, u in zip(runs, cc.used) if u],
                                                   [t for t, u in zip(own, cc.used) if u], bf.frequency_hz)
        except ParameterError as exc:
            why.append(f"{name}: {exc}")
            continue
        logger.info("the bridge weighed from the %d runs of %s alone: %.0f kg/m ± %.0f %% (jackknife)",
                    len(runs), name, 2.0 * modal / span, 100 * jack)
        logs.append(np.log(modal))
        jacks.append(jack)
        n_jack = np.size(bf.jackknife_hz)
        fits.append((name, bf.frequency_hz, float(np.sqrt((n_jack - 1) / n_jack * np.sum(
            (bf.jackknife_hz - np.mean(bf.jackknife_hz)) ** 2)))))
    if not logs:
        return ("the bridge was not weighed: the crossings are of several trains, whose bogies one fitted "
                "transmissibility cannot describe, and no train's runs weighed it alone (" + "; ".join(why)
                + "): give the bridge's mass per length")
    if why:
        logger.info("the bridge not weighed by the runs of %s", "; ".join(why))
    n = len(logs)
    spread = float(np.std(logs, ddof=1) / np.sqrt(n)) if n > 1 else 0.0
    return float(np.exp(np.mean(logs))), float(np.hypot(np.sqrt(np.sum(np.square(jacks))) / n, spread)), fits


def _trains_disagree(f_hz: float, fits) -> str | None:
    """Why the fit of all runs at ``f_hz`` (Hz) is no bridge of the trains' own fits ``fits`` ((name,
    frequency Hz, jackknife standard error Hz) per train), or None: each train's own loaded
    frequency must lie within :data:`FLEET_AGREEMENT` (their added masses differ) or three of
    its standard errors of it."""
    far = [f"{name} {f:.2f} Hz" for name, f, se in fits
           if abs(f - f_hz) > max(FLEET_AGREEMENT * f_hz, 3.0 * se)]
    if not far:
        return None
    return (f"the runs of each train fitted alone put the bridge elsewhere ({', '.join(far)}) than all runs together "
            f"({f_hz:.2f} Hz): the trains do not tell one story, so neither the bridge's weight nor its moving "
            "masses can be told")


def weighed_moving_mass(bf, response, cancelled, crossings, span, band, max_rel_uncertainty, weigh,
                        weighed=None) -> MovingMassFit:
    """The moving-mass fit with the bridge weighed from its own response (its mass per length not given).

    The fitted level of the bridge's response to the train's weight, against the level the train's
    model (``weigh``, :class:`~ishm.identification.masses.Masses`) passes from rail to bogie, gives
    the modal mass (:func:`ishm.loading.modal_mass_from_response`), and the moving-mass fit uses it.
    The loaded fit weighs the bridge where it answered (``response`` its bridge response, m/s²); a
    refused fit's level belongs to a candidate that may sit in another valley, so there the
    moving-mass fit weighs the bridge itself (:func:`self_weighed_moving_mass`).  The moving-force
    fit's level is that of the loaded mode, P/(M + m_a), and the weighing takes the train's added
    modal mass m_a off.  The mass's uncertainty is the jackknife over runs combined with the
    weighing's model uncertainty (:data:`ishm.loading.WEIGHING_MODEL_STD`).  ``weighed``, the modal
    mass (kg) and its relative standard error, is a weighing made already (a campaign of several
    trains, :func:`weigh_each_train`); the moving-mass fit then uses it whether or not the loaded fit
    answered (without its response, it makes its own weight-only fit and must show that the masses
    decide, :func:`masses_decide`).
    """
    from ishm.loading import WEIGHING_MODEL_STD, modal_mass_from_response

    if weighed is None and response is None:
        return self_weighed_moving_mass(bf, cancelled, crossings, span, band, max_rel_uncertainty, weigh)
    if weighed is None:
        used = [c for c, u in zip(crossings, cancelled.used) if u]
        try:
            modal, jack = modal_mass_from_response(bf.transmissibility, used, weigh.train_of_runs(cancelled.used),
                                                   bf.frequency_hz)
        except ParameterError as exc:
            return MovingMassFit(reason=f"the bridge was not weighed: {exc}")
    else:
        modal, jack = weighed
    bridge = {"bridge_mass_kg_m": 2.0 * modal / span, "bridge_mass_from": WEIGHED,
              "bridge_mass_rel_uncertainty": float(np.hypot(jack, WEIGHING_MODEL_STD))}
    # where the loaded frequency stays put over the passage, the loaded answer corrected by the train's
    # mean added mass describes the mass effect as well as the fit that models its change, for a
    # fraction of the cost (:func:`added_mass_estimate` makes it)
    _, spreads = passage(crossings, weigh.axle_mass, bridge["bridge_mass_kg_m"], bf.frequency_hz)
    if spreads and float(np.mean(spreads)) < CORRECTION_SPREAD:
        return MovingMassFit(MASS_CORRECTION, **bridge)
    ratio = over_modal_mass(weigh.axle_mass, modal)
    try:
        bf_u = fit.fit_moving_mass(cancelled, crossings, span, band, response=response, axle_mass_matrices=ratio)
    except ParameterError as exc:
        return MovingMassFit(MOVING_MASS, reason=str(exc), **bridge)
    unc_u, reason_u = judge.judge_fit(bf_u, band, max_rel_uncertainty, loaded=bf if response is not None else None)
    if response is None and reason_u is None:
        reason_u = masses_decide(bf_u, cancelled, crossings, span, band)
    return MovingMassFit(MOVING_MASS, bf_u.frequency_hz, unc_u, reason_u, **bridge)


def self_weighed_moving_mass(bf, cancelled, crossings, span, band, max_rel_uncertainty, weigh) -> MovingMassFit:
    """The moving-mass fit weighing the bridge itself, where the loaded fit ``bf`` refused.

    A refused loaded fit's level only starts the search: the moving-mass fit is made with the mass
    it gives, its own fitted level weighs the bridge again (its mode is the unloaded one:
    :func:`ishm.loading.modal_mass_from_response` with ``loaded=False``), and the fit is made again
    with that mass until the two agree within :data:`~ishm.identification.refusals.SELF_WEIGHING_TOL`
    (at most :data:`~ishm.identification.refusals.SELF_WEIGHING_FITS` fits).  Where it swings without
    settling but the masses the fits' own levels gave stay within
    :data:`ishm.loading.WEIGHING_MODEL_STD` of each other in log, it has settled as far as the
    weighing can tell: the last fit stands, with half the masses' swing in the mass's uncertainty
    and half its frequencies' swing in the answer's.  The answer is then judged by its own verdict
    (:func:`~ishm.identification.judge.judge_fit`) and only if the masses themselves explain the
    residuals significantly better than the same fit without them (:func:`masses_decide`).
    """
    from ishm.loading import WEIGHING_MODEL_STD, modal_mass_from_response

    used = [c for c, u in zip(crossings, cancelled.used) if u]
    trains = weigh.train_of_runs(cancelled.used)    # each run's own train's model
    try:
        modal, _ = modal_mass_from_response(bf.transmissibility, used, trains, bf.frequency_hz)
    except ParameterError as exc:
        return MovingMassFit(reason=f"the bridge was not weighed: the loaded fit refused, and its candidate's level "
                                    f"gives no mass to start from: {exc}")
    tried = []                                                    # (mass per length the fit used, its answer)

    def listed() -> str:
        return ", ".join(f"{mu:.0f} kg/m: {f:.2f} Hz" for mu, f in tried)

    weighed = modal
    swing = None                                     # (log mass range, frequency range, Hz) of a weighing that swung
    for _ in range(SELF_WEIGHING_FITS):
        ratio = over_modal_mass(weigh.axle_mass, modal)
        try:
            bf_u = fit.fit_moving_mass(cancelled, crossings, span, band, axle_mass_matrices=ratio)
            weighed, jack = modal_mass_from_response(bf_u.transmissibility, used, trains, bf_u.frequency_hz,
                                                     loaded=False)
        except ParameterError as exc:
            before = f"{listed()}, " if tried else ""
            return MovingMassFit(reason=(
                f"the bridge was not weighed by the moving-mass fit (the loaded fit refused; {before}then "
                f"{2.0 * modal / span:.0f} kg/m): {exc}"))
        tried.append((2.0 * modal / span, bf_u.frequency_hz))
        if abs(np.log(weighed / modal)) <= SELF_WEIGHING_TOL:
            break
        modal = weighed
    else:
        # the masses the fits' own levels gave (the first fit's came from the refused candidate's): where they
        # swing by less than the weighing's own model uncertainty, half the swing joins the uncertainties
        own = np.log([mu for mu, _ in tried[1:]] + [2.0 * weighed / span])
        freqs = [f for _, f in tried[1:]]
        unsettled = refusals.weighing_does_not_settle(own, freqs, WEIGHING_MODEL_STD, listed(), 2.0 * weighed / span)
        if unsettled:
            return MovingMassFit(reason=unsettled)
        swing = (float(own.max() - own.min()), float(max(freqs) - min(freqs)))
        modal = tried[-1][0] * span / 2.0                       # the mass the last fit was made with
    mass_unc = float(np.hypot(jack, WEIGHING_MODEL_STD))
    if swing is not None:
        mass_unc = float(np.hypot(mass_unc, swing[0] / 2.0))
    bridge = {"bridge_mass_kg_m": 2.0 * modal / span, "bridge_mass_from": WEIGHED_BY_FIT,
              "bridge_mass_rel_uncertainty": mass_unc}
    unc_u, reason_u = judge.judge_fit(bf_u, band, max_rel_uncertainty)
    if reason_u is None and swing is not None:
        unc_u = float(np.hypot(unc_u, swing[1] / 2.0))
        reason_u = refusals.weighing_swing_too_uncertain(bf_u.frequency_hz, unc_u, swing[0], listed(),
                                                         max_rel_uncertainty)
    if reason_u is None:
        reason_u = masses_decide(bf_u, cancelled, crossings, span, band)
    return MovingMassFit(MOVING_MASS, bf_u.frequency_hz, unc_u, reason_u, **bridge)


def _finished(setup, loaded: Estimate, fitted: MovingMassFit) -> Estimate:
    """The unloaded estimate of the masses of ``setup`` from the moving-mass fits' outcome ``fitted``."""
    masses = setup.masses
    if masses.kind == NONE:
        reason = NO_MASSES if masses.no_model_why is None else f"{masses.no_model_why}; {NO_MASSES}"
        return Estimate(None, None, reason, None, UnloadedEvidence())
    if masses.bridge_mass_kg_m is not None:
        bridge = (masses.bridge_mass_kg_m, "given", fitted.bridge_mass_rel_uncertainty)
    elif fitted.bridge_mass_kg_m is None:            # not weighed: the reason says why
        why = fitted.reason
        if why == NO_MASSES:                           # no bridge fit was made
            why = ("the bridge's mass per length was not given, and without a bridge fit it was not weighed"
                   + (f": {loaded.reason}" if loaded.reason else ""))
        return Estimate(None, None, why, None, UnloadedEvidence(method=fitted.method, mass_model=masses.mass_model,
                                                               mass_uncertainty=float(masses.mass_uncertainty)))
    else:
        bridge = (fitted.bridge_mass_kg_m, fitted.bridge_mass_from, fitted.bridge_mass_rel_uncertainty)
    # the weighed mass's uncertainty joins the user's of the masses' ratio
    total = float(np.hypot(masses.mass_uncertainty, bridge[2] or 0.0))
    evidence = UnloadedEvidence(method=fitted.method, mass_model=masses.mass_model, mass_uncertainty=total,
                                bridge_mass_kg_m=bridge[0], bridge_mass_from=bridge[1],
                                bridge_mass_rel_uncertainty=bridge[2])
    return added_mass_estimate(loaded, fitted, setup.crossings, masses.axle_mass, evidence, setup.max_rel_uncertainty)


def added_mass_estimate(loaded: Estimate, fitted: MovingMassFit, crossings, axle_mass, evidence: UnloadedEvidence,
                        max_rel_uncertainty: float) -> Estimate:
    """The unloaded estimate with the train's added mass on the bridge of ``evidence.bridge_mass_kg_m`` (kg/m).

    ``axle_mass`` is the unsprung mass per axle (kg) or, per crossing, a function of frequency
    (Hz) giving the axles' mass matrix (kg, the train's apparent mass): then the ratio is taken
    where the loaded bridge vibrates: at f_u/sqrt(1 + r) from the moving-mass estimate f_u, or at the
    loaded answer (or its candidate) when there is none.  The added-mass ratio of
    :mod:`ishm.loading` is computed for every crossing with its own train geometry and instrumented
    bogies, and averaged.  With the moving-mass fit its estimate is the answer
    (:func:`_moving_mass_estimate`); otherwise the loaded answer is corrected by the ratio, with the
    loaded frequency's spread over the passage (the correction's model error) and the masses' own
    uncertainty (``evidence.mass_uncertainty``, relative, of their ratio: (f/2)·r/(1 + r) per unit)
    in its uncertainty.
    """
    from ishm.loading import unloaded_frequency

    at_hz = next((f for f in (fitted.frequency_hz, loaded.frequency_hz, loaded.candidate_hz) if f is not None), None)
    if isinstance(axle_mass, list) and at_hz is None:
        return Estimate(None, None, "no frequency was identified at which to weigh the train's apparent mass", None,
                        evidence)
    ratios, spreads = passage(crossings, axle_mass, evidence.bridge_mass_kg_m, at_hz)
    if ratios and isinstance(axle_mass, list) and fitted.frequency_hz is not None:
        # the train's apparent mass where the loaded bridge vibrates: one fixed-point step from the unloaded f
        at_hz = at_hz / np.sqrt(1.0 + float(np.mean(ratios)))
        ratios, spreads = passage(crossings, axle_mass, evidence.bridge_mass_kg_m, at_hz)
    if not ratios:
        return Estimate(None, None, "no crossing has an instrumented bogie of its train geometry: the added mass "
                                    "cannot be placed", None, evidence)
    ratio, spread = float(np.mean(ratios)), float(np.mean(spreads))
    scale = unloaded_frequency(1.0, ratio)
    # f_u ∝ sqrt(1 + r) and r ∝ the masses' ratio: its relative uncertainty ε moves f_u by (f_u/2)·r/(1 + r)·ε
    masses_rel = 0.5 * ratio / (1.0 + ratio) * evidence.mass_uncertainty
    evidence = dataclasses.replace(evidence, added_mass_ratio=ratio, loaded_frequency_spread=spread)
    if fitted.method == MOVING_MASS:
        whose = "train's" if isinstance(axle_mass, list) else "wheelsets'"
        return _moving_mass_estimate(loaded, fitted, evidence, scale, spread, masses_rel, whose, max_rel_uncertainty)
    if loaded.frequency_hz is None:
        return Estimate(fitted.frequency_hz, fitted.uncertainty_hz, NO_LOADED, None, evidence)
    # the loaded frequency's own change over the passage is the correction's model error
    unloaded = loaded.frequency_hz * scale
    uncertainty = float(np.sqrt((loaded.uncertainty_hz * scale) ** 2 + (spread * unloaded) ** 2
                                + (masses_rel * unloaded) ** 2))
    return Estimate(unloaded, uncertainty, None, None, dataclasses.replace(evidence, method=MASS_CORRECTION))


def _moving_mass_estimate(loaded, fitted, evidence, scale, spread, masses_rel, whose, max_rel_uncertainty):
    """The moving-mass fit's unloaded estimate, judged.

    The loaded answer corrected by the added-mass ratio (``scale``) is a second model of the same
    mass effect, and half their difference joins the fit's uncertainty when the loaded fit answered
    (a refused one's candidate can sit in another valley).  Only that evidence is held against
    ``max_rel_uncertainty``; the loaded frequency's spread over the passage and the masses' doubt
    (``masses_rel``) widen the answer's uncertainty without refusing it.
    """
    f_u, unc_u = fitted.frequency_hz, fitted.uncertainty_hz
    if f_u is None or fitted.reason is not None:
        return Estimate(None, None, f"the moving-mass fit: {fitted.reason}",
                        None if f_u is None else Candidate(f_u, unc_u), evidence)
    if loaded.frequency_hz is None:
        models, second = 0.0, "the loaded fit refused, so there is no second model"
    else:
        corrected = loaded.frequency_hz * scale
        models = (f_u - corrected) / 2.0
        second = f"the loaded answer corrected by the {whose} added mass gives {corrected:.2f} Hz"
    # the evidence: the fit's own uncertainty (with the load-model term) and the two mass models' disagreement
    evidence_hz = float(np.hypot(unc_u, models))
    refusal = refusals.moving_mass_too_uncertain(f_u, unc_u, evidence_hz, second, loaded.frequency_hz is not None,
                                                 max_rel_uncertainty)
    if refusal:
        return Estimate(None, None, refusal, Candidate(f_u, evidence_hz), evidence)
    # the model of the mass effect (frozen positions, constant loads) is uncertain by about the change of
    # frequency it makes over the passage, and the masses by theirs
    unc = float(np.sqrt(evidence_hz ** 2 + (spread * f_u) ** 2 + (masses_rel * f_u) ** 2))
    return Estimate(f_u, unc, fitted.reason, None, evidence)
