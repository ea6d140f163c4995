"""Reading and writing crossings.

:func:`read_crossing` reads the crossing CSV written by :func:`write_crossing`
(and by ``ishm simulate``); its format is documented in the README and in
:mod:`ishm.io.native`.
"""

from ishm.io.native import read_crossing, write_crossing, write_crossing_npz
from ishm.io.logger import (  # noqa: F401
    ChannelSpec, ColumnMap, find_sidecar, load_column_map, read_any, read_export, read_many,
)

__all__ = ["read_crossing", "write_crossing", "write_crossing_npz"]
