"""The inputs of a command: crossing files, and logger exports with their column maps.

:func:`read_any` reads one file of either kind, :func:`read_many` several.
"""

from __future__ import annotations

import warnings
from pathlib import Path

from ishm.crossing import Crossing
from ishm.errors import CrossingFormatError
from ishm.io.exports.assemble import read_export_quietly
from ishm.io.exports.columnmap import as_column_map, load_column_map
from ishm.io.exports.detect import read_text
from ishm.io.exports.messages import flattened
from ishm.io.native import FORMAT_VERSION, MAGIC, is_native, parse_native, read_crossing

__all__ = ["find_sidecar", "read_any", "read_many"]



def find_sidecar(path) -> Path | None:
    """The column-map sidecar next to ``path``, or None.

    Looks for ``<name>.toml`` (``dewesoft.csv.toml``), ``<stem>.toml``
    (``dewesoft.toml``) and ``<stem>.ishm.toml``.  Two or more of them is an
    error (which one is meant is not clear).
    """
    path = Path(path)
    names = [path.name + ".toml", path.stem + ".toml", path.stem + ".ishm.toml"]
    found = []
    for n in dict.fromkeys(names):
        p = path.with_name(n)
        if p != path and p.is_file():
            found.append(p)
    if len(found) > 1:
        raise CrossingFormatError(
            f"{path}: several column-map sidecars next to it ({', '.join(p.name for p in found)}); "
            "keep one or give the map explicitly (--map FILE.toml)"
        )
    return found[0] if found else None


def read_any(path, column_map=None) -> Crossing:
    """Read an ishm crossing file (CSV or npz) or a data-logger export.

    Parameters
    ----------
    path : str or Path
    column_map : ColumnMap or str or Path or dict or None
        For a logger export; ``None`` uses a sidecar next to the file
        (:func:`find_sidecar`).  Ignored for a crossing file.

    Raises
    ------
    CrossingFormatError
        For a logger export without a column map (the message says how to give
        one), and for every problem :func:`~ishm.io.exports.read_export` reports.
    """
    try:
        crossing, warned = _read_any(Path(path), column_map)
    except CrossingFormatError as exc:
        raise flattened(exc) from None
    for msg in warned:
        warnings.warn(msg, stacklevel=2)
    return crossing


def read_many(paths, column_map=None) -> list:
    """:func:`read_any` for several files, parsed in parallel; the first bad file (in order) raises."""
    from ishm._threads import thread_map

    def guarded(path):
        try:
            return _read_any(path, column_map), None
        except CrossingFormatError as exc:
            return None, flattened(exc)

    out = []
    for result, exc in thread_map(guarded, [Path(p) for p in paths]):
        if exc is not None:                       # the good files before it have had their warnings
            raise exc from None
        crossing, warned = result
        for msg in warned:
            warnings.warn(msg, stacklevel=2)
        out.append(crossing)
    return out


def _read_any(path: Path, column_map) -> tuple:
    """(crossing, warning messages) of one file of either kind."""
    if path.suffix == ".npz" and path.is_file():
        return read_crossing(path), []
    text = read_text(path)
    if is_native(text):
        return parse_native(text, source=str(path)), []
    if column_map is None:
        sidecar = find_sidecar(path)
        if sidecar is None:
            raise CrossingFormatError(
                f"{path} is not an ishm crossing CSV (its first line is not '# {MAGIC} {FORMAT_VERSION}'); to read it "
                "as a data-logger export give a column map: --time-column, --channel, --speed, --entry-time and "
                f"--units, or --map FILE.toml (or put {path.name}.toml, {path.stem}.toml or {path.stem}.ishm.toml "
                "next to it)"
            )
        cm = load_column_map(sidecar)
    else:
        cm = as_column_map(column_map)
    return read_export_quietly(path, cm, text=text)
