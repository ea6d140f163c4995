"""fit_bridge: the bridge fit of a cross-run cancelled campaign, with and without the dynamic loads."""

from __future__ import annotations

import dataclasses

import numpy as np

from ishm.bridgefit.model import BridgeModel
from ishm.bridgefit.options import BridgeFitOptions
from ishm.bridgefit.place_doubt import is_rival
from ishm.bridgefit.result import BridgeFit
from ishm.bridgefit.search import search
from ishm.bridgefit.state import ModelState
from ishm.errors import ParameterError

__all__ = ["fit_bridge"]


def _checked_response(response, model: BridgeModel, cancelled) -> np.ndarray:
    """A given bridge response (run fitted, campaign position; m/s²) as a float array, checked."""
    response = np.asarray(response, dtype=float)
    if response.shape != (model.n_run, cancelled.x_m.size) or not np.all(np.isfinite(response)):
        raise ParameterError(f"bridge_response_m_s2 must be finite, one row per run fitted on the campaign's "
                             f"position grid: shape {(model.n_run, cancelled.x_m.size)}, not "
                             f"{response.shape}")
    return response


def fit_bridge(cancelled, crossings, span_m: float, band_hz: tuple,
               options: BridgeFitOptions = BridgeFitOptions()) -> BridgeFit:
    """Fit the first bending mode's frequency to the cross-run residuals of :func:`ishm.crossrun.cancel_track`.

    Parameters
    ----------
    cancelled : CancelledCampaign
        The cross-run cancellation of the campaign (:func:`ishm.crossrun.cancel_track`), at least
        2 runs used.
    crossings : sequence of Crossing
        The crossings ``cancelled`` was made from (for axle geometry and entry times).
    span_m : float
        Span, m.
    band_hz : (float, float)
        Frequencies searched, Hz.
    options : BridgeFitOptions
        The model, its search and what is computed (:class:`BridgeFitOptions`).

    Returns
    -------
    BridgeFit
        With the dynamic loads (and no ``bridge_response_m_s2`` given) the fit of the weight alone
        is made first; its fitted bridge-induced response, through the cancellation's filters,
        leaves the dynamic loads' stand-in, and the fit with the dynamic loads follows (the first
        returned as its :attr:`BridgeFit.weight_only`).

    Raises
    ------
    ParameterError
        Without a cancellation of at least 2 runs, with mass matrices not one per crossing or not
        usable, with a zero residual on the bridge, or with a given bridge response of the wrong
        shape or not finite.
    """
    if cancelled.filters is None or np.count_nonzero(cancelled.used) < 2:
        raise ParameterError("the bridge fit needs a cross-run cancellation of at least 2 runs")
    matrices = options.axle_mass_matrices
    if matrices is not None and len(matrices) != len(crossings):
        raise ParameterError(f"axle_mass_matrices has {len(matrices)} entries for {len(crossings)} crossings")
    model = BridgeModel(cancelled, crossings, span_m, band_hz, options.n_knots, options.max_shift_m,
                        options.axle_mass_ratio, matrices, with_dynamic_loads=options.dynamic_loads,
                        whiten=options.whiten)
    if model.run_power.sum() <= 0:
        raise ParameterError("the cross-run residual is zero on the bridge: nothing to fit")
    response = options.bridge_response_m_s2
    if response is not None:
        response = _checked_response(response, model, cancelled)
    state = model.initial_state(options.dynamic_loads)
    weighed = model.gains is not None
    if not state.dynamic_loads:                            # (a given bridge response has nothing to clean)
        return dataclasses.replace(search(model, state, band_hz, options), floor_weighed=weighed)
    # the dynamic loads' stand-in (the other runs' prediction) holds their bridge responses too, as
    # filtered for the run: with a free gain that part acts as a mass on the deck and trades off with
    # the frequency.  The fit of the weight alone models them (unless another fit's response is given);
    # the fitted bridge-induced response leaves the stand-in, and the fit with the dynamic loads follows.
    weight_only = None
    if response is None:
        weight_only = dataclasses.replace(search(model, dataclasses.replace(state, dynamic_loads=False), band_hz,
                                                 options), floor_weighed=weighed)
        response = weight_only.bridge_response_m_s2
    cleaned = model.cleaned(model.on_xs(response))
    bf = search(cleaned, state, band_hz, options)
    weight_unexplained = at_weight_only = float("nan")
    if weight_only is not None:                # each fit's bridge in the other's model
        weight_unexplained = float(model.misfits(ModelState(bf.shift_m, False), bf.frequency_hz, bf.damping_ratio,
                                                 leave_out=False)[0][0])
        if is_rival(weight_only.frequency_hz, bf.frequency_hz):
            at_weight_only = float(cleaned.misfits(state.at(weight_only.shift_m), weight_only.frequency_hz,
                                                   weight_only.damping_ratio, leave_out=False)[0][0])
    return dataclasses.replace(bf, weight_only=weight_only, weight_unexplained=weight_unexplained,
                               unexplained_at_weight_only=at_weight_only, floor_weighed=weighed)
