"""Output/input coherence as evidence that an identified frequency is the bridge's."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ishm.coherence._campaign import CampaignCoherence, campaign_coherence
from ishm.coherence._significance import DEFAULT_ALPHA
from ishm.errors import ParameterError
from ishm.messages import plain


@dataclass(frozen=True, eq=False)
class CoherenceEvidence:
    """Output/input coherence at an identified frequency, on the bridge and, as the control, on the approach.

    Attributes
    ----------
    frequency_hz : float
        The frequency examined, Hz.
    channel : str
        The bogie channel (the output).
    on_bridge, approach : CampaignCoherence
        Coherence of ``channel`` with the axle excitation of mode 1 across
        the runs, with the bogie on the bridge and on the approach.
    """

    frequency_hz: float
    channel: str
    on_bridge: CampaignCoherence
    approach: CampaignCoherence

    @staticmethod
    def _part(c: CampaignCoherence, f_hz: float) -> dict[str, Any]:
        value = c.at(f_hz)
        return {"coherence": value, "significance": float(c.significance),
                "significant": bool(value > c.significance), "n_runs": int(c.n_runs),
                "n_segments": int(c.n_segments), "n_effective": float(c.n_effective)}

    @property
    def significant_on_bridge(self) -> bool:
        """Coherence at the frequency above the chance level with the bogie on the bridge."""
        return self.on_bridge.at(self.frequency_hz) > self.on_bridge.significance

    @property
    def significant_on_approach(self) -> bool:
        """The same on the approach, where the bogie cannot feel the bridge."""
        return self.approach.at(self.frequency_hz) > self.approach.significance

    @property
    def supports_bridge(self) -> bool:
        """Significant on the bridge and not on the approach."""
        return self.significant_on_bridge and not self.significant_on_approach

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (Python floats, ints and bools; no arrays)."""
        ob = self.on_bridge
        return {
            "frequency_hz": float(self.frequency_hz),
            "channel": self.channel,
            "reference": ob.channel_b,
            "bogie": None if ob.bogie is None else int(ob.bogie),
            "alpha": float(ob.alpha),
            "segment_s": float(ob.segment_s),
            "resolution_hz": float(ob.resolution_hz),
            "on_bridge": self._part(ob, self.frequency_hz),
            "approach": self._part(self.approach, self.frequency_hz),
            "supports_bridge": bool(self.supports_bridge),
            "skipped": list(ob.skipped) + [s for s in self.approach.skipped if s not in ob.skipped],
        }


def _evidence_channel(crossings) -> str:
    """The first bogie acceleration channel, common to all runs, of a bogie that neither leads nor trails."""
    first = crossings[0]
    for ch in first.channels:
        if ch.body != "bogie" or ch.quantity != "acceleration" or ch.index is None:
            continue
        if not all(ch.name in c.channel_names for c in crossings):
            continue
        inner = all(c.train is not None and ch.index in c.train.bogies[1:-1] for c in crossings)
        if inner:
            return ch.name
    raise ParameterError("coherence evidence needs a bogie acceleration channel, in every crossing, of a bogie that "
                         "neither leads nor trails the train (so that axles ahead load the bridge during its approach "
                         "and a following axle closes its on-bridge window); name one with channel=")


def coherence_evidence(crossings, frequency_hz: float, *, channel: str | None = None,
                       alpha: float = DEFAULT_ALPHA, nperseg: int | None = None,
                       files=None) -> CoherenceEvidence:
    """Is a bogie's response at ``frequency_hz`` linearly driven by the train's load on the bridge?

    The magnitude-squared coherence, averaged across the runs
    (:func:`campaign_coherence`), between a bogie accelerometer (the
    output) and the generalised force that the axles put on the bridge's
    first bending mode (the input, :func:`axle_excitation`: known from the
    axle pattern, the speed and the entry time, no measurement needed), as
    Reiterer et al. (2023) §3.2 suggest — once with the bogie on the bridge,
    once with the same bogie on the approach just before, as the control.

    Why this pairing: the bridge's response is a linear filter of that input,
    and a bogie on the span rides on it, so at the bridge frequency a bogie
    on the bridge is coherent with the input; on the approach the bogie
    rides on plain track while the axles ahead load the span, so the same
    input explains nothing of its motion there.  A bogie's front and rear
    sensors would not tell the two apart: the track drives both through one
    rigid frame, so they are coherent on the approach too.  Runs of the
    residual are not paired either: they run at different speeds on
    different time bases, with no common phase between runs.

    The chance level is ``1 - alpha ** (1 / (n_eff - 1))`` for the effective
    number of segments of all runs together: the coherence that an unrelated
    pairing exceeds with probability ``alpha``.  It treats segments of
    different runs as independent; the approach is the empirical check.
    Segments are short (a third of the shortest on-bridge window, e.g. 0.3 s
    and a resolution of 3.3 Hz on the 33 m bridge at 200 km/h), so the
    coherence "at" the frequency is that of a band a few Hz wide: it says
    that the bogie feels the load on the span there, not which frequency in
    the band is the bridge's.

    Parameters
    ----------
    crossings : sequence of Crossing
        The runs (at least 2), with train geometry, speed, entry time and span.
    frequency_hz : float
        The identified frequency, Hz (the loaded one is what the bogies see).
    channel : str, optional
        The bogie channel; default the first bogie acceleration channel of a
        bogie that neither leads nor trails the train (axles ahead of it load
        the span during its approach; a following axle closes its on-bridge
        window).
    alpha : float, default 0.05
        Significance level.
    nperseg : int, optional
        Segment length, samples; default a third of the shortest on-bridge
        window (5 half-overlapping segments in it), the same for both windows.
    files : sequence of str, optional
        Names of the runs for ``skipped``.

    Returns
    -------
    CoherenceEvidence

    Raises
    ------
    ishm.errors.ParameterError
        Bad frequency, no suitable channel, fewer than 2 usable runs.

    Examples
    --------
    >>> import ishm
    >>> crossings = ishm.read("runs/")                                   # doctest: +SKIP
    >>> ev = ishm.coherence_evidence(crossings, 4.46)                    # doctest: +SKIP
    >>> ev.to_dict()["verdict"]                                          # doctest: +SKIP
    'supports'
    """
    f = float(frequency_hz) if isinstance(frequency_hz, (int, float, np.number)) \
        and not isinstance(frequency_hz, (bool, np.bool_)) else math.nan
    if not (math.isfinite(f) and f > 0):
        raise ParameterError(f"frequency_hz={plain(frequency_hz)} must be a positive frequency in Hz")
    crossings = list(crossings)
    name = channel if channel is not None else _evidence_channel(crossings)
    on = campaign_coherence(crossings, name, excitation=True, window="on-bridge", nperseg=nperseg, alpha=alpha,
                            files=files)
    app = campaign_coherence(crossings, name, excitation=True, window="approach", nperseg=on.nperseg, alpha=alpha,
                             files=files)
    for part in (on, app):
        if f > part.f_hz[-1]:
            raise ParameterError(f"frequency_hz={f:g} is above the Nyquist frequency {part.f_hz[-1]:g} Hz")
    return CoherenceEvidence(frequency_hz=f, channel=name, on_bridge=on, approach=app)
