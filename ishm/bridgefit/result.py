"""The result of a bridge fit (:func:`ishm.bridgefit.fit_bridge`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["BridgeFit"]


@dataclass(frozen=True)
class BridgeFit:
    """Result of :func:`fit_bridge`.

    Attributes
    ----------
    frequency_hz, damping_ratio : float
        The candidate with the least misfit: its frequency (Hz) and damping ratio.
    unexplained : float
        Share of the residual power on the bridge left unexplained by it (0-1), the residual weighed
        by its noise where :attr:`floor_weighed`.
    frequencies_hz, profile : ndarray
        The misfit over the searched frequencies (at the best damping).
    second_unexplained, second_frequency_hz, second_shift_m : float
        The least misfit of candidates more than 10 % away from the estimate, at the estimate's
        place or at any place of the shift grid (the bridge's place and its frequency trade off),
        and where it is: its frequency (Hz) and place (m).  The places are scanned on every
        :data:`RIVAL_EVERY`-th frequency of the grid, the best one's valley refined there.
    jackknife_hz : ndarray
        The estimate with each run's residual left out of the fit in turn.
    fit_length_m : float
        Length of track per run over which the residuals are fitted, m.
    n_parameters : int
        Real parameters fitted per candidate (the transmissibility's knots and the dynamic loads'
        gain).
    dof : float
        Effective number of independent samples in what the best fit leaves
        (:func:`ishm.numerics.effective_samples`, summed over runs).
    shift_m : float
        Fitted place of the bridge's first support in the campaign frame, m: with the estimate, the
        least misfit the search found within 10 % of it (:data:`PLACE_RESTARTS`).
    at_edge : bool
        The estimate, the power-weighted one or a jackknife estimate (the
        minimum each run left out takes) lies at the first or last frequency
        searched: no minimum inside the band.
    grid_step : float
        Step of the frequency grid in log f.
    power_weighted_hz, power_weighted_jackknife_hz : float, ndarray
        The estimate with every run weighted by its residual power (plain least squares)
        instead of equally, with its own bridge place, damping and profile (its jackknife): the
        strongest runs decide it.
    power_weighted_unexplained, power_weighted_unexplained_at_estimate : float
        The plain least squares' unexplained share at its own estimate, and at the noise-weighted
        estimate (that fit's place and damping).
    curvature_rel_std : float
        Relative standard error of the estimate from the misfit's curvature and the noise left
        (non-linear least squares: var(log f) = 2·s²/m'', s² = m/(dof − p)); inf if the misfit
        is not convex there.
    place_rel_std : float
        Relative uncertainty the bridge's place adds (its error is common to all runs, so the
        jackknife over runs cannot see it): the frequencies within 10 % of the estimate that a
        bridge at any place of the place search fits not significantly worse than the least misfit
        found (the distinctness test's F test, at :data:`PLACE_LEVEL`) can reach farther from it
        than those at the fitted place alone; each farthest reach d taken as two of this
        uncertainty, the excess sqrt(d_free² − d_here²)/2, relative to the estimate (see
        :func:`ishm.bridgefit.place_doubt.place_doubt` for how conservative that is).  0 without a place search or with too
        few degrees of freedom; NaN if not computed (:attr:`BridgeFitOptions.place_doubt`).
    place_range_hz : (float, float)
        From the lowest to the highest of those frequencies with the place free, Hz (there can be
        gaps between; the estimate always within; cut at 10 % from it and at the band's edges);
        (NaN, NaN) if not computed.
    floor_weighed : bool
        Whether each run's residual was weighed by its noise (:mod:`~ishm.bridgefit.whiten`); False
        where no control window measured a floor or ``whiten`` was off: every wavenumber alike.
    dynamic_loads : bool
        The axles' dynamic loads were in the model (False: their weight alone, by choice or as
        nothing was predicted).
    weight_only : BridgeFit or None
        With the dynamic loads: the fit of the axles' weight alone, made first (its bridge-induced
        response is taken out of the dynamic loads' stand-in); a second model of the same residuals.
        None without the dynamic loads, or when another fit's response was given to clean with.
    weight_unexplained : float
        With :attr:`weight_only`: the share of the residual power (0-1, weighed as :attr:`unexplained`)
        that the estimate's bridge (its frequency, damping and place) driven by the axles' weight
        alone leaves unexplained; NaN without.
    unexplained_at_weight_only : float
        With :attr:`weight_only`: the share of the residual power (0-1, weighed as :attr:`unexplained`)
        that this fit's model, the dynamic loads' term with it, leaves unexplained with the bridge at
        the weight-only fit's frequency, damping and place, where the two estimates are more than a
        factor :data:`~ishm.bridgefit.RIVAL_RATIO` apart (:func:`~ishm.bridgefit.is_rival`); NaN nearer
        or without.
    transmissibility : ndarray
        The fitted vehicle transmissibility at the estimate, complex, fitted to all runs and with each
        run left out in turn (shape (1 + run,)), times the axles' load over the loaded modal mass
        (the bridge's and the train's added; with the axles as moving masses, the bridge's alone),
        N/kg (:meth:`ishm.bridgefit.model.BridgeModel.transmissibility`): with the train's own transmissibility, axle load and
        added mass it weighs the bridge (:func:`ishm.loading.modal_mass_from_response`).
    bridge_response_m_s2 : ndarray
        The fit's bridge-induced train-mean bogie acceleration, before the cancellation, one row
        per run fitted (the runs ``cancelled.used`` marks, in order) on the campaign's position grid
        (``cancelled.x_m``; 0 outside the modelled stretch), m/s²: what the estimate says the bridge
        added to each run.
    power_weighted_dof : float
        Degrees of freedom of a sum of squares weighted as the plain least squares' (Satterthwaite,
        from the noise-weighted fit's residual at its estimate: the strongest runs' samples count).
    speeds_m_s : ndarray
        Speeds of the runs fitted, m/s.
    """

    frequency_hz: float
    damping_ratio: float
    unexplained: float
    second_unexplained: float
    frequencies_hz: np.ndarray = field(repr=False)
    profile: np.ndarray = field(repr=False)
    jackknife_hz: np.ndarray = field(repr=False)
    fit_length_m: float = 0.0
    n_parameters: int = 0
    dof: float = 0.0
    speeds_m_s: np.ndarray = field(repr=False, default=None)
    shift_m: float = 0.0
    at_edge: bool = False
    grid_step: float = 0.0
    power_weighted_hz: float = float("nan")
    power_weighted_jackknife_hz: np.ndarray = field(repr=False, default=None)
    power_weighted_unexplained: float = float("nan")
    power_weighted_unexplained_at_estimate: float = float("nan")
    power_weighted_dof: float = 0.0
    curvature_rel_std: float = float("inf")
    place_rel_std: float = 0.0
    place_range_hz: tuple = (float("nan"), float("nan"))
    second_frequency_hz: float = float("nan")
    second_shift_m: float = float("nan")
    dynamic_loads: bool = False
    floor_weighed: bool = False
    weight_only: "BridgeFit | None" = field(repr=False, default=None)
    weight_unexplained: float = float("nan")
    unexplained_at_weight_only: float = float("nan")
    bridge_response_m_s2: np.ndarray = field(repr=False, default=None)
    transmissibility: np.ndarray = field(repr=False, default=None)
