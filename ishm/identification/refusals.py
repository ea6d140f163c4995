"""Every rule by which identification refuses to answer, with its threshold.

Each rule is a function that returns the reason to refuse (a sentence saying what was found and,
where there is one, what to do) or None when the rule does not refuse.  The stages call them in
their order; the first rule that refuses gives the reason.  Thresholds are the named constants
below (``max_rel_uncertainty``, ``max_chance`` and ``max_spread`` are the user's, given to
:func:`ishm.identification.identify`).  :data:`RULES` lists the rules by stage.
"""

from __future__ import annotations

import numpy as np

from ishm.distributions import chi2_sf, f_sf

__all__ = ["RULES", "CROSS_RUN_LEVEL", "DISTINCT_LEVEL", "MIN_CROSS_RUN_RUNS", "MIN_JACKKNIFE_RUNS",
           "MIN_SPARE_DOF", "CORRECTION_SPREAD", "SELF_WEIGHING_TOL", "SELF_WEIGHING_FITS", "WEIGHTING_SIGMAS",
           "SIGNIFICANCE", "OFF_BRIDGE_LEVEL", "MIN_AGREEING_SHARE", "MIN_PIECES"]

#: Level of the per-run test that the cross-run residual on the bridge exceeds its control floor.
CROSS_RUN_LEVEL = 1e-3
#: Level of the test that the best bridge model explains the residuals better than any other >10 % away
#: (and of the tests of the power-weighted fit, of the masses and of the axles' weight at the estimate, which
#: use the same F statistic).
DISTINCT_LEVEL = 0.05
#: Below this combined p-value (but above :data:`CROSS_RUN_LEVEL`) the runs show an excess over the track
#: floor too weak to answer: the refusal then says how many runs of the same strength would decide.
HINT_LEVEL = 0.05
#: Crossings the cross-run methods need at all: each run's track is predicted from the others'.
MIN_CROSS_RUN_RUNS = 3
#: Runs an estimate's jackknife must have for the estimate to be answered: with 3 the jackknife's
#: standard error has 2 degrees of freedom (it falls below a third of the truth one time in ten).
MIN_JACKKNIFE_RUNS = 4
#: Degrees of freedom of the fitted track the bridge fit must have beyond its parameters.
MIN_SPARE_DOF = 2
#: With the bridge weighed: below this spread of the loaded frequency over the passage (1σ, relative;
#: :func:`ishm.loading.loaded_frequency_spread`) the unloaded estimate is the loaded answer corrected by
#: the train's mean added mass, above it the moving-mass fit, which models the change and costs more
#: than the loaded fit.
CORRECTION_SPREAD = 0.01
#: The moving-mass fit's own weighing has settled when the mass its level gives is within this relative
#: difference of the mass it was fitted with (small against :data:`ishm.loading.WEIGHING_MODEL_STD`).
SELF_WEIGHING_TOL = 0.02
#: The moving-mass fits its own weighing may take to settle.
SELF_WEIGHING_FITS = 4
#: The two run weightings of the bridge fit differ when their estimates are this many combined jackknife
#: standard errors apart.
WEIGHTING_SIGMAS = 2.0
#: Level of the test that a run shows bridge-induced power at all (aligned-residual).
SIGNIFICANCE = 0.01
#: Level of the test that a consensus line is stronger on the bridge than on the approach.
OFF_BRIDGE_LEVEL = 0.01
#: The share of the independent estimates that must agree (consensus methods).
MIN_AGREEING_SHARE = 0.5
#: Independent estimates the consensus methods need.
MIN_PIECES = 2


# ---------------------------------------------------------------- the cross-run cancellation
def too_few_crossings(n_crossings: int) -> str | None:
    """Fewer crossings than the cross-run cancellation needs (:data:`MIN_CROSS_RUN_RUNS`): protects
    against a residual that is no residual (a run predicted from too few others)."""
    if n_crossings >= MIN_CROSS_RUN_RUNS:
        return None
    return (f"{n_crossings} crossing(s): the cross-run method needs at least {MIN_CROSS_RUN_RUNS} "
            f"crossings of the bridge over the same track ({MIN_JACKKNIFE_RUNS} to answer; or choose "
            "another --method)")


