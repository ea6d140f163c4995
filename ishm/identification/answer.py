"""The answer stage: the result built once from the loaded and the unloaded estimates.

The answer (``Identification.frequency_hz``) is the unloaded n1 when its masses were at hand —
the train's mass carried by a model or the wheelsets, and the bridge's mass given or weighed — with
the loaded answer kept beside it; otherwise it is the loaded answer.  The unloaded n1 is the
bridge's own frequency, whatever train measured it, and the one a design or an earlier campaign
states; the loaded one moves with the train's mass.  A refused unloaded estimate makes the answer
null even where the loaded one stands: the reason says both.
"""

from __future__ import annotations

import logging
import time

from ishm.identification.result import LOADED, NO_LOADED, UNLOADED, Estimate, Identification

__all__ = ["answer", "headline"]

logger = logging.getLogger(__name__)


def headline(loaded: Estimate, unloaded: Estimate) -> tuple:
    """The answer's :class:`~ishm.identification.result.Estimate` and what it refers to
    (:data:`~ishm.identification.result.UNLOADED` or :data:`~ishm.identification.result.LOADED`)."""
    masses = unloaded.evidence
    if masses.mass_model is None or masses.bridge_mass_kg_m is None:
        return loaded, LOADED
    if unloaded.frequency_hz is not None:
        reason = None
    elif loaded.frequency_hz is None:
        reason = loaded.reason + (f"; and the unloaded estimate: {unloaded.reason}"
                                  if unloaded.reason and unloaded.reason != NO_LOADED else "")
    else:
        reason = (f"the loaded frequency {loaded.frequency_hz:.3f} ± {loaded.uncertainty_hz:.3f} Hz stands, but not "
                  f"the unloaded one: {unloaded.reason}")
    refused = unloaded.frequency_hz is None and unloaded.candidate_hz is not None
    return Estimate(unloaded.frequency_hz, unloaded.uncertainty_hz, reason, unloaded.candidate if refused else None,
                    unloaded.evidence), UNLOADED


def answer(loaded: Estimate, unloaded: Estimate, corroboration=None) -> Identification:
    """The answer stage: the :class:`~ishm.identification.result.Identification` of the two estimates
    (with the coherence evidence of :mod:`ishm.identification.corroborate` beside them, if given)."""
    start = time.perf_counter()
    estimate, refers_to = headline(loaded, unloaded)
    result = Identification(estimate, refers_to, loaded, unloaded, corroboration)
    logger.info("answer: %s, the %s (%.2f s)",
                f"{estimate.frequency_hz:.3f} ± {estimate.uncertainty_hz:.3f} Hz" if estimate.frequency_hz is not None
                else f"none ({estimate.reason})", "unloaded n1" if refers_to == UNLOADED else "loaded frequency",
                time.perf_counter() - start)
    return result
