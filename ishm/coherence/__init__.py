"""Magnitude-squared coherence of crossing channels and of the axle excitation.

Reference: Reiterer et al. (2023) §3.2 — "a magnitude-squared coherence
analysis of the output signal (the structural acceleration) and the input
signal (the external excitation by the train's axle loads) can help to
identify the natural frequency".  This package provides

* :func:`channel_coherence` — coherence between two channels of one crossing
  (e.g. ``b2_front`` and ``b2_rear`` on one bogie frame, or a bogie channel and
  ``bridge_mid``), optionally restricted to a :class:`ishm.windows.Window`;
* :func:`axle_excitation` — the input signal implied by the axle pattern, the
  speed and the entry time (no measurement needed);
* :func:`excitation_coherence` — coherence between a response channel and that
  input signal;
* :func:`excitation_frequencies` — the frequencies ``i v / s`` at which a
  regular axle-group spacing ``s`` excites the bridge (the inverse of
  :func:`ishm.speeds.resonance_speeds`);
* :func:`campaign_coherence` — coherence of two signals averaged across the
  runs of a campaign;
* :func:`coherence_evidence` — that coherence with the bogie on the bridge
  and, as the control, on the approach, at an identified frequency.

All spectra come from the one Welch engine, :func:`ishm.spectral.coherence`.

Coherence estimate and its significance
---------------------------------------
``C(f) = |Pab|^2 / (Paa Pbb)`` from ``K`` Welch segments of ``nperseg``
samples overlapping by ``noverlap``.  For two signals without any linear
relation and ``n_d`` *independent* segments the estimate exceeds

.. math:: C_\\alpha = 1 - \\alpha^{1 / (n_d - 1)}

with probability ``alpha`` (the distribution of the estimate under zero true
coherence is ``P(C <= c) = 1 - (1 - c)^(n_d - 1)``; Carter, Knapp & Nuttall
1973).  Overlapping segments are *not* independent, so ``n_d`` is the
effective number of segments of Welch (1967) / Percival & Walden (1993,
Eq. 292b)::

    n_eff = K / (1 + 2 * sum_{m=1}^{K-1} (1 - m/K) * rho(m)**2),
    rho(m) = sum_n w[n] w[n + m*step] / sum_n w[n]**2,   step = nperseg - noverlap

(``n_eff = K`` without overlap; Hann with 50 % overlap: ``rho(1) = 1/6``,
``n_eff ~ 0.95 K``).  The threshold is reported for that ``n_eff``; bins above
it are evidence of a linear relation at the ``1 - alpha`` level (point-wise —
among many bins about a fraction ``alpha`` exceed it by chance).

Default segment length
----------------------
A bogie's on-bridge window is short (1.1-1.3 s on the 33 m reference
bridge at 160 km/h, i.e. 1300 samples at 1 kHz), so a fixed Welch default
such as 256 samples is wrong in both directions for short and long records.
The default here is ``nperseg = 2 * (n // 8)`` (even, about ``n / 4``) with
50 % overlap, i.e. exactly :data:`DEFAULT_SEGMENTS` = 7 half-overlapping Hann
segments in any record of ``n >= 64`` samples (``n_eff = 6.68``,
``C_0.05 = 0.41``): 324 samples (0.324 s, 3.1 Hz resolution) for the 1.3 s
window at 1 kHz, 2.0 s segments (0.49 Hz) for an 8.2 s crossing.  Coherence
needs several segments, so resolution is the price; ``nfft > nperseg``
zero-pads each segment to interpolate the spectrum on a finer grid (it does
not sharpen the resolution ``fs / nperseg``).

Units: coherence is dimensionless in [0, 1]; frequencies in Hz; times in s.
"""

from ishm.coherence._campaign import (
    CAMPAIGN_PADDING,
    CAMPAIGN_WINDOWS,
    MIN_LOADED_SHARE,
    SEGMENTS_IN_SHORTEST,
    CampaignCoherence,
    campaign_coherence,
)
from ishm.coherence._evidence import CoherenceEvidence, coherence_evidence
from ishm.coherence._excitation import (
    EXCITATION_KINDS,
    axle_excitation,
    excitation_coherence,
    excitation_frequencies,
)
from ishm.coherence._pair import CoherenceResult, channel_coherence
from ishm.coherence._significance import (
    DEFAULT_ALPHA,
    DEFAULT_SEGMENTS,
    coherence_significance,
    default_nperseg,
    effective_segments,
)

__all__ = [
    "DEFAULT_ALPHA",
    "DEFAULT_SEGMENTS",
    "EXCITATION_KINDS",
    "CAMPAIGN_WINDOWS",
    "CampaignCoherence",
    "CoherenceEvidence",
    "CoherenceResult",
    "axle_excitation",
    "campaign_coherence",
    "channel_coherence",
    "coherence_evidence",
    "coherence_significance",
    "default_nperseg",
    "effective_segments",
    "excitation_coherence",
    "excitation_frequencies",
]
