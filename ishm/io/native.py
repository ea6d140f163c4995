"""The crossing CSV: ishm's own file format for one crossing.

A plain comma-separated file that any CSV tool reads, with the run and channel
metadata in ``#`` lines above the column header::

    # ishm-crossing 1
    # fs_hz: 1000.0
    # t0_s: 0.0
    # speed_kmh: 135.0
    # entry_time_s: 1.2
    # span_m: 33.3
    # direction: "forward"
    # train: {"name": "...", "axle_distances_m": [0.0, 2.5, ...], "axle_bogies": [1, 1, ...], "bogie_spacing_m": 17.5}
    # history: ["simulated by sim 0.1.0 ..."]
    # extra: {"bridge": {...}, "seed": 1}
    # channel: {"name": "b2_front", "body": "bogie", "index": 2, "position": "front", "offset_m": 1.05, "quantity": "acceleration", "units": "m/s2"}
    # channel: ...
    time_s,b2_front,...
    0,0.0123,...

Every metadata value is JSON.  ``channel`` lines appear once per data column,
in column order.  The first column is the time in s; samples are uniform at
``fs_hz`` and the reader checks the time column against it.  Samples are in
the SI units given per channel.

A crossing whose speed changes has one more line, after ``extra``::

    # speed_profile: {"times_s": [...], "position_m": [...], "speed_m_s": [...], "position_sigma_m": [...]}

(the leading axle's position over time, :class:`ishm.crossing.SpeedProfile`).
It is optional: files without it — every file written before it existed —
read as constant-speed crossings, and a constant-speed crossing is written
without it, byte for byte as before.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from ishm.crossing import Channel, Crossing, SpeedProfile, TrainGeometry
from ishm.errors import CrossingFormatError, IshmError
from ishm.io.atomic import atomic_write

__all__ = ["read_crossing", "write_crossing", "write_crossing_npz", "MAGIC", "FORMAT_VERSION"]

MAGIC = "ishm-crossing"
FORMAT_VERSION = 1
_RUN_KEYS = ("fs_hz", "t0_s", "speed_kmh", "entry_time_s", "span_m", "direction", "train", "history", "extra")
#: Run keys written only when the crossing has them.
_OPTIONAL_KEYS = ("speed_profile",)


def _profile(meta: dict):
    """The speed profile of the metadata ``meta``, or None (files without one: constant speed)."""
    d = meta.get("speed_profile")
    return None if d is None else SpeedProfile.from_dict(d)


def _format_number(precision: int | None) -> str:
    return "%.17g" if precision is None else f"%.{int(precision)}g"


def write_crossing(crossing: Crossing, path, *, precision: int | None = 10) -> Path:
    """Write ``crossing`` as a crossing CSV.

    Parameters
    ----------
    crossing : Crossing
    path : str or Path
        Output file.  It is written to a temporary file in the same folder and
        renamed into place, so an interrupted write never leaves a file that
        looks complete.
    precision : int or None
        Significant digits of the samples; ``None`` writes the shortest
        representation that reads back to the identical float64 (17 digits).
        Reading back gives exactly the written values in either case.

    Returns
    -------
    Path
        The written file.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> import numpy as np
    >>> import ishm
    >>> c = ishm.Crossing(np.arange(100.0)[:, None] / 8, 100.0,
    ...                   [ishm.Channel("b2_front", "bogie", 2, "front")], speed_kmh=120.0)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     back = ishm.read_crossing(ishm.write_crossing(c, pathlib.Path(folder) / "run.csv"))
    >>> back.speed_kmh, bool(np.array_equal(back.samples("b2_front"), c.samples("b2_front")))
    (120.0, True)
    """
    path = Path(path)
    if precision is not None and not (1 <= int(precision) <= 17):
        raise IshmError(f"precision={int(precision)} must be between 1 and 17 significant digits, or None")
    header = csv_header(crossing)
    table = np.column_stack([crossing.times_s, crossing.data])
    fmt = _format_number(precision)
    row = ",".join(["%.17g"] + [fmt] * crossing.data.shape[1]) + "\n"
    # One C-level formatting call for the whole table is several times faster
    # than a Python loop over rows (numpy.savetxt).
    body = (row * table.shape[0]) % tuple(table.ravel())
    with atomic_write(path) as fh:
        fh.write(header.encode())
        fh.write(body.encode())
    return path


def csv_header(crossing: Crossing) -> str:
    """The ``#`` metadata lines and the column header of ``crossing``'s crossing CSV (ends in a newline)."""
    meta = crossing.metadata()
    lines = [f"# {MAGIC} {FORMAT_VERSION}"]
    for key in _RUN_KEYS + _OPTIONAL_KEYS:
        if key in meta:
            lines.append(f"# {key}: {json.dumps(meta[key], allow_nan=False)}")
    for ch in crossing.channels:
        lines.append("# channel: " + json.dumps({"name": ch.name, **ch.to_dict()}, allow_nan=False))
    for ch in crossing.channels:
        if "," in ch.name or "\n" in ch.name or '"' in ch.name:
            raise IshmError(f"channel name {ch.name!r} may not contain commas, quotes or newlines in a crossing CSV")
    lines.append(",".join(("time_s",) + crossing.channel_names))
    return "\n".join(lines) + "\n"


