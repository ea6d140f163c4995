"""How the bogies' sensors see the rail: the geometric filter of a bogie frame on its axles.

The dynamic loads' stand-in (:mod:`ishm.bridgefit.model`) is the train-mean bogie acceleration
with this filter divided out.  Lengths in m, wavenumbers in cycles per m.
"""

from __future__ import annotations

import numpy as np

__all__ = ["GEOMETRY_FLOOR", "sensor_geometry", "deconvolved"]

#: The bogies' geometric filter (:func:`sensor_geometry`) is divided out of the dynamic loads' stand-in
#: Wiener-regularised, |G|² + GEOMETRY_FLOOR² below: where the sensors see a wavelength at a tenth of its
#: level or less, what they saw of it is not amplified further.
GEOMETRY_FLOOR = 0.1


def sensor_geometry(c, wavenumbers) -> tuple:
    """How a crossing's train-mean bogie acceleration sees the rail under one axle: (e, G).

    Each instrumented bogie frame rides its axles as a rigid body on equal springs, so a sensor
    at p behind the bogie's first axle (its centre less the channel's offset, positive ahead)
    follows the least-squares line through the axles' inputs, with weights
    W_i = 1/n + (p − d̄)(d_i − d̄)/Σ(d_j − d̄)² on the axles at d_i behind the first (1 for a
    one-axle bogie, whose sensor reads its axle).  A rail profile met by every axle at the same
    place then reaches the train mean (over the channels, as :func:`ishm.crossrun.train_mean`
    averages them, read at the bogie's first-axle position x) as Σ_i W_i·r̈(x − d_i): read at
    x_a + e, e the channels' mean p, it is r̈ at the axle x_a through the filter
    G(κ) = mean over channels of Σ_i W_i·exp(2πiκ(e − d_i)) in wavenumber κ (cycles per m).
    For a pair of sensors either side of the centre G = cos(πκ·wheelbase): wavelengths of twice
    the wheelbase, and of two thirds of it, are invisible, and between them the bogie sees the
    rail with the sign reversed, while each wheelset's inertia still loads the deck.  Above the
    frame's pitch frequency the weights of a single off-centre sensor differ from these (a
    symmetric pair's do not: pitch cancels in the mean).  The inverse filter is long (for a pair on a
    2.5 m wheelbase, regularised at :data:`GEOMETRY_FLOOR`, its taps are 45 % of the peak 10 m away and
    9 % 30 m away): where a record starts or a run's prediction is missing, the step rings some tens
    of metres into the data (the simulator's records start span + 60 m before the bridge).  Returns e (m) and G at
    ``wavenumbers``; e = 0 and G = 1 without a bogie channel on a bogie with axles.
    """
    kap = np.asarray(wavenumbers, dtype=float)
    d = np.asarray(c.train.axle_distances_m, dtype=float)
    terms = []
    for ch in c.channels:
        if ch.body != "bogie" or ch.quantity != "acceleration" or ch.index is None:
            continue
        axles = c.train.axles_of_bogie(ch.index)
        if not axles.size:
            continue
        rel = d[axles] - d[axles[0]]
        mean = float(rel.mean())
        spread = float(np.sum((rel - mean) ** 2))
        if spread == 0.0:                  # one axle, or axles at one place: the frame rides them all alike
            terms.append((mean, np.full(rel.size, 1.0 / rel.size), rel))
            continue
        p = mean - float(ch.offset_m or 0.0)
        w = 1.0 / rel.size + (p - mean) * (rel - mean) / spread
        terms.append((p, w, rel))
    if not terms:
        return 0.0, np.ones(kap.size, dtype=complex)
    e = float(np.mean([t[0] for t in terms]))
    g = np.mean([np.sum(w[:, None] * np.exp(2j * np.pi * kap[None, :] * (e - rel[:, None])), axis=0)
                 for _, w, rel in terms], axis=0)
    return e, g



def deconvolved(rows: np.ndarray, geometry: np.ndarray, missing: np.ndarray) -> np.ndarray:
    """Rows (run, x) on a position grid with each run's bogie geometry filter divided out.

    ``geometry`` (run, wavenumber) is each run's G (:func:`sensor_geometry`) at the wavenumbers of
    a transform of twice the rows' length, divided out Wiener-regularised at :data:`GEOMETRY_FLOOR`;
    the result is zero where ``missing`` (run, x) is True (no prediction there).
    """
    n = rows.shape[1]
    g = geometry
    spectrum = np.fft.rfft(rows, 2 * n, axis=1) * np.conj(g) / (np.abs(g) ** 2 + GEOMETRY_FLOOR ** 2)
    out = np.fft.irfft(spectrum, 2 * n, axis=1)[:, :n]
    out[missing] = 0.0
    return out