def no_cancellation(error) -> str:
    """The cancellation failed (records too short for it): the data cannot tell."""
    return f"no cross-run cancellation: {error}"


def too_few_share_the_track(n_used: int, n_crossings: int, notes) -> str | None:
    """Fewer than :data:`MIN_CROSS_RUN_RUNS` runs whose track matches the others': protects against
    cancelling one track with another's."""
    if n_used >= MIN_CROSS_RUN_RUNS:
        return None
    return (f"only {n_used} of {n_crossings} runs share the track "
            f"(at least {MIN_CROSS_RUN_RUNS} needed, {MIN_JACKKNIFE_RUNS} to answer): " + "; ".join(notes))


def run_shows_no_bridge(ratio: float, p_value: float) -> str | None:
    """A run whose residual power on the bridge does not exceed its control window's (F test at
    :data:`CROSS_RUN_LEVEL`) is no evidence: protects against taking the floor for the bridge."""
    if not p_value > CROSS_RUN_LEVEL:
        return None
    return (f"no significant bridge-induced residual (power ratio {ratio:.1f} to the "
            f"control window, p = {p_value:.2g})")


def campaign_shows_no_bridge(p_values, n_crossings: int, notes: str) -> str | None:
    """The used runs' evidence tests combined (Fisher's method: −2·Σ ln p is χ² with 2·n degrees of
    freedom where no run has a bridge) do not reach :data:`CROSS_RUN_LEVEL`: the campaign as a whole
    shows nothing above the floor.  Protects against fitting a bridge to the floor; unlike a count of
    runs significant on their own, it lets a response below one run's floor add up over the runs.
    The reason says how many runs of the same strength would decide, where more would."""
    p = np.clip(np.asarray(p_values, dtype=float), 1e-300, 1.0)
    if p.size < MIN_CROSS_RUN_RUNS:
        return (f"only {p.size} of {n_crossings} runs have a control window to measure the track floor "
                f"(at least {MIN_CROSS_RUN_RUNS} needed, {MIN_JACKKNIFE_RUNS} to answer)"
                + (f"; {notes}" if notes else ""))
    statistic = float(-2.0 * np.log(p).sum())
    combined = float(chi2_sf(2 * p.size, statistic))
    if combined <= CROSS_RUN_LEVEL:
        return None
    per_run = statistic / p.size
    if combined <= HINT_LEVEL:                # an excess over the floor, too weak yet: more runs would decide
        needed = p.size
        while needed < 10_000 and chi2_sf(2 * needed, per_run * needed) > CROSS_RUN_LEVEL:
            needed += 1
        more = (f"if that excess is the bridge's, about {needed} runs of the same strength would decide "
                f"({needed - p.size} more)" if needed < 10_000 else
                "far more runs than a campaign holds would be needed")
    else:
        more = (f"no more than the floor's own scatter (p > {HINT_LEVEL:g}): no sign of a bridge response, "
                "more runs would decide only one below this floor")
    n_sig = int(np.count_nonzero(p <= CROSS_RUN_LEVEL))
    return (f"the runs show no bridge-induced response above the track floor: combined over {p.size} runs "
            f"(of {n_crossings}; {n_sig} significant on its own) p = {combined:.2g}, more than "
            f"{CROSS_RUN_LEVEL:g}; {more}" + (f"; {notes}" if notes else ""))


def too_few_evidence_runs(n_evidence: int, n_crossings: int, notes: str) -> str | None:
    """cross-run-spectrum: fewer than :data:`MIN_CROSS_RUN_RUNS` runs with bridge evidence of their own
    (its estimate sums the evidence runs' spectra): too little to go on."""
    if n_evidence >= MIN_CROSS_RUN_RUNS:
        return None
    return (f"only {n_evidence} of {n_crossings} runs show bridge-induced response above the "
            f"track floor (at least {MIN_CROSS_RUN_RUNS} needed, {MIN_JACKKNIFE_RUNS} to answer)"
            + (f"; {notes}" if notes else ""))


