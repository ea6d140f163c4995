"""The inputs of a command: crossing files, logger exports with their column maps, and folders of them.

:func:`expand_inputs` turns the paths a user gives into the crossing files
they mean (a folder stands for the crossing files in it, in the order of its
``manifest.json`` when it has one); :func:`read_any` reads one file of either
kind, :func:`read_many` several.
"""

from __future__ import annotations

import json
import logging
import os
import warnings
from pathlib import Path

from ishm.crossing import Crossing
from ishm.errors import CrossingFormatError
from ishm.io.exports.assemble import read_export_quietly
from ishm.io.exports.columnmap import as_column_map, load_column_map
from ishm.io.exports.detect import read_text
from ishm.io.exports.messages import flattened, one_line
from ishm.io.native import FORMAT_VERSION, MAGIC, is_native, parse_native, read_crossing

__all__ = ["MANIFEST_FORMAT", "MANIFEST_NAME", "expand_inputs", "find_sidecar", "read", "read_any", "read_many"]

logger = logging.getLogger(__name__)

#: File name of the manifest ``ishm simulate`` writes last into its folder.
MANIFEST_NAME = "manifest.json"
#: The manifest's ``format`` value.
MANIFEST_FORMAT = "ishm-simulation-manifest"
_MANIFEST_VERSION = 1
_CROSSING_SUFFIXES = (".csv", ".npz")
_NEVER_CROSSINGS = (".toml", ".json")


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


def expand_inputs(paths) -> list:
    """The crossing files that ``paths`` name, in order: a file as itself, a folder as its crossing files.

    A folder with a ``manifest.json`` (written last by ``ishm simulate``)
    stands for exactly the files the manifest lists, in its order.  A folder
    without one stands for its crossing files sorted by name: ``*.csv`` and
    ``*.npz`` files, and logger exports of any name that have a column-map
    sidecar (:func:`find_sidecar`); sidecars, other ``.toml`` and ``.json``
    files and hidden files are not crossings.  Files are not opened here, so a
    file that does not exist is reported by the reader.

    Parameters
    ----------
    paths : path or sequence of paths

    Returns
    -------
    list of pathlib.Path

    Raises
    ------
    CrossingFormatError
        For a folder that holds no crossing file, a manifest that cannot be
        read, a manifest that lists a file missing from its folder, or a
        manifest given instead of its folder.
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    files: list = []
    for path in map(Path, paths):
        if path.name == MANIFEST_NAME and not path.is_dir():
            raise CrossingFormatError(f"{path} is the manifest of an `ishm simulate` folder, not a crossing; give the "
                                      f"folder {path.parent} to read the crossings it lists")
        files.extend(_folder_crossings(path) if path.is_dir() else [path])
    return files


def _folder_crossings(folder: Path) -> list:
    """The crossing files a folder stands for: its manifest's, or its own sorted by name."""
    manifest = folder / MANIFEST_NAME
    if manifest.is_file():
        return _manifest_files(folder, manifest)
    try:
        entries = sorted(folder.iterdir())
    except OSError as exc:
        raise CrossingFormatError(one_line(f"cannot list folder {folder}: {exc.strerror or exc}")) from None
    files = [p for p in entries if _is_crossing_file(p)]
    if not files:
        raise CrossingFormatError(
            f"folder {folder} holds no crossing files (*.csv or *.npz crossings, or logger exports with a "
            "column-map sidecar); give the files themselves or another folder"
        )
    if any(p.name.startswith("crossing_") for p in files):
        logger.warning("%s has crossing_* files but no %s: it may be an unfinished `ishm simulate` run (the "
                       "manifest is written last); reading the %d crossing files found", folder, MANIFEST_NAME,
                       len(files))
    return files


def _is_crossing_file(path: Path) -> bool:
    """True for a ``.csv`` or ``.npz`` file, or a file with a column-map sidecar (not hidden, not a map)."""
    name = path.name
    if name.startswith(".") or path.suffix.lower() in _NEVER_CROSSINGS or not path.is_file():
        return False
    return path.suffix.lower() in _CROSSING_SUFFIXES or find_sidecar(path) is not None


