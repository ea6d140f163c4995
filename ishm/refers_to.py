"""What an identified bridge frequency refers to: the loaded bridge or the unloaded n1.

The identification (:class:`ishm.identification.Identification`, its ``refers_to``) and the figures
(:mod:`ishm.plotting`) both say which of the two a frequency (Hz) is; the two strings live here,
apart from either, so that neither has to import the other for them.  They are written to the
identification's JSON as they are.
"""

from __future__ import annotations

__all__ = ["LOADED", "UNLOADED"]

#: What ``Identification.frequency_hz`` is: the loaded frequency (no masses for the unloaded estimate) ...
LOADED = "loaded bridge frequency seen by the bogies while the train is on the span"
#: ... or the unloaded n1, when the masses are at hand (given, or the train's model with the bridge weighed).
UNLOADED = "unloaded first bending frequency n1: the train's added mass taken out"
