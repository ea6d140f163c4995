"""The identification methods by name, apart from the identification itself.

The command line lists them in its help before it knows whether it will identify anything, so the
names live here, where importing them costs nothing (:mod:`ishm.identification` imports the whole
pipeline).
"""

from __future__ import annotations

__all__ = ["METHODS", "DEFAULT_METHOD"]

#: The identification methods: the default first, then the comparison methods kept for reference.
METHODS = ("cross-run-model", "cross-run-spectrum", "aligned-residual", "spectral-consensus")
#: The method ``ishm identify`` and :func:`ishm.identify` use unless told otherwise.
DEFAULT_METHOD = "cross-run-model"