def _manifest_files(folder: Path, manifest: Path) -> list:
    """The crossing files a simulation manifest lists, in its order; each must be in the folder."""
    try:
        doc = json.loads(manifest.read_text(encoding="utf-8"))
    except OSError as exc:
        raise CrossingFormatError(one_line(f"cannot read {manifest}: {exc.strerror or exc}")) from None
    except (UnicodeDecodeError, ValueError) as exc:
        raise CrossingFormatError(one_line(
            f"{manifest} is not valid JSON ({exc}); restore it, or move it away to read every crossing file "
            "in the folder"
        )) from None
    if not isinstance(doc, dict) or doc.get("format") != MANIFEST_FORMAT:
        raise CrossingFormatError(f"{manifest} is not an ishm simulation manifest (no \"format\": "
                                  f"\"{MANIFEST_FORMAT}\"); move it away to read every crossing file in the folder")
    if doc.get("version") != _MANIFEST_VERSION:
        raise CrossingFormatError(f"{manifest}: manifest version {doc.get('version')!r} is not supported (this "
                                  f"ishm reads version {_MANIFEST_VERSION})")
    entries = doc.get("crossings")
    names = [e.get("file") if isinstance(e, dict) else None for e in entries] if isinstance(entries, list) else None
    if names is None or not all(isinstance(n, str) and n.strip() and Path(n).name == n for n in names):
        raise CrossingFormatError(f"{manifest}: \"crossings\" must list entries whose \"file\" is the name of a "
                                  "file in the folder")
    if not names:
        raise CrossingFormatError(f"{manifest} lists no crossing files; the folder {folder} holds no crossings "
                                  "to read")
    missing = [n for n in names if not (folder / n).is_file()]
    if missing:
        more = f" (and {len(missing) - 1} more of the {len(names)} it lists)" if len(missing) > 1 else ""
        raise CrossingFormatError(
            f"{manifest} lists {missing[0]}, which is missing from {folder}{more}; restore it, or give the "
            "crossing files that are there instead of the folder"
        )
    return [folder / n for n in names]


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


def read(paths, column_map=None) -> list:
    """Read a campaign: the crossings in a file, a folder, or a list of them.

    Parameters
    ----------
    paths : str, os.PathLike or sequence of them
        Crossing files (``.csv`` or ``.npz`` as ``ishm simulate`` and
        :func:`~ishm.io.write_crossing` write them), data-logger exports with
        a column-map sidecar, or folders of them (a folder written by
        ``ishm simulate`` is read through its ``manifest.json``).
    column_map : ishm.io.ColumnMap, mapping, path or None
        For logger exports without a sidecar: which column is which sensor,
        and the run data (speed, entry time, span, train).

    Returns
    -------
    list of ishm.Crossing
        In the order of the files (a folder's in its manifest's order, else
        sorted by name).

    Raises
    ------
    ishm.CrossingFormatError
        No paths, a file that cannot be read, a folder with no crossing files,
        a manifest that lists a missing file, or a manifest given instead of
        its folder; the message names it.

    Examples
    --------
    >>> import ishm
    >>> crossings = ishm.read("runs/")                       # doctest: +SKIP
    >>> [c.speed_kmh for c in crossings]                     # doctest: +SKIP
    [100.0, 120.0, 140.0, 160.0, 180.0, 200.0]
    """
    return _read_campaign(paths, column_map)


def read_many(paths, column_map=None) -> list:
    """:func:`read_any` for the files :func:`expand_inputs` finds in ``paths``, parsed in parallel: :func:`read`.

    The crossings come in the order of the files; the first bad file (in that
    order) raises, and so does an empty ``paths``.
    """
    return _read_campaign(paths, column_map)


def _read_campaign(paths, column_map) -> list:
    """:func:`read` and :func:`read_many`: their warnings name the line that called them."""
    from ishm._threads import thread_map

    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    paths = list(paths)
    if not paths:
        raise CrossingFormatError("no input files given: give crossing files, data-logger exports or folders of them")

    def guarded(path):
        try:
            return _read_any(path, column_map), None
        except CrossingFormatError as exc:
            return None, flattened(exc)

    out = []
    for result, exc in thread_map(guarded, expand_inputs(paths)):
        if exc is not None:                       # the good files before it have had their warnings
            raise exc from None
        crossing, warned = result
        for msg in warned:
            warnings.warn(msg, stacklevel=3)      # 1: here, 2: read or read_many, 3: their caller
        out.append(crossing)
    return out


def _read_any(path: Path, column_map) -> tuple:
    """(crossing, warning messages) of one file of either kind."""
    if path.suffix.lower() == ".npz" and path.is_file():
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
