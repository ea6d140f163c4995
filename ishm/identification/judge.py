"""Judge a bridge fit: its uncertainty (Hz) and whether the refusal rules let it stand.

The uncertainty of a :class:`~ishm.bridgefit.BridgeFit` estimate combines the jackknife over runs,
half the difference to the power-weighted estimate where the two weightings tell different
stories, the precision of the misfit's curvature (the noise all runs share, which the jackknife
cannot see), the doubt of the bridge's place (:attr:`ishm.bridgefit.BridgeFit.place_rel_std`,
common to all runs too) and, with the axles' dynamic loads in the model, half the difference to
the fit with their weight alone (unless the data reject its estimate as a rival).  The rules of
:mod:`ishm.identification.refusals` then decide.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ishm.identification import refusals
from ishm.identification.refusals import DISTINCT_LEVEL, WEIGHTING_SIGMAS
from ishm.identification.result import Candidate, LoadedEvidence, loaded_estimate
from ishm.identification.spectra import jackknife_std, speed_flags

__all__ = ["FitUncertainty", "Verdict", "fit_uncertainty", "fit_verdict", "model_dependence", "judge_fit",
           "judge_loaded", "rival_p_value", "weight_only_rejected"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class FitUncertainty:
    """The parts of a bridge fit's uncertainty, Hz.

    ``uncertainty_hz`` the total; ``jackknife_hz`` and ``power_weighted_hz`` the two run weightings'
    jackknife standard errors; ``weightings_differ`` whether half their estimates' difference joined;
    ``convex`` whether the misfit's curvature gave a precision; ``place_hz`` the bridge place's part.
    """

    uncertainty_hz: float
    jackknife_hz: float
    power_weighted_hz: float
    weightings_differ: bool
    convex: bool
    place_hz: float


class Verdict(NamedTuple):
    """A fit's uncertainty (Hz) and the reason to refuse it (None: it stands)."""

    uncertainty_hz: float
    reason: str | None


def fit_uncertainty(bf) -> FitUncertainty:
    """The uncertainty of a bridge fit's estimate ``bf.frequency_hz`` and its parts, Hz.

    The estimate weighs each run by its noise (every run equally where the floor is small);
    weighted by their residual power the strongest runs decide.  Where the power-weighted fit
    significantly prefers its own estimate (F test at
    :data:`~ishm.identification.refusals.DISTINCT_LEVEL`) and the two differ by more than
    :data:`~ishm.identification.refusals.WEIGHTING_SIGMAS` combined jackknife errors, the runs do not
    tell one story and half the difference joins.  The total is at least a tenth of the searched
    grid's step.
    """
    from ishm.bridgefit import better_fit_p_value

    f_hat = bf.frequency_hz
    unc_jack = jackknife_std(bf.jackknife_hz)
    unc_power = jackknife_std(bf.power_weighted_jackknife_hz)
    difference = abs(bf.power_weighted_hz - f_hat)
    p = bf.n_parameters + 2                              # T's knots, the dynamic loads' gain, f and ζ
    # the two fits differ in the frequency, the damping and the bridge's place
    power_prefers = better_fit_p_value(bf.power_weighted_unexplained_at_estimate, bf.power_weighted_unexplained,
                                       3, p, bf.power_weighted_dof) <= DISTINCT_LEVEL
    weightings_differ = power_prefers and difference > WEIGHTING_SIGMAS * np.hypot(unc_jack, unc_power)
    unc = float(np.hypot(unc_jack, difference / 2.0)) if weightings_differ else unc_jack
    convex = bool(np.isfinite(bf.curvature_rel_std))
    if convex:
        unc = float(np.hypot(unc, bf.curvature_rel_std * f_hat))
    unc_place = bf.place_rel_std * f_hat
    unc = float(np.hypot(unc, unc_place))
    unc = max(unc, 0.1 * bf.grid_step * f_hat)           # a tenth of the searched grid's step at least
    return FitUncertainty(unc, unc_jack, unc_power, weightings_differ, convex, unc_place)


