"""Spectral analysis engine for drive-by bridge monitoring.

Every estimator in this module is built on one lower-level transform,
:func:`fourier`, which validates the input, removes a trend, applies a
window and evaluates a zero-padded one-sided DFT.  The public estimators
are thin, documented scalings of that transform:

========================  ==========================================  ==============
function                  quantity                                    units
========================  ==========================================  ==============
:func:`fourier`           raw one-sided DFT of the windowed signal    [x]
:func:`amplitude_spectrum` single-sided amplitude spectrum            [x]
:func:`psd_welch`         Welch power spectral density (one-sided)    [x]^2 / Hz
:func:`csd_welch`         Welch cross spectral density (one-sided)    [x][y] / Hz
:func:`coherence`         magnitude-squared coherence                 dimensionless
:func:`scalogram`         amplitude-normalised CWT power (PyWavelets) [x]^2
:func:`peak_frequency`    interpolated spectral peak in a band        Hz, [spectrum]
========================  ==========================================  ==============

Conventions (scipy.signal style)
--------------------------------
* Arrays in, ``fs_hz`` keyword for the sampling rate in Hz, ``axis=-1``
  selects the time axis; every other axis is treated as independent
  channels.
* Functions return ``(f_hz, values)`` tuples or small frozen result
  dataclasses whose arrays are read-only.
* Invalid arguments raise :class:`ishm.errors.ParameterError` (a
  :class:`ValueError` subclass) with a one-line message naming the
  parameter, its value and what is valid.
* Windows are anything :func:`scipy.signal.get_window` accepts
  (``"hann"``, ``"boxcar"``, ``"flattop"``, ``("tukey", 0.25)``, ...)
  evaluated DFT-even (periodic, ``fftbins=True``) as usual for spectral
  analysis, or an explicit 1-D array of the segment length.
"""

from ishm.spectral._fourier import amplitude_spectrum, fourier
from ishm.spectral._peaks import PeakEstimate, peak_frequency
from ishm.spectral._wavelet import Scalogram, scalogram
from ishm.spectral._welch import DEFAULT_NPERSEG, coherence, csd_welch, psd_welch

__all__ = [
    "PeakEstimate",
    "Scalogram",
    "amplitude_spectrum",
    "coherence",
    "csd_welch",
    "fourier",
    "peak_frequency",
    "psd_welch",
    "scalogram",
]
