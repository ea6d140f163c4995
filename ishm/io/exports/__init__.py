"""Plain data-logger exports (Dewesoft, HBM catman, phyphox, …) read as a crossing.

A data logger writes a text table: perhaps some preamble lines, a row of
column names (often with the unit in brackets), and rows of numbers.  What the
table does not say — which column is which sensor, the train speed, the time
at which the train reaches the bridge, the train — comes from a **column map**,
a small TOML file (or command-line options), so the export is read as it is,
without editing it::

    # dewesoft.toml: how to read dewesoft.csv as a crossing
    time_column = "Time (s)"        # or time_index = "Sample" + fs_hz
    # fs_hz = 2400.0                # Hz; required with time_index, else a cross-check
    speed_kmh = 135.0               # constant, or speed_column = "GPS speed (km/h)"
    entry_time_s = 12.40            # or position_column = "Odometer (m)" + bridge_start_m = 1520.0
    span_m = 33.3
    train = "articulated-004"       # preset, or train_file = "my_train.toml"
    direction = "forward"           # forward: bogie b1 leads; reverse: last bogie leads
    # resample = true               # allow linear resampling of irregular times

    [channels."AI 1/AI 1"]          # the column name without its unit, or the full header
    body = "bogie"                  # bogie | carbody | wheelset | bridge | other
    index = 2                       # bogie b2
    position = "front"
    offset_m = 1.05                 # optional, m from the body centre, + towards travel
    units = "m/s2"                  # optional: overrides the unit in the header
    # name = "b2_front"             # optional: channel name (default b<index>_<position>)
    # quantity = "acceleration"     # acceleration | velocity | displacement | force | other

Further optional keys: ``time_units``, ``speed_units``, ``position_units``
(when a header gives none), ``max_speed_variation`` (default 0.10: the speed
column may vary by 10 % of its mean, the most ``ishm identify`` takes),
``delimiter`` and ``decimal`` (to override the detection).  Relative ``train_file`` paths are relative to the
map's folder.

:func:`ishm.io.read_any` reads either kind of file: an ishm crossing CSV (first
line ``# ishm-crossing``) through :func:`ishm.io.native.read_crossing`,
anything else as a logger export with the given column map or, if none is
given, with a sidecar next to it: ``<file name>.toml`` (``dewesoft.csv.toml``),
``<stem>.toml`` (``dewesoft.toml``) or ``<stem>.ishm.toml``.

The reading runs in stages, one module each: :mod:`~ishm.io.exports.detect`
(encoding, delimiter, decimal comma, preamble, header, unit row →
:class:`~ishm.io.exports.table.Table`), :mod:`~ishm.io.exports.timebase`
(time column or sample index, uniform sampling), :mod:`~ishm.io.exports.channels`
(mapped columns in SI units), :mod:`~ishm.io.exports.runinfo` (train, speed,
entry time), :mod:`~ishm.io.exports.speedprofile` (a speed column that varies
by more than 1 % as the crossing's speed profile) and
:mod:`~ishm.io.exports.assemble` (the crossing, its history and ``extra``); the
map itself is :mod:`~ishm.io.exports.columnmap`.

Detection (nothing to edit in the export)
-----------------------------------------
* Encoding: UTF-8 (with or without BOM), UTF-16 with BOM, else Latin-1.
* Delimiter: tab, ``;`` or ``,`` — the first that splits the last rows of the
  file consistently into two or more fields.
* Decimal comma: with ``;`` or tab delimiters, numbers written as ``1,234``.
* Header: the last non-numeric row (two or more fields) right above the first
  numeric row; everything above it is preamble (catman, Dewesoft).  If that row
  holds only units (``s``, ``g``, …) the row above it holds the names.
* Units: the bracketed suffix of a header — ``Time (s)``, ``AI 1 [g]``,
  ``Acceleration z (m/s^2)``, ``(mm/s2)``, ``[m/s²]``, ``[ms]`` — converted to
  SI (g = 9.80665 m/s²).  A map ``units`` key overrides it.
* Time: seconds or other time units; ISO 8601 timestamps
  (``2024-05-03 10:15:02.125``) or times of day, counted in s from the first
  sample; or a sample-index column with ``fs_hz``.  The crossing needs uniform
  sampling: intervals within 1 % of the median interval (and no drift of more
  than half an interval from the uniform grid) are taken as uniform at
  fs = 1/median interval (times rounded to their written digits, e.g.
  0.000416/0.000417 s at 2400 Hz, bias the median: then the least-squares
  interval is used if it meets the same limits, and the history says so); more irregular
  times are resampled linearly onto the median grid only with
  ``resample = true`` (recorded in the history, and warned), bridging gaps of
  at most 3 intervals.

Only the columns named in the map are read; the others are listed in
``extra["ignored_columns"]``.  Every problem raises
:class:`~ishm.errors.CrossingFormatError` with a one-line message naming the
file, the line or column, and the fix.
"""

from ishm.io.exports.assemble import read_export
from ishm.io.exports.channelspec import ChannelSpec
from ishm.io.exports.columnmap import ColumnMap, load_column_map
from ishm.io.exports.units import STANDARD_GRAVITY_M_S2, split_header, unit_factor

__all__ = ["ChannelSpec", "ColumnMap", "STANDARD_GRAVITY_M_S2", "load_column_map", "read_export", "split_header",
           "unit_factor"]