def fit_verdict(bf, band, max_rel_uncertainty) -> Verdict:
    """Uncertainty of a :class:`~ishm.bridgefit.BridgeFit` estimate, Hz, and the reason to refuse it (or None).

    Raises ValueError for a fit made without its place scan (it has no uncertainty to judge).
    """
    if not np.isfinite(bf.place_rel_std):
        raise ValueError("a bridge fit made without its place scan (BridgeFitOptions(place_doubt=False)) has no "
                         "uncertainty to judge: fit it with place_doubt=True")
    f_hat = bf.frequency_hz
    n_runs = int(np.size(bf.jackknife_hz))
    u = fit_uncertainty(bf)
    unc = u.uncertainty_hz
    p = bf.n_parameters + 2
    reason = (refusals.too_few_jackknife_runs(n_runs, f_hat, unc)
              or refusals.at_band_edge(bf.at_edge, f_hat, band)
              or refusals.misfit_not_convex(u.convex, f_hat)
              or refusals.band_too_narrow(1.0 - bf.second_unexplained, band)
              or refusals.too_little_track(bf.dof, p)
              or refusals.not_distinct(bf, p)
              or refusals.fit_too_uncertain(bf, u, max_rel_uncertainty, n_runs))
    return Verdict(unc, reason)


def model_dependence(bf, unc: float, band, max_rel_uncertainty, loaded=None) -> Verdict:
    """The answer of the fit with the axles' dynamic loads against the fit with their weight alone.

    Two models of the same residuals: where the weight-only fit answers too, their difference is
    how much the answer depends on how the axles' loads are modelled, and half of it joins the
    uncertainty ``unc`` (Hz).  It is not tested against the two fits' own uncertainties first:
    both fit the same residuals, so the noise moves them together and their difference is mostly
    the models'.  A refused weight-only fit is no evidence either way, nor is one whose estimate the
    fit with the dynamic loads rejects (:func:`weight_only_rejected`).

    A fit made without a weight-only fit of its own (the moving-mass fit, given the loaded fit's
    bridge response) carries ``loaded``'s (a fit whose answer stood) relative difference, half of it
    joining ``bf``'s uncertainty likewise.  Without a weight-only fit, or with it refused or
    rejected, nothing is added.  Returns the uncertainty (Hz) and the reason to refuse (or None).
    """
    f_hat = bf.frequency_hz
    source = bf if bf.weight_only is not None else loaded
    if source is None or source.weight_only is None:     # no second model fitted
        return Verdict(unc, None)
    bf_w = source.weight_only
    unc_w, reason_w = fit_verdict(bf_w, band, max_rel_uncertainty)
    if reason_w is not None:
        return Verdict(unc, None)
    if weight_only_rejected(source, bf_w):
        logger.info("the weight-only fit's %.2f Hz is no second reading of the %s %.2f Hz: with the dynamic loads a "
                    "bridge there explains the residual significantly less (p = %.2g)", bf_w.frequency_hz,
                    "estimate's" if source is bf else "loaded fit's", source.frequency_hz, rival_p_value(source, bf_w))
        return Verdict(unc, None)
    rel = abs(bf_w.frequency_hz - source.frequency_hz) / source.frequency_hz
    unc_0, unc = unc, float(np.hypot(unc, rel * f_hat / 2.0))
    return Verdict(unc, refusals.depends_on_load_model(f_hat, unc, unc_0, source is bf, source, bf_w, unc_w, rel,
                                                       max_rel_uncertainty))


def weight_only_rejected(bf, bf_w) -> bool:
    """Whether the fit with the axles' dynamic loads ``bf`` rejects its weight-only fit ``bf_w``'s estimate as a rival.

    Both hold: the estimate lies among the distinctness test's rivals, more than a factor
    :data:`~ishm.bridgefit.RIVAL_RATIO` from ``bf``'s (nearer, the two estimates' difference is the
    models' doubt, however well the noise tells them apart); and :func:`rival_p_value` is at most
    :data:`DISTINCT_LEVEL`.  The weight-only model is nested in ``bf``'s, and its own bridge is one of
    those the test weighs: the weight-only fit then explains significantly less than ``bf`` too.  A
    model that leaves out a term the data need is biased by it, and its estimate is no second reading
    of the answer.
    """
    from ishm.bridgefit import is_rival

    return bool(is_rival(bf_w.frequency_hz, bf.frequency_hz)) and rival_p_value(bf, bf_w) <= DISTINCT_LEVEL