def write_crossing_npz(crossing: Crossing, path) -> Path:
    """Write ``crossing`` as a compact binary ``.npz``: float64 samples plus the same JSON metadata.

    About 3x smaller and 50x faster to write and read than the CSV; the round
    trip is exact.  :func:`read_crossing` reads both.
    """
    path = Path(path)
    if path.suffix != ".npz":
        raise IshmError(f"{path}: a binary crossing file must end in .npz")
    with atomic_write(path) as fh:
        np.savez(fh, data=np.asarray(crossing.data), meta=np.array(npz_metadata(crossing)))
    return path


def npz_metadata(crossing: Crossing) -> str:
    """The JSON metadata stored beside the samples in ``crossing``'s ``.npz``."""
    meta = crossing.metadata()
    meta["channels"] = [{"name": c.name, **c.to_dict()} for c in crossing.channels]
    meta["format"] = f"{MAGIC} {FORMAT_VERSION}"
    return json.dumps(meta, allow_nan=False)


def _read_npz(path: Path) -> Crossing:
    import zipfile

    try:
        with np.load(path, allow_pickle=False) as z:
            data, meta = z["data"], json.loads(str(z["meta"]))
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise CrossingFormatError(f"{path} is not an ishm binary crossing (.npz with data and meta): {exc}") from None
    if meta.get("format") != f"{MAGIC} {FORMAT_VERSION}":
        raise CrossingFormatError(f"{path}: unsupported binary crossing format {meta.get('format')!r}")
    try:
        train = meta.get("train")
        return Crossing(
            data=data, fs_hz=meta["fs_hz"], channels=[Channel(**c) for c in meta["channels"]], t0_s=meta["t0_s"],
            speed_kmh=meta.get("speed_kmh"), entry_time_s=meta.get("entry_time_s"), span_m=meta.get("span_m"),
            direction=meta.get("direction"), train=None if train is None else TrainGeometry.from_dict(train),
            history=tuple(meta.get("history") or ()), extra=dict(meta.get("extra") or {}),
            speed_profile=_profile(meta),
        )
    except (KeyError, TypeError) as exc:
        raise CrossingFormatError(f"{path}: incomplete metadata ({exc})") from None
    except IshmError as exc:
        raise CrossingFormatError(f"{path}: {exc}") from None


def _open_text(path: Path) -> str:
    if path.is_dir():
        raise CrossingFormatError(f"{path} is a directory, not a crossing file; give the CSV files inside it")
    if not path.exists():
        raise CrossingFormatError(f"{path}: no such file")
    raw = path.read_bytes()
    if not raw.strip():
        raise CrossingFormatError(f"{path} is empty; a crossing CSV needs a header and at least two rows")
    if b"\x00" in raw[:65536]:
        raise CrossingFormatError(f"{path} looks binary (contains NUL bytes); give a text CSV export")
    for encoding in ("utf-8-sig", "latin-1"):
        try:
            return raw.decode(encoding)
        except UnicodeDecodeError:
            continue
    raise CrossingFormatError(f"{path} is not text in UTF-8 or Latin-1")  # pragma: no cover


def is_native(text: str) -> bool:
    """True if ``text`` starts with the crossing CSV magic line."""
    first = text.lstrip("\ufeff").split("\n", 1)[0].strip()
    return first.startswith(f"# {MAGIC}")


