"""One-line error messages and the notes a read collects (history lines, warnings)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ishm.errors import CrossingFormatError

__all__ = ["ReadLog", "bad_map", "flattened", "one_line", "shown"]


def one_line(message) -> str:
    """``message`` with every run of whitespace (newlines included) made one space."""
    return " ".join(str(message).split())


def shown(value) -> str:
    """``repr(value)``, a numpy scalar shown as the Python value it holds (``-5.0``, not ``np.float64(-5.0)``)."""
    return repr(value.item() if isinstance(value, np.generic) else value)


def flattened(exc: CrossingFormatError) -> CrossingFormatError:
    """The same error, guaranteed on one line."""
    text = str(exc)
    return exc if "\n" not in text and "\r" not in text else CrossingFormatError(one_line(text))


def bad_map(source, message: str) -> CrossingFormatError:
    """The error for a column map: ``column map <source>: <message>``."""
    where = f"column map {source}" if source else "column map"
    return CrossingFormatError(one_line(f"{where}: {message}"))


@dataclass
class ReadLog:
    """What reading one export did: history notes, and the assumptions that are also warned.

    Attributes
    ----------
    notes : list of str
        Lines for the crossing's ``history``, in the order they happened.
    warnings : list of str
        The notes that are assumptions or resampling: warned after the read.
    """

    notes: list = field(default_factory=list)
    warnings: list = field(default_factory=list)

    def note(self, message: str) -> None:
        """Record ``message`` in the history."""
        self.notes.append(message)

    def assume(self, message: str) -> None:
        """Record ``message`` in the history and warn it."""
        self.notes.append(message)
        self.warnings.append(message)