def rival_p_value(bf, bf_w) -> float:
    """The distinctness test's F test (:func:`~ishm.identification.refusals.not_distinct`: all the fit's
    parameters in the numerator) of ``bf``'s estimate against the better of two bridges at ``bf_w``'s
    frequency in ``bf``'s model, the dynamic loads' term with it: ``bf_w``'s own (its damping and place,
    :attr:`~ishm.bridgefit.BridgeFit.unexplained_at_weight_only`) and ``bf``'s (its profile, at its
    damping and place)."""
    from ishm.bridgefit import better_fit_p_value

    on_profile = float(np.interp(np.log(bf_w.frequency_hz), np.log(bf.frequencies_hz), bf.profile))
    unexplained = float(np.fmin(bf.unexplained_at_weight_only, on_profile))      # (fmin passes over a NaN)
    p = bf.n_parameters + 2                              # T's knots, the dynamic loads' gain, f and ζ
    return better_fit_p_value(unexplained, bf.unexplained, p, p, bf.dof)


def judge_fit(bf, band, max_rel_uncertainty, loaded=None) -> Verdict:
    """A bridge fit's uncertainty (Hz) and reason to refuse (or None): :func:`fit_verdict`, then, with the
    axles' dynamic loads in its model, whether their weight alone explains the residual at the
    estimate (:func:`~ishm.identification.refusals.weight_explains_nothing`) and how much it depends
    on that model (:func:`model_dependence`, ``loaded`` the loaded fit whose term a moving-mass fit
    without a weight-only fit carries)."""
    unc, reason = fit_verdict(bf, band, max_rel_uncertainty)
    if reason is None and bf.dynamic_loads:
        reason = refusals.weight_explains_nothing(bf)
        if reason is None:
            unc, reason = model_dependence(bf, unc, band, max_rel_uncertainty, loaded=loaded)
    return Verdict(unc, reason)


def judge_loaded(setup, cancellation, bf):
    """The verdict stage: the loaded :class:`~ishm.identification.result.Estimate` of the bridge fit ``bf``
    to the residuals of ``cancellation`` (:func:`ishm.identification.cancel.cancel`).

    Every run gets its speed flags for the estimate and the fit's bridge place and power-weighted
    estimate in its details; the candidate is the estimate, whether it stands or not.
    """
    start = time.perf_counter()
    f_hat = bf.frequency_hz
    unc, reason = judge_fit(bf, setup.band_hz, setup.max_rel_uncertainty)
    runs = tuple(dataclasses.replace(r, speed_flags=speed_flags(r.speed_kmh, f_hat, setup.span_m,
                                                                setup.crossings[i].train),
                                     details={**r.details, "bridge_shift_m": bf.shift_m,
                                              "power_weighted_estimate_hz": bf.power_weighted_hz})
                 for i, r in enumerate(cancellation.runs))
    # one model is fitted to all the evidence at once, so every piece of it counts as consistent (the
    # consensus baselines count their agreeing pieces; a refused cancellation or fit counts none)
    evidence = LoadedEvidence(setup.method, setup.band_hz, runs, n_evidence=cancellation.n_evidence,
                              n_consistent=cancellation.n_evidence, spectrum_f_hz=bf.frequencies_hz,
                              spectrum=1.0 - bf.profile)
    candidate = Candidate(f_hat, unc)
    if reason:
        estimate = loaded_estimate(evidence, reason=reason, candidate=candidate)
    else:
        estimate = loaded_estimate(evidence, frequency_hz=f_hat, uncertainty_hz=unc, candidate=candidate)
    logger.info("verdict: %.3f ± %.3f Hz %s (%.2f s)", f_hat, unc,
                "stands" if not reason else f"refused: {reason}", time.perf_counter() - start)
    return estimate
