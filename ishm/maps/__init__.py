"""Speed–frequency maps: one spectrum per crossing speed, stacked into an image.

A speed–frequency map shows how the spectrum of one channel changes with the
train speed (Reiterer et al. 2023, Figs. 6–11).  Each crossing contributes
the spectrum of ``channel`` over one time window (a bogie on the bridge, the
same bogie on the approach track, the whole record, or the bridge's free
decay); the spectra are put on one common frequency grid, crossings at the
same speed are averaged, and the result is optionally normalised.  Straight
lines through the origin in such a map are train excitations
``n_train,i = i · v / s`` (speed ``v`` in m/s, bogie spacing ``s`` in m);
horizontal lines are natural frequencies (bridge ``n_1``, bogie ``n_b``, car
body ``n_c``); resonance speeds ``v_crit,i = s · n_1 / i`` are where the two
cross, and cancellation speeds ``2 L n_1 / (2 i + 1)`` are where the bridge
is hardly excited at all (:mod:`ishm.speeds`).

Common frequency grid
---------------------
Spectra come from the spectral engine only (:func:`ishm.spectral.amplitude_spectrum`
or :func:`ishm.spectral.psd_welch`).  When every crossing has the same
sampling rate (the usual case) *no interpolation is done*: every window is
zero-padded to one DFT length ``nfft`` -- the smallest power of two that is
at least the longest window (segment) and gives a bin spacing
``fs_hz / nfft <= resolution_hz`` -- so all spectra share the exact DFT grid
(``grid = "zero-padded"``).  When sampling rates differ, each spectrum is
zero-padded to a spacing of at most ``resolution_hz`` and linearly
interpolated onto a common grid of step ``resolution_hz`` up to the lowest
Nyquist frequency (``grid = "interpolated"``).  Zero padding interpolates
the spectrum; the true resolution stays ``~ 1 / window duration``.
"""

from ishm.maps._build import (
    MIN_WINDOW_SAMPLES,
    SPEED_DECIMALS,
    WINDOWS,
    metadata_bridge_frequency,
    speed_frequency_map,
)
from ishm.maps._families import DISTANCE_DECIMALS, MIN_FAMILY_SHARE, ExcitationFamily, excitation_families
from ishm.maps._npz import FORMAT_VERSION
from ishm.maps._overlays import map_overlays
from ishm.maps._result import KMH_PER_M_S, NORMALISATIONS, SPECTRA, SpeedFrequencyMap

__all__ = [
    "ExcitationFamily",
    "FORMAT_VERSION",
    "NORMALISATIONS",
    "SPECTRA",
    "WINDOWS",
    "SpeedFrequencyMap",
    "excitation_families",
    "map_overlays",
    "metadata_bridge_frequency",
    "speed_frequency_map",
]
