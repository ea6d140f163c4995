"""A logger export's table as detected: header, data cells, their lines; columns found and read as numbers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ishm.errors import CrossingFormatError
from ishm.io.exports.messages import one_line
from ishm.io.exports.units import UNITS, canonical_unit, known_units, split_header

__all__ = ["Table"]

_DELIMITERS_SHOWN = {"\t": "tab", ";": "';'", ",": "','"}


@dataclass
class Table:
    """The cells of an export under its header, as text.

    Attributes
    ----------
    source : str
        The file, for messages.
    delimiter, decimal : str
        Field delimiter and decimal sign.
    header : list of str
        Full column headers (name and bracketed unit), whitespace collapsed.
    header_line : int
        1-based line of the header row in the file.
    rows : list of list of str
        The data rows' cells.
    linenos : list of int
        1-based line of each data row in the file.
    units_row : bool
        True if the units came from a separate row under the names.
    """

    source: str
    delimiter: str
    decimal: str
    header: list
    header_line: int
    rows: list
    linenos: list
    units_row: bool = False

    @property
    def delimiter_shown(self) -> str:
        """The delimiter for messages: ``tab``, ``';'``, ``','``."""
        return _DELIMITERS_SHOWN.get(self.delimiter, repr(self.delimiter))

    def column(self, j: int) -> list:
        """The cells of column ``j``, as written."""
        return [r[j] for r in self.rows]

    def find(self, column: str, what: str) -> int:
        """Index of the column a map names, by full header or by name without its unit.

        ``what`` names the map's entry in messages (``"time column"``, ``"channel"``, …).
        """
        want = " ".join(str(column).split())
        full = [j for j, h in enumerate(self.header) if h == want]
        if len(full) == 1:
            return full[0]
        base = [j for j, h in enumerate(self.header) if split_header(h)[0] == want]
        hits = full or base
        if len(hits) == 1:
            return hits[0]
        if len(hits) > 1:
            raise CrossingFormatError(
                f"{self.source}: {what} {column!r} matches several columns "
                f"({', '.join(self.header[j] for j in hits)}); name the full header in the column map"
            )
        raise CrossingFormatError(one_line(
            f"{self.source}: {what} {column!r} is not a column of this file; its columns are "
            f"{', '.join(repr(h) for h in self.header)} (header at line {self.header_line})"
        ))

    def unit_of(self, j: int, override: str | None, kind: str, key: str) -> tuple:
        """(canonical unit, factor to SI, unit as written) of column ``j``; (None, None, None) without a unit.

        ``override`` is the map's unit for the column (it wins over the
        header's); ``key`` is the map key that gives it, for messages.
        """
        written = override if override is not None else split_header(self.header[j])[1]
        if written is None or not written.strip():
            return None, None, None
        if kind == "other":
            return written, 1.0, written
        u = canonical_unit(written)
        if u not in UNITS[kind]:
            raise CrossingFormatError(one_line(
                f"{self.source}, column {self.header[j]!r}: unknown {kind} unit {written!r}; known units are "
                f"{known_units(kind)}; give {key} = \"…\" in the column map"
                + (" (or --units COLUMN=UNIT)" if key == "units" else "") + " to override it"
            ))
        return u, UNITS[kind][u], written

    def floats(self, j: int) -> np.ndarray:
        """Column ``j`` as finite floats; a cell that is not one raises, naming its line."""
        cells = self.column(j)
        self._check_decimal_sign(j, cells)
        if self.decimal == ",":
            cells = [c.replace(",", ".") for c in cells]
        try:
            values = np.array(cells, dtype=float)
        except (ValueError, OverflowError):
            self._raise_first_bad_cell(j, cells)
            values = np.array([float(c) for c in cells])
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            k = int(bad[0])
            raise CrossingFormatError(
                f"{self.source}, line {self.linenos[k]}, column {self.header[j]!r}: the cell is "
                f"{self.column(j)[k]!r} (NaN or inf); repair or delete that row"
            )
        return values

    def _check_decimal_sign(self, j: int, cells: list) -> None:
        wrong = "." if self.decimal == "," else ","
        bad = next((k for k, c in enumerate(cells) if wrong in c), None)
        if bad is not None:
            raise CrossingFormatError(
                f"{self.source}, line {self.linenos[bad]}, column {self.header[j]!r}: {cells[bad]!r} mixes "
                f"decimal {'points' if wrong == '.' else 'commas'} into a file that uses decimal "
                f"{'commas' if wrong == '.' else 'points'}; repair that value (or set decimal in the map)"
            )

    def _raise_first_bad_cell(self, j: int, cells: list) -> None:
        for k, c in enumerate(cells):
            try:
                float(c)
            except (ValueError, OverflowError):
                what = "is empty" if not c else f"is {self.column(j)[k]!r}, not a number"
                raise CrossingFormatError(one_line(
                    f"{self.source}, line {self.linenos[k]}, column {self.header[j]!r}: the cell {what}; "
                    "repair or delete that row"
                )) from None
