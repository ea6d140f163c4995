"""Corroboration, after the verdict: the coherence of a bogie with the train's load on the bridge.

Not a refusal rule: it judges nothing and changes no answer.  It reports whether, at the loaded
frequency the identification found (or the candidate it refused), a bogie's response is linearly
driven by the axles' load on the bridge's first mode while the bogie is on the span, and not while
it is on the approach (:func:`ishm.coherence.coherence_evidence`) — evidence a user can read beside
the answer, in the JSON's ``evidence.coherence`` and in ``identify --plot``'s coherence figure.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

from ishm.errors import ParameterError

__all__ = ["Corroboration", "corroborate"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Corroboration:
    """The coherence evidence at the identified frequency, or why there is none.

    Attributes
    ----------
    evidence : ishm.coherence.CoherenceEvidence or None
        On the bridge and on the approach, with the chance level.
    reason : str or None
        Why there is no evidence (no frequency to examine, too few usable runs, ...).
    """

    evidence: object | None
    reason: str | None = None

    def to_dict(self) -> dict:
        """JSON-ready: the evidence's fields, or ``{"frequency_hz": None, "reason": ...}``."""
        if self.evidence is None:
            return {"frequency_hz": None, "reason": self.reason}
        return self.evidence.to_dict()

    def summary(self) -> str:
        """One line for the identification's summary."""
        if self.evidence is None:
            return f"coherence with the load on the bridge: not measured ({self.reason})"
        ev = self.evidence
        on, app = (ev.to_dict()[k] for k in ("on_bridge", "approach"))
        verdict = ("significant on the bridge only" if ev.supports_bridge else
                   "significant on the approach too" if ev.significant_on_approach else
                   "not significant on the bridge")
        return (f"coherence of {ev.channel} with the load on the bridge at {ev.frequency_hz:.2f} Hz: "
                f"{on['coherence']:.3f} on the bridge, {app['coherence']:.3f} on the approach "
                f"(chance level {on['significance']:.3f}): {verdict}")


def corroborate(setup, loaded) -> Corroboration:
    """The coherence evidence at the loaded answer (or its refused candidate) of ``setup``'s crossings."""
    from ishm.coherence import coherence_evidence

    start = time.perf_counter()
    frequency_hz = loaded.frequency_hz if loaded.frequency_hz is not None else loaded.candidate_hz
    if frequency_hz is None:
        found = Corroboration(None, "no loaded frequency or candidate to examine")
    else:
        try:
            found = Corroboration(coherence_evidence(setup.crossings, frequency_hz, files=setup.files))
        except ParameterError as exc:
            found = Corroboration(None, str(exc))
    logger.info("corroboration: %s (%.2f s)", found.summary(), time.perf_counter() - start)
    return found
