"""Reading and writing crossings.

:func:`read_crossing` reads the crossing CSV written by :func:`write_crossing`
(and by ``ishm simulate``); its format is documented in the README and in
:mod:`ishm.io.native`.  :func:`read_export` reads a data-logger export with a
column map (:mod:`ishm.io.exports`); :func:`read_any` reads either kind, and
:func:`read_many` the files :func:`expand_inputs` finds in files and folders
(:mod:`ishm.io.inputs`).
"""

from ishm.io.native import read_crossing, write_crossing, write_crossing_npz
from ishm.io.exports import ChannelSpec, ColumnMap, load_column_map, read_export
from ishm.io.inputs import expand_inputs, find_sidecar, read, read_any, read_many

__all__ = ["ChannelSpec", "ColumnMap", "expand_inputs", "find_sidecar", "load_column_map", "read", "read_any",
           "read_crossing", "read_export", "read_many", "write_crossing", "write_crossing_npz"]