def read_crossing(path) -> Crossing:
    """Read a crossing CSV (or ``.npz``) written by :func:`write_crossing`, :func:`write_crossing_npz` or ``ishm simulate``.

    Parameters
    ----------
    path : str or Path
        The file; a name ending ``.npz`` is read as the binary format, any other as the CSV.

    Returns
    -------
    Crossing

    Raises
    ------
    CrossingFormatError
        With a one-line message naming the file, the line and the fix.

    Examples
    --------
    >>> import ishm
    >>> c = ishm.read_crossing("runs/run_120kmh.csv")          # doctest: +SKIP
    >>> c.speed_kmh, c.channel_names[:2]                       # doctest: +SKIP
    (120.0, ('b1_front', 'b1_rear'))
    """
    path = Path(path)
    if path.suffix.lower() == ".npz" and path.is_file():
        return _read_npz(path)
    text = _open_text(path)
    if not is_native(text):
        raise CrossingFormatError(
            f"{path} is not an ishm crossing CSV (its first line is not '# {MAGIC} {FORMAT_VERSION}')"
        )
    return parse_native(text, source=str(path))


def parse_native(text: str, *, source: str = "<text>") -> Crossing:
    text = text.lstrip("\ufeff")
    if "\n" not in text[:65536] and "\r" in text:
        text = text.replace("\r", "\n")                 # old Mac line ends
    # the metadata and column header lines; the data rows stay one string for the C parser
    lines, offset = [], 0
    while offset < len(text):
        end = text.find("\n", offset)
        end = len(text) if end < 0 else end + 1
        line = text[offset:end].rstrip("\r\n")
        lines.append(line)
        offset = end
        if not line.startswith("#"):
            break                                           # the column header: data follow
    data_text = text[offset:]
    version = lines[0].strip()[len(f"# {MAGIC}"):].strip()
    if version != str(FORMAT_VERSION):
        raise CrossingFormatError(
            f"{source}: crossing CSV version {version or '?'} is not supported (this ishm reads version {FORMAT_VERSION})"
        )
    meta: dict = {}
    channels = []
    n_header = 1
    for lineno, line in enumerate(lines[1:], start=2):
        if not line.startswith("#"):
            break
        n_header = lineno
        body = line[1:].strip()
        if not body:
            continue
        key, sep, value = body.partition(":")
        key = key.strip()
        if not sep:
            raise CrossingFormatError(f"{source}, line {lineno}: metadata line must be '# key: JSON value'")
        try:
            parsed = json.loads(value)
        except json.JSONDecodeError as exc:
            raise CrossingFormatError(f"{source}, line {lineno}: value of {key!r} is not valid JSON ({exc.msg})") from None
        if key == "channel":
            if not isinstance(parsed, dict) or "name" not in parsed:
                raise CrossingFormatError(f"{source}, line {lineno}: a channel line needs a JSON object with a name")
            try:
                channels.append(Channel(**parsed))
            except TypeError as exc:
                raise CrossingFormatError(f"{source}, line {lineno}: bad channel description ({exc})") from None
            except IshmError as exc:
                raise CrossingFormatError(f"{source}, line {lineno}: {exc}") from None
        elif key in _RUN_KEYS + _OPTIONAL_KEYS:
            meta[key] = parsed
        else:
            raise CrossingFormatError(f"{source}, line {lineno}: unknown metadata key {key!r}")
    if "fs_hz" not in meta:
        raise CrossingFormatError(f"{source}: the header has no 'fs_hz' line (sampling rate in Hz)")
    if len(lines) <= n_header:
        raise CrossingFormatError(f"{source}: no column header and no data after the metadata lines")
    names = [n.strip() for n in lines[n_header].split(",")]
    if names[0] != "time_s":
        raise CrossingFormatError(f"{source}, line {n_header + 1}: the first column must be 'time_s', not {names[0]!r}")
    if names[1:] != [c.name for c in channels]:
        raise CrossingFormatError(
            f"{source}, line {n_header + 1}: column names {names[1:]} do not match the channel lines "
            f"{[c.name for c in channels]}"
        )
    table = _parse_table(data_text, len(names), source, first_line=n_header + 2)
    times = table[:, 0]
    fs = meta["fs_hz"]
    if not isinstance(fs, (int, float)) or not fs > 0:
        raise CrossingFormatError(f"{source}: fs_hz={fs!r} must be a positive sampling rate in Hz")
    check_time_column(times, source)
    t0 = float(meta.get("t0_s", times[0]))
    expected = t0 + np.arange(times.size) / fs
    err = np.max(np.abs(times - expected))
    if err > 0.01 / fs:
        raise CrossingFormatError(
            f"{source}: the time column deviates from uniform sampling at fs_hz={fs} by up to {err:.3g} s; "
            "fix fs_hz or the time column"
        )
    train = meta.get("train")
    try:
        return Crossing(
            data=table[:, 1:],
            fs_hz=fs,
            channels=channels,
            t0_s=t0,
            speed_kmh=meta.get("speed_kmh"),
            entry_time_s=meta.get("entry_time_s"),
            span_m=meta.get("span_m"),
            direction=meta.get("direction"),
            train=None if train is None else TrainGeometry.from_dict(train),
            history=tuple(meta.get("history") or ()),
            extra=dict(meta.get("extra") or {}),
            speed_profile=_profile(meta),
        )
    except IshmError as exc:
        raise CrossingFormatError(f"{source}: {exc}") from None


