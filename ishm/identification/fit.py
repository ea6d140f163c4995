"""The fit stage: every fit of the bridge model to the cross-run residuals.

:func:`ishm.bridgefit.fit_bridge` fits, for every candidate frequency, the first mode's response
to the train's axles (their weight, and their dynamic loads as the bogies measure them), seen
through a vehicle transmissibility fitted alongside and through the same cancellation as the
data; the frequency with the least misfit is the estimate.  The loaded fit has the axles as
moving forces; the moving-mass fits carry the axles' masses too (the unloaded estimate,
:mod:`ishm.identification.unloaded`).  Each function here is one way of calling it.
"""

from __future__ import annotations

import logging
import time

__all__ = ["fit_loaded", "fit_moving_mass", "fit_without_masses", "fit_weighed", "fit_self_weighed"]

logger = logging.getLogger(__name__)


def fit_loaded(cancelled, crossings, span, band):
    """The fit stage: the loaded bridge (the axles as moving forces) fitted to the residuals of
    ``cancelled`` (the cross-run cancellation, :class:`ishm.crossrun.CancelledCampaign`).

    ``span`` in m, ``band`` (Hz) the search band.  Returns the :class:`~ishm.bridgefit.BridgeFit`;
    raises ParameterError where no fit can be made.
    """
    from ishm.bridgefit import fit_bridge

    start = time.perf_counter()
    bf = fit_bridge(cancelled, crossings, span, band)
    logger.info("fit: the loaded bridge at %.3f Hz, %.1f %% of the residual unexplained (%.2f s)", bf.frequency_hz,
                100 * bf.unexplained, time.perf_counter() - start)
    return bf


def fit_moving_mass(cancelled, crossings, span, band, response, mass: dict):
    """The moving-mass fit with the masses given: ``mass`` is ``{"axle_mass_ratio": r}`` or
    ``{"axle_mass_matrices": [...]}``; ``response`` the loaded fit's bridge response (m/s²) or None."""
    from ishm.bridgefit import BridgeFitOptions, fit_bridge

    options = BridgeFitOptions(scan_all_shifts=True, bridge_response_m_s2=response, **mass)
    return fit_bridge(cancelled, crossings, span, band, options)


def fit_without_masses(cancelled, crossings, span, band):
    """The moving-mass fit's search without the masses (the place searched over the whole grid): the
    fit the masses are tested against."""
    from ishm.bridgefit import BridgeFitOptions, fit_bridge

    # its misfit alone, but searched as the moving-mass fit was (the place's scan also restarts the search)
    options = BridgeFitOptions(scan_all_shifts=True)
    return fit_bridge(cancelled, crossings, span, band, options)


def fit_weighed(cancelled, crossings, span, band, response, ratio):
    """The moving-mass fit with the bridge weighed by the loaded fit: ``ratio`` the axles' mass matrices
    over the weighed modal mass, ``response`` the loaded fit's bridge response (m/s²)."""
    from ishm.bridgefit import BridgeFitOptions, fit_bridge

    options = BridgeFitOptions(scan_all_shifts=True, bridge_response_m_s2=response, axle_mass_matrices=ratio)
    return fit_bridge(cancelled, crossings, span, band, options)


def fit_self_weighed(cancelled, crossings, span, band, ratio):
    """One moving-mass fit of the bridge's own weighing: ``ratio`` the axles' mass matrices over the
    modal mass it is fitted with (no bridge response given: the fit makes its own)."""
    from ishm.bridgefit import BridgeFitOptions, fit_bridge

    options = BridgeFitOptions(scan_all_shifts=True, axle_mass_matrices=ratio)
    return fit_bridge(cancelled, crossings, span, band, options)
