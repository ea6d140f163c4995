"""ishm: drive-by structural health monitoring of railway bridges.

Accelerometers ride on a train; ishm finds the bridge's first bending frequency from them.  The
central type is :class:`Crossing`, one train crossing of a bridge as recorded (or as simulated by
:mod:`sim`, which writes the same type).  A notebook session reads a campaign, identifies the
bridge and draws the evidence:

>>> import ishm
>>> crossings = ishm.read("runs/")                                   # doctest: +SKIP
>>> result = ishm.identify(crossings)                                # doctest: +SKIP
>>> result.frequency_hz, result.uncertainty_hz, result.refers_to    # doctest: +SKIP
(4.516, 0.023, 'unloaded first bending frequency n1: ...')
>>> from ishm.plotting import plot_identification                   # doctest: +SKIP
>>> plot_identification(result).savefig("identification.png")       # doctest: +SKIP

The names below are the public API; the heavier ones (identification, maps, coherence, speeds)
are imported when first used, so ``import ishm`` stays quick.  Figures live in
:mod:`ishm.plotting` (matplotlib is imported only there).
"""

from importlib import import_module

from ishm.crossing import Channel, Crossing, TrainGeometry
from ishm.errors import CrossingFormatError, IshmError, ParameterError

__version__ = "0.1.0"

#: Public names imported on first use, and the module each comes from.
_LAZY = {
    "read": "ishm.io", "read_crossing": "ishm.io", "write_crossing": "ishm.io",
    "identify": "ishm.identification", "Identification": "ishm.identification",
    "Estimate": "ishm.identification", "METHODS": "ishm.identification",
    "speed_frequency_map": "ishm.maps", "SpeedFrequencyMap": "ishm.maps",
    "speed_report": "ishm.speeds", "resonance_speeds": "ishm.speeds", "cancellation_speeds": "ishm.speeds",
    "channel_coherence": "ishm.coherence", "campaign_coherence": "ishm.coherence",
    "coherence_evidence": "ishm.coherence",
}

__all__ = ["Channel", "Crossing", "TrainGeometry", "IshmError", "CrossingFormatError", "ParameterError",
           "__version__", *_LAZY]


def __getattr__(name):
    """Import a public name of :data:`_LAZY` from its module on first use."""
    if name not in _LAZY:
        raise AttributeError(f"module 'ishm' has no attribute {name!r}")
    value = getattr(import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