# ---------------------------------------------------------------- the bridge fit's verdict
def no_bridge_fit(error) -> str:
    """The bridge fit failed (e.g. too little track on the approach): nothing to judge."""
    return f"no bridge fit: {error}"


def too_few_jackknife_runs(n_runs: int, f_hat: float, unc: float) -> str | None:
    """An estimate from fewer than :data:`MIN_JACKKNIFE_RUNS` runs: protects against a jackknife of too
    few degrees of freedom stating too small an uncertainty (the estimate is kept as the candidate)."""
    if n_runs >= MIN_JACKKNIFE_RUNS:
        return None
    return (f"only {n_runs} runs in the estimate: its uncertainty, a jackknife over runs, needs at least "
            f"{MIN_JACKKNIFE_RUNS} to be trusted (with {n_runs} it has {n_runs - 1} degrees of freedom; the estimate "
            f"{f_hat:.2f} ± {unc:.2f} Hz is kept as the candidate): add crossings of the bridge")


def at_band_edge(at_edge: bool, f_hat: float, band: tuple) -> str | None:
    """The best-fitting frequency (or a leave-one-out one) at an edge of the search band: protects
    against answering a minimum that lies outside the band."""
    if not at_edge:
        return None
    return (f"the best-fitting bridge frequency ({f_hat:.2f} Hz, or one with a run left out) lies at an "
            f"edge of the search band {band[0]:.2f}-{band[1]:.2f} Hz: no minimum inside it (widen the band "
            "with --band if the bridge may lie outside)")


def misfit_not_convex(convex: bool, f_hat: float) -> str | None:
    """The misfit is not convex at the estimate: the precision the noise allows cannot be stated."""
    if convex:
        return None
    return (f"the misfit is not convex at the estimate {f_hat:.2f} Hz: the precision the noise allows "
            "cannot be stated (the uncertainty given leaves it out)")


def band_too_narrow(rival_explained: float, band: tuple) -> str | None:
    """No candidate more than 10 % away in the band (``rival_explained`` not finite): distinctness
    cannot be tested."""
    if np.isfinite(rival_explained):
        return None
    return (f"the search band {band[0]:.2f}-{band[1]:.2f} Hz is too narrow to test that the estimate is "
            "distinct (no candidate more than 10 % away): widen it")


def too_little_track(dof: float, n_parameters: int) -> str | None:
    """Fewer than :data:`MIN_SPARE_DOF` degrees of freedom of fitted track beyond the model's parameters."""
    if not dof - n_parameters < MIN_SPARE_DOF:
        return None
    return (f"too little fitted track ({dof:.0f} degrees of freedom for {n_parameters} model parameters): add runs "
            "or longer records")


def not_distinct(bf, n_parameters: int) -> str | None:
    """The best bridge explains the residuals no better than the best one more than 10 % away, at the
    fitted place or any other of the place search (F test at :data:`DISTINCT_LEVEL`, all the parameters
    in the numerator: conservative): protects against an answer that a rival fits as well."""
    from ishm.bridgefit import better_fit_p_value

    p, dof, f_hat = n_parameters, bf.dof, bf.frequency_hz
    explained, other = 1.0 - bf.unexplained, 1.0 - bf.second_unexplained
    p_value = better_fit_p_value(bf.second_unexplained, bf.unexplained, p, p, dof) if bf.unexplained > 0 else 0.0
    if not p_value > DISTINCT_LEVEL:
        return None
    moved = bf.second_shift_m - bf.shift_m
    where = (f"{bf.second_frequency_hz:.2f} Hz with the bridge {abs(moved):.1f} m "
             f"{'further on' if moved > 0 else 'back'} from the fitted place: place and frequency trade off; "
             if np.isfinite(moved) and abs(moved) >= 0.05 else
             f"{bf.second_frequency_hz:.2f} Hz; " if np.isfinite(bf.second_frequency_hz) else "")
    return (f"no distinct bridge frequency: a bridge at {f_hat:.2f} Hz explains {100 * explained:.0f} % of "
            f"the residual on the bridge, the best one more than 10 % away {100 * other:.0f} % "
            f"({where}p = {p_value:.2f})" + _runs_that_would_distinguish(bf, p))


