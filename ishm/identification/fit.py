"""The fit stage: every fit of the bridge model to the cross-run residuals.

:func:`ishm.bridgefit.fit_bridge` fits, for every candidate frequency, the first mode's response
to the train's axles (their weight, and their dynamic loads as the bogies measure them), seen
through a vehicle transmissibility fitted alongside and through the same cancellation as the
data; the frequency with the least misfit is the estimate.  The loaded fit has the axles as
moving forces; the moving-mass fits carry the axles' masses too (the unloaded estimate,
:mod:`ishm.identification.unloaded`).
"""

from __future__ import annotations

import logging
import time

__all__ = ["fit_loaded", "fit_moving_mass"]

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


def fit_moving_mass(cancelled, crossings, span, band, *, response=None, **mass):
    """The moving-mass fit: the bridge model with the axles' masses searched over every place.

    ``mass`` is the axles' mass as :class:`~ishm.bridgefit.BridgeFitOptions` takes it,
    ``axle_mass_ratio=r`` (unsprung mass per axle over the modal mass) or
    ``axle_mass_matrices=[...]`` (per crossing, a function of frequency, Hz); none: the same search
    without the masses, the fit the masses are tested against.  ``response`` is the bridge response
    (m/s²) the dynamic loads' stand-in leaves, the loaded fit's where it answered; None: the fit
    makes its own weight-only fit.  ``span`` in m, ``band`` (Hz) the search band.  Returns the
    :class:`~ishm.bridgefit.BridgeFit`; raises ParameterError where no fit can be made.
    """
    from ishm.bridgefit import BridgeFitOptions, fit_bridge

    start = time.perf_counter()
    options = BridgeFitOptions(scan_all_shifts=True, bridge_response_m_s2=response, **mass)
    bf = fit_bridge(cancelled, crossings, span, band, options)
    logger.info("fit: the moving-mass bridge %s, %s, at %.3f Hz (%.2f s)", _masses_fitted(mass),
                "with the loaded fit's response" if response is not None else "with its own weight-only response",
                bf.frequency_hz, time.perf_counter() - start)
    return bf


def _masses_fitted(mass: dict) -> str:
    """What the moving-mass fit carried, for the log."""
    if "axle_mass_ratio" in mass:
        return f"with the axles' mass ratio {mass['axle_mass_ratio']:.4g}"
    if "axle_mass_matrices" in mass:
        return f"with the axles' apparent masses of {len(mass['axle_mass_matrices'])} crossings"
    return "without the axles' masses"
