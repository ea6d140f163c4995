"""Detect how an export is written and split it into a :class:`~ishm.io.exports.table.Table`.

Encoding (UTF-8 with or without BOM, UTF-16 with BOM, else Latin-1), delimiter
(tab, ``;`` or ``,``), decimal comma, the preamble above the header, the header
row, and a separate unit row under the names.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ishm.errors import CrossingFormatError
from ishm.io.exports.cells import DECIMAL_COMMA, MISSING, is_value
from ishm.io.exports.messages import one_line
from ishm.io.exports.table import Table
from ishm.io.exports.units import ALL_UNITS, canonical_unit

__all__ = ["parse_table", "read_text"]


def read_text(path: Path) -> str:
    """The text of an export, decoded; refuses directories, missing, binary and empty files."""
    if path.is_dir():
        raise CrossingFormatError(f"{path} is a directory, not a data-logger export; give one of the files inside it")
    if not path.exists():
        raise CrossingFormatError(f"{path}: no such file; check the path")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise CrossingFormatError(one_line(f"cannot read {path}: {exc.strerror or exc}")) from None
    text = _decode(raw, path).lstrip("\ufeff")
    if not text.strip():
        raise CrossingFormatError(
            f"{path} is empty; a logger export needs a header row and at least two data rows"
        )
    return text


def _decode(raw: bytes, path: Path) -> str:
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        try:
            text = raw.decode("utf-16")
        except UnicodeDecodeError:
            raise CrossingFormatError(f"{path} starts with a UTF-16 mark but is not UTF-16 text; "
                                      "export it again as text") from None
        if "\x00" in text:
            raise CrossingFormatError(f"{path} looks binary (contains NUL characters); export the recording as text")
        return text
    if b"\x00" in raw:
        raise CrossingFormatError(
            f"{path} looks binary (contains NUL bytes); export the recording from the logger software "
            "as text (CSV or TXT)"
        )
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def parse_table(text: str, src: str, delimiter: str | None = None, decimal: str | None = None) -> Table:
    """Split an export's text into its header and data rows.

    Parameters
    ----------
    text : str
        The export, decoded.
    src : str
        The file, for messages.
    delimiter, decimal : str or None
        The map's overrides; None detects them.
    """
    lines = _lines(text)
    delimiter = delimiter or _detect_delimiter(lines, src)
    rows, linenos = [], []
    for k, line in enumerate(lines):
        if line.strip():
            rows.append(_split(line, delimiter, src, k + 1))
            linenos.append(k + 1)
    header_at = _find_header(rows)
    if header_at is None:
        _raise_no_header(rows, src, delimiter)
    header, units_row = _merged_unit_row(rows, header_at)
    data, data_lines = rows[header_at + 1:], linenos[header_at + 1:]
    n = len(header)
    if data and all(len(r) == n + 1 and r[-1] == "" for r in data):
        data = [r[:-1] for r in data]          # a trailing delimiter on every data row
    for r, ln in zip(data, data_lines):
        if len(r) != n:
            raise CrossingFormatError(
                f"{src}, line {ln}: {len(r)} field(s) where the header (line {linenos[header_at]}) has {n}; "
                "repair or delete that row (ragged or truncated row)"
            )
    if len(data) < 2:
        raise CrossingFormatError(
            f"{src}: only {len(data)} data row under the header (line {linenos[header_at]}); "
            "a crossing needs at least 2 samples"
        )
    decimal = decimal or _detect_decimal(data, delimiter)
    return Table(src, delimiter, decimal, header, linenos[header_at], data, data_lines, units_row)


def _raise_no_header(rows: list, src: str, delimiter: str) -> None:
    if rows and _numeric_row(rows[0]):
        raise CrossingFormatError(
            f"{src}: no header row: the file starts with numbers; a logger export needs a row of column "
            "names above the data"
        )
    shown = {"\t": "tab", ";": "';'", ",": "','"}.get(delimiter, repr(delimiter))
    raise CrossingFormatError(
        f"{src}: no data rows found under a header: no numeric row follows a row of column names "
        f"(split at {shown}); export the data with its header"
    )


def _merged_unit_row(rows: list, header_at: int) -> tuple:
    """The full headers, and whether the header row held only units (the names being the row above)."""
    header = rows[header_at]
    units_row = False
    if header_at >= 1 and not _numeric_row(rows[header_at - 1]) and len(rows[header_at - 1]) == len(header) \
            and any(header) and all((not c) or canonical_unit(c) in ALL_UNITS for c in header):
        names = rows[header_at - 1]
        header = [f"{n} [{u}]" if u else n for n, u in zip(names, header)]
        units_row = True
    return [" ".join(h.split()) for h in header], units_row


def _lines(text: str) -> list:
    if "\n" not in text and "\r" in text:
        return text.split("\r")
    return [line[:-1] if line.endswith("\r") else line for line in text.split("\n")]


def _split(line: str, delimiter: str, src: str, lineno: int) -> list:
    if '"' not in line:
        return [c.strip() for c in line.split(delimiter)]
    try:
        row = next(csv.reader([line], delimiter=delimiter, quotechar='"', skipinitialspace=True, strict=False), [])
    except csv.Error as exc:
        raise CrossingFormatError(one_line(f"{src}, line {lineno}: cannot split the row ({exc})")) from None
    return [c.strip() for c in row]


def _numeric_row(cells: list) -> bool:
    """True for a data-like row: most of its cells are numbers, timestamps or missing values.

    Some cells may be text (an event or status column); a header row has
    (almost) no numbers.
    """
    values = numeric = 0
    for c in cells:
        if is_value(c):
            values += 1
            numeric += 1
        elif not c or c.lower() in MISSING:
            numeric += 1
    return values > 0 and numeric > 0.5 * len(cells)


def _detect_delimiter(lines: list, src: str) -> str:
    tail = [(k, ln) for k, ln in enumerate(lines) if ln.strip()][-50:]
    if not tail:
        raise CrossingFormatError(f"{src} is empty; a logger export needs a header row and at least two data rows")
    for d in ("\t", ";", ","):
        counts = [len(_split(ln, d, src, k + 1)) for k, ln in tail]
        values, freq = np.unique(counts, return_counts=True)
        mode = int(values[np.argmax(freq)])
        if mode >= 2 and freq.max() >= 0.8 * len(counts):
            return d
    raise CrossingFormatError(
        f"{src}: no delimiter found: the last rows do not split consistently into two or more columns at tab, ';' "
        "or ','; a logger export needs a time column and at least one channel column (or set delimiter in the map)"
    )


def _find_header(rows: list) -> int | None:
    """Index of the header row: the last non-numeric row above the block of numeric rows.

    Candidates are non-numeric rows of two or more fields followed by a numeric
    row.  The first candidate whose following rows (two or more, or up to the
    end of the file) are numeric with its number of fields wins; failing that,
    the first with one such row; failing that, the first candidate (whose
    ragged data is then reported).
    """
    cache: dict = {}

    def numeric(k: int) -> bool:
        if k not in cache:
            cache[k] = _numeric_row(rows[k])
        return cache[k]

    candidates = []
    for h in range(len(rows) - 1):
        if len(rows[h]) < 2 or numeric(h) or not numeric(h + 1):
            continue
        n = len(rows[h])
        run = 0
        while h + 1 + run < len(rows) and run < 2 and len(rows[h + 1 + run]) == n and numeric(h + 1 + run):
            run += 1
        to_end = h + 1 + run == len(rows)
        if run >= 2 or (run >= 1 and to_end):
            return h                     # the common case: stop scanning at the data block
        candidates.append((h, run))
    for h, run in candidates:
        if run >= 1:
            return h
    return candidates[0][0] if candidates else None


def _detect_decimal(rows: list, delimiter: str) -> str:
    if delimiter == ",":
        return "."
    for r in rows[:200] + rows[-200:]:
        for c in r:
            if DECIMAL_COMMA.match(c):
                return ","
    return "."