def weight_explains_nothing(bf) -> str | None:
    """A bridge at the estimate's frequency driven by the axles' weight alone must explain the
    residual: F test against no bridge at all at :data:`DISTINCT_LEVEL`, all the weight-only fit's
    parameters in the numerator, for the better of two such bridges: the estimate's own (its damping
    and place, :attr:`~ishm.bridgefit.BridgeFit.weight_unexplained`) and the weight-only fit's at that
    frequency (its profile, at its own damping and place).  The weight is the load every bridge
    feels; an estimate that only the dynamic loads' stand-in (with its free gain) explains is not
    the bridge's.  None without a weight-only fit."""
    from ishm.bridgefit import better_fit_p_value

    bf_w = bf.weight_only
    if bf_w is None:
        return None
    on_profile = float(np.interp(np.log(bf.frequency_hz), np.log(bf_w.frequencies_hz), bf_w.profile))
    unexplained = float(np.fmin(bf.weight_unexplained, on_profile))      # (fmin passes over a NaN: not computed)
    if not unexplained > 0:                          # nothing left unexplained: the weight explains it all
        return None
    p = bf_w.n_parameters + 2
    p_value = better_fit_p_value(1.0, unexplained, p, p, bf_w.dof)
    if p_value <= DISTINCT_LEVEL:
        return None
    return (f"the axles' weight does not explain the estimate: a bridge at {bf.frequency_hz:.2f} Hz explains the "
            f"residual only through the axles' dynamic loads (the bogies' acceleration standing for them, with "
            f"a free gain); driven by their weight alone, a bridge at that frequency explains "
            f"{100 * (1 - unexplained):.0f} % of it (p = {p_value:.2f} against no bridge), and the weight alone fits "
            f"best at {bf_w.frequency_hz:.2f} Hz")


def _runs_that_would_distinguish(bf, n_parameters: int) -> str:
    """How many runs like the campaign's (the fitted track's degrees of freedom growing with them) would
    make the distinctness test of :func:`not_distinct` pass, if the estimate's edge over the rival is
    real; empty where the rival fits as well or better, or more than 200 runs would be needed."""
    from ishm.bridgefit import better_fit_p_value

    n_runs = int(np.size(bf.jackknife_hz))
    if n_runs < 1 or not bf.second_unexplained > bf.unexplained:
        return ""
    for n in range(n_runs + 1, 201):
        if better_fit_p_value(bf.second_unexplained, bf.unexplained, n_parameters, n_parameters,
                              bf.dof * n / n_runs) <= DISTINCT_LEVEL:
            return f"; if its edge is real, about {n} runs like these would tell the two apart ({n - n_runs} more)"
    return ""


def fit_too_uncertain(bf, u, max_rel_uncertainty: float, n_runs: int = 0) -> str | None:
    """The fit's uncertainty ``u.uncertainty_hz`` (:class:`ishm.identification.judge.FitUncertainty`)
    exceeds ``max_rel_uncertainty`` of the estimate: the reason names the bridge's place where its doubt
    is the larger part (more than 1/√2 of the total), else the runs' disagreement and how many runs
    (``n_runs`` in the estimate) would bring it within the limit."""
    f_hat, unc, unc_place = bf.frequency_hz, u.uncertainty_hz, u.place_hz
    if not unc > max_rel_uncertainty * f_hat:
        return None
    if unc_place > unc / np.sqrt(2.0):
        lo, hi = bf.place_range_hz
        return (f"the bridge's place is uncertain: with the bridge anywhere within the place search, "
                f"frequencies from {lo:.2f} to {hi:.2f} Hz fit about as well as {f_hat:.2f} Hz at the fitted "
                f"place, and the estimate's uncertainty "
                f"is {unc:.2f} Hz ({100 * unc / f_hat:.1f} %, more than {100 * max_rel_uncertainty:g} %; "
                "the runs share the GPS error of their entry times)")
    if u.weightings_differ:
        how = ("each run weighted by its noise" if bf.floor_weighed else "every run weighted equally") + (
               f"; {bf.power_weighted_hz:.2f} ± {u.power_weighted_hz:.2f} Hz weighted by "
               "residual power")
    else:
        how = "the jackknife over runs with the misfit's curvature"
    if unc_place > 0.0:
        how += " and the bridge's place"
    return (f"the runs disagree: the estimate {f_hat:.2f} Hz ({how}) has an uncertainty of {unc:.2f} Hz "
            f"({100 * unc / f_hat:.1f} %, more than {100 * max_rel_uncertainty:g} %)"
            + _runs_that_would_decide(u, n_runs, max_rel_uncertainty * f_hat))


