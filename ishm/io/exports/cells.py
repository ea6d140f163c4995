"""What a cell of an export holds: a number, a timestamp, a time of day, or a missing value."""

from __future__ import annotations

import re

__all__ = ["DATETIME", "DECIMAL_COMMA", "MISSING", "NUMBER", "TIME_OF_DAY", "is_timestamp", "is_value"]

#: A decimal number, with a point or a comma.
NUMBER = re.compile(r"[+-]?(?:\d+(?:[.,]\d*)?|[.,]\d+)(?:[eE][+-]?\d+)?\Z")
#: A number written with a decimal comma (``1,234``).
DECIMAL_COMMA = re.compile(r"[+-]?\d*,\d+(?:[eE][+-]?\d+)?\Z")
#: An ISO 8601 date and time (``2024-05-03 10:15:02.125``).
DATETIME = re.compile(r"\d{4}-\d{2}-\d{2}[T ]\d{2}:\d{2}(?::\d{2}(?:[.,]\d+)?)?(?:Z|[+-]\d{2}:?\d{2})?\Z")
#: A time of day (``10:15:02,125``).
TIME_OF_DAY = re.compile(r"\d{1,2}:\d{2}:\d{2}(?:[.,]\d+)?\Z")
#: How loggers write a missing or non-finite value (lower case).
MISSING = {"nan", "+nan", "-nan", "inf", "+inf", "-inf", "infinity", "+infinity", "-infinity",
           "na", "n/a", "#n/a", "null", "none"}


def is_timestamp(text: str) -> bool:
    """True for an ISO 8601 date and time or a time of day."""
    return bool(DATETIME.match(text) or TIME_OF_DAY.match(text))


def is_value(text: str) -> bool:
    """True for a number or a timestamp (what a data row holds)."""
    return bool(NUMBER.match(text)) or is_timestamp(text)