def _parse_table(data_text: str, n_columns: int, source: str, first_line: int) -> np.ndarray:
    """Parse comma-separated numeric rows (one string); every error names its line."""
    import pandas as pd

    def too_few(n):
        return CrossingFormatError(f"{source}: {n} data row(s); a crossing needs at least 2 samples")

    try:
        # blank lines are skipped by the parser itself; bytes parse faster than text
        frame = pd.read_csv(io.BytesIO(data_text.encode("utf-8")), header=None, engine="c", dtype=float,
                            na_filter=True, skip_blank_lines=True)
    except pd.errors.EmptyDataError:
        raise too_few(0) from None
    except (ValueError, pd.errors.ParserError) as exc:
        # Find the offending line ourselves for a precise message.
        for lineno, r in _data_lines(data_text, first_line):
            cells = r.split(",")
            if len(cells) != n_columns:
                raise _ragged_row(source, lineno, len(cells), n_columns) from None
            for c in cells:
                try:
                    float(c)
                except ValueError:
                    raise CrossingFormatError(
                        f"{source}, line {lineno}: {c.strip()!r} is not a number"
                    ) from None
        raise CrossingFormatError(f"{source}: cannot parse the data rows ({exc})") from None
    if frame.shape[0] < 2:
        raise too_few(frame.shape[0])
    if frame.shape[1] != n_columns:
        raise CrossingFormatError(f"{source}: data rows have {frame.shape[1]} fields where the header has {n_columns}")
    table = frame.to_numpy(dtype=float)
    bad = ~np.isfinite(table)
    if bad.any():
        r, c = (int(k) for k in np.argwhere(bad)[0])
        raise _not_finite(data_text, source, first_line, r, c, n_columns)
    return table


def _data_lines(data_text: str, first_line: int):
    """(line number in the file, line) of each data row, skipping blank lines as the parser does."""
    for k, line in enumerate(data_text.splitlines()):
        if line.strip():
            yield first_line + k, line


def _ragged_row(source: str, lineno: int, n_fields: int, n_columns: int) -> CrossingFormatError:
    return CrossingFormatError(
        f"{source}, line {lineno}: {n_fields} fields where the header has {n_columns}; "
        "repair or delete that row (a truncated or ragged row)"
    )


def _not_finite(data_text: str, source: str, first_line: int, row: int, col: int,
                n_columns: int) -> CrossingFormatError:
    """The error for data row ``row``'s non-finite value in column ``col``: a short row, or the cell as written."""
    lineno, line = next(item for k, item in enumerate(_data_lines(data_text, first_line)) if k == row)
    cells = line.split(",")
    if len(cells) != n_columns:            # the parser fills a short row's missing fields with NaN
        return _ragged_row(source, lineno, len(cells), n_columns)
    cell = cells[col].strip()
    return CrossingFormatError(
        f"{source}, line {lineno}: column {col + 1} is {repr(cell) if cell else 'empty'} (empty, NaN or inf); "
        "repair or drop that sample"
    )


def check_time_column(times: np.ndarray, source: str) -> None:
    """Raise CrossingFormatError unless ``times`` strictly increase."""
    d = np.diff(times)
    if np.any(d <= 0):
        k = int(np.flatnonzero(d <= 0)[0])
        what = "repeats" if d[k] == 0 else "goes backwards"
        raise CrossingFormatError(
            f"{source}: the time column {what} at sample {k + 1} ({float(times[k])!r} s then {float(times[k + 1])!r} s); "
            "times must strictly increase"
        )