def _runs_that_would_decide(u, n_runs: int, limit_hz: float) -> str:
    """How many runs would bring the parts of ``u`` that fall with more runs (the jackknife and the
    curvature's noise, as 1/√runs) within ``limit_hz``, beside the bridge place's part, which does not."""
    falling = float(np.sqrt(max(u.uncertainty_hz ** 2 - u.place_hz ** 2, 0.0)))
    room = limit_hz ** 2 - u.place_hz ** 2
    if n_runs < 1 or falling <= 0.0 or room <= 0.0:
        return ""
    needed = int(np.ceil(n_runs * falling ** 2 / room))
    return f"; about {needed} runs like these would bring it within the limit ({needed - n_runs} more)"


def depends_on_load_model(f_hat: float, unc: float, unc_0: float, own: bool, source, bf_w, unc_w: float,
                          rel: float, max_rel_uncertainty: float) -> str | None:
    """With half the difference between the fits with the axles' dynamic loads and with their weight alone
    the uncertainty ``unc`` (Hz) exceeds ``max_rel_uncertainty`` of ``f_hat``: the answer depends on how
    the axles' loads are modelled.  ``own``: the difference is the fit's own (else the loaded fit's,
    ``source``, carried by a moving-mass fit; ``unc_0`` its uncertainty before)."""
    if unc <= max_rel_uncertainty * f_hat:
        return None
    limit = f"{100 * unc / f_hat:.1f} %, more than {100 * max_rel_uncertainty:g} %"
    if own:
        return (f"the answer depends on the model of the axles' loads: {f_hat:.2f} Hz with their dynamic "
                f"loads (as the bogies measure them), {bf_w.frequency_hz:.2f} ± {unc_w:.2f} Hz with their weight "
                f"alone; with half the difference the uncertainty is {unc:.2f} Hz ({limit})")
    return (f"the estimate {f_hat:.2f} ± {unc_0:.2f} Hz carries the loaded fit's dependence on the model of the "
            f"axles' loads ({source.frequency_hz:.2f} Hz with their dynamic loads, {bf_w.frequency_hz:.2f} ± "
            f"{unc_w:.2f} Hz with their weight alone): with half that difference ({100 * rel / 2:.1f} %) its "
            f"uncertainty is {unc:.2f} Hz ({limit})")


# ---------------------------------------------------------------- the unloaded estimate
def moving_mass_too_few_runs(n_runs: int) -> str | None:
    """The moving-mass fit has the loaded fit's runs: with fewer than :data:`MIN_JACKKNIFE_RUNS` it is
    not made."""
    if n_runs >= MIN_JACKKNIFE_RUNS:
        return None
    return f"not fitted: only {n_runs} runs, as above"


def masses_do_not_decide(bf_u, bf_0) -> str | None:
    """Where the loaded fit refused, the moving-mass fit ``bf_u`` must explain the residuals significantly
    better than the same fit without the masses ``bf_0`` (F test at :data:`DISTINCT_LEVEL`, all the fit's
    parameters in the numerator): protects against the loaded fit's ambiguity resolved by chance."""
    from ishm.bridgefit import better_fit_p_value

    p = bf_u.n_parameters + 2                          # as for distinctness: all the parameters, conservative
    p_value = better_fit_p_value(bf_0.unexplained, bf_u.unexplained, p, p, bf_u.dof)
    if p_value <= DISTINCT_LEVEL:
        return None
    return (f"the loaded fit refused, and the moving-mass fit's {bf_u.frequency_hz:.2f} Hz leaves "
            f"{100 * bf_u.unexplained:.1f} % of the residual unexplained against {100 * bf_0.unexplained:.1f} % "
            f"without the masses (p = {p_value:.2f}): the masses do not decide what the loaded fit could not")


def weighing_does_not_settle(log_masses, freqs: list, weighing_std: float, tried: str,
                             last_kg_m: float) -> str | None:
    """The moving-mass fit's own weighing swung over :data:`SELF_WEIGHING_FITS` fits by more than the
    weighing's own model uncertainty ``weighing_std`` (in log mass): protects against a fit that moves
    between valleys as the mass changes."""
    if log_masses.max() - log_masses.min() <= weighing_std and freqs:
        return None
    return (f"the bridge was not weighed: the loaded fit refused, and the moving-mass fit's own level does not "
            f"settle on a mass ({tried}, then {last_kg_m:.0f} kg/m): give the bridge's mass per "
            "length (--bridge-mass)")


def weighing_swing_too_uncertain(f_hz: float, unc: float, log_swing: float, tried: str,
                                 max_rel_uncertainty: float) -> str | None:
    """With half the frequencies' swing of a weighing that settled only within its own uncertainty the
    moving-mass answer's uncertainty ``unc`` (Hz) exceeds ``max_rel_uncertainty`` of ``f_hz``."""
    if not unc > max_rel_uncertainty * f_hz:
        return None
    return (f"the moving-mass fit's own weighing swung within {100 * log_swing:.1f} % ({tried}), and with half "
            f"its frequencies' swing the uncertainty is {unc:.2f} Hz ({100 * unc / f_hz:.1f} "
            f"%, more than {100 * max_rel_uncertainty:g} %): give the bridge's mass per length (--bridge-mass)")


def moving_mass_too_uncertain(f_u: float, unc_u: float, evidence: float, second: str, loaded_answered: bool,
                              max_rel_uncertainty: float) -> str | None:
    """The moving-mass estimate's evidence (its own uncertainty with half its difference from the loaded
    answer corrected, ``evidence``, Hz) exceeds ``max_rel_uncertainty`` of ``f_u``; ``second`` describes
    the second model of the mass effect (or its absence)."""
    if not evidence > max_rel_uncertainty * f_u:
        return None
    with_second = (f" with its second model of the mass effect: {second}" if loaded_answered else f" ({second})")
    return (f"the moving-mass fit's {f_u:.2f} ± {unc_u:.2f} Hz is uncertain by {evidence:.2f} Hz "
            f"({100 * evidence / f_u:.1f} %, more than {100 * max_rel_uncertainty:g} %){with_second}")


# ---------------------------------------------------------------- the comparison methods (baselines)
def spectrum_without_peak(band: tuple) -> str:
    """cross-run-spectrum: the summed residual spectrum has no peak inside the band."""
    return ("the campaign's residual spectrum has no peak inside the search band "
            f"{band[0]:.2f}-{band[1]:.2f} Hz")


def jackknife_without_peak() -> str:
    """cross-run-spectrum: with one run left out the residual spectrum has no peak (no jackknife)."""
    return "without one of the runs the residual spectrum has no peak in the band"


def spectrum_runs_disagree(f_hat: float, unc: float, max_rel_uncertainty: float) -> str | None:
    """cross-run-spectrum: the jackknife uncertainty exceeds ``max_rel_uncertainty`` of the estimate."""
    if not unc > max_rel_uncertainty * f_hat:
        return None
    return (f"the runs disagree: the estimate {f_hat:.2f} Hz has a jackknife uncertainty of "
            f"{unc:.2f} Hz ({100 * unc / f_hat:.1f} %, more than {100 * max_rel_uncertainty:g} "
            "%)")


def too_few_pieces(n_pieces: int) -> str | None:
    """Consensus: fewer than :data:`MIN_PIECES` independent estimates."""
    if n_pieces >= MIN_PIECES:
        return None
    return f"{n_pieces} independent estimate(s); at least 2 are needed"


def too_few_agree(n_ok: int, n_ev: int, res: float, f_hat: float) -> str | None:
    """Consensus: fewer than two, or than :data:`MIN_AGREEING_SHARE` of the estimates, agree within one
    window resolution ``res`` (Hz)."""
    if not (n_ok < 2 or n_ok < MIN_AGREEING_SHARE * n_ev):
        return None
    return (f"only {n_ok} of {n_ev} independent estimates agree (within the "
            f"{res:.2f} Hz window resolution) near {f_hat:.2f} Hz")


def chance_agreement(n_ok: int, n: int, resolution_hz: float, band: tuple) -> float:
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


def agreement_by_chance(n_ok: int, n_ev: int, res: float, band: tuple, f_hat: float,
                        max_chance: float) -> str | None:
    """Consensus: peaks scattered at random would agree as well with probability above ``max_chance``
    (:func:`chance_agreement`)."""
    p_chance = chance_agreement(n_ok, n_ev, res, band)
    if not p_chance > max_chance:
        return None
    return (f"{n_ok} of {n_ev} estimates agree near {f_hat:.2f} Hz, but peaks scattered "
            f"at random over the band would agree as well with probability "
            f"{p_chance:.2f} (> {max_chance:g})")


def line_moves_with_speed(peaks_hz: np.ndarray, speeds_kmh: np.ndarray, resolution_hz: float) -> str | None:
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


def agreeing_scatter(spread: float, res: float, max_spread: float) -> str | None:
    """Consensus: the agreeing estimates scatter (1σ, Hz) by more than ``max_spread`` of the resolution."""
    if not spread > max_spread * res:
        return None
    return (f"the agreeing estimates scatter by {spread:.2f} Hz, more than "
            f"{max_spread:g} of the {res:.2f} Hz window resolution")


def present_off_bridge(contrast: list, f_grid: np.ndarray, f_hz: float, resolution_hz: float) -> str | None:
    """Why a line at ``f_hz`` may be the vehicle's own rather than the bridge's, or None.

    ``contrast`` holds per run the bogies' summed on-bridge and approach
    powers (each run scaled to unit approach power in the band).  A bridge
    line is stronger on the bridge than off it; a vehicle or track line is as
    strong on the approach.  With n runs the two powers near ``f_hz`` have
    about 2n degrees of freedom each (the bogies of one run see the same
    track and are not independent), so their ratio is tested against F(2n, 2n)
    at :data:`OFF_BRIDGE_LEVEL`.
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
    p = float(f_sf(dof, dof, ratio))
    if p > OFF_BRIDGE_LEVEL:
        return (f"the line near {f_hz:.2f} Hz is about as strong on the approach as on the bridge "
                f"(power ratio {ratio:.2f}, p = {p:.2f} over {len(contrast)} runs): it may be the vehicle's "
                "own or the track's, not the bridge's")
    return None


def no_aligned_excess(p_value: float) -> str | None:
    """aligned-residual: a run whose residual power does not exceed the approach's (test at
    :data:`SIGNIFICANCE`) is no evidence."""
    if not p_value > SIGNIFICANCE:
        return None
    return f"no significant bridge-induced residual power (on/approach test p = {p_value:.2f})"


#: The rules by stage, in the order the stages apply them.
RULES = {
    "cancellation": (too_few_crossings, no_cancellation, too_few_share_the_track, run_shows_no_bridge,
                     campaign_shows_no_bridge),
    "verdict": (no_bridge_fit, too_few_jackknife_runs, at_band_edge, misfit_not_convex, band_too_narrow,
                too_little_track, not_distinct, fit_too_uncertain, weight_explains_nothing, depends_on_load_model),
    "unloaded": (moving_mass_too_few_runs, weighing_does_not_settle, weighing_swing_too_uncertain,
                 masses_do_not_decide, moving_mass_too_uncertain),
    "baselines": (too_few_evidence_runs, spectrum_without_peak, jackknife_without_peak, too_few_jackknife_runs, spectrum_runs_disagree,
                  too_few_pieces, too_few_agree, agreement_by_chance, line_moves_with_speed, agreeing_scatter,
                  present_off_bridge, no_aligned_excess),
}
