"""One stored identification: a bridge's answer (or refusal) for one campaign, with what it rests on.

A :class:`HistoryRecord` is what the history store holds per campaign: the bridge, the time span of
its crossings (UTC), the answer in Hz with its standard uncertainty or the reason for a refusal,
which frequency it is (loaded or unloaded), the method and the ishm version that made it, the
evidence counts, the trains and speeds, the temperature where known and the identification's full
JSON (:meth:`ishm.identification.Identification.to_dict`).
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import numbers
from dataclasses import dataclass, field, replace

from ishm.errors import ParameterError
from ishm.messages import plain
from ishm.refers_to import LOADED, UNLOADED

__all__ = ["HistoryRecord", "record_from_identification", "parse_utc", "format_utc", "refers_label"]


def parse_utc(text, *, what: str = "time", end_of_day: bool = False) -> _dt.datetime:
    """An ISO 8601 time (``2024-05-03T10:15:04Z``; a time without a zone is taken as UTC) as an aware UTC datetime.

    ``end_of_day``: a date alone (``2024-03-31``) is the last microsecond of that day (UTC), for the end
    of a period whose ends are included; otherwise a date alone is its midnight.

    Raises
    ------
    ParameterError
        When ``text`` is not such a time (the message names ``what``).
    """
    if isinstance(text, _dt.datetime):
        value = text
    else:
        s = str(text).strip()
        if s.endswith(("Z", "z")):
            s = s[:-1] + "+00:00"
        try:
            value = _dt.datetime.fromisoformat(s)
        except ValueError:
            raise ParameterError(f"{what} {text!r} is not an ISO 8601 time like 2024-05-03T10:15:04Z") from None
        if end_of_day and _is_date_only(s):
            value += _dt.timedelta(days=1, microseconds=-1)
    if value.tzinfo is None:
        value = value.replace(tzinfo=_dt.timezone.utc)
    return value.astimezone(_dt.timezone.utc)


def _is_date_only(text: str) -> bool:
    try:
        _dt.date.fromisoformat(text)
    except ValueError:
        return False
    return True


def format_utc(value: _dt.datetime) -> str:
    """``value`` as the store writes it: ``YYYY-MM-DDTHH:MM:SS.ffffff+00:00`` (sorts as text in time order)."""
    return value.astimezone(_dt.timezone.utc).isoformat(timespec="microseconds")


def refers_label(refers_to: str | None) -> str:
    """``"unloaded"``, ``"loaded"`` or the text itself, for a ``refers_to`` string."""
    return {UNLOADED: "unloaded", LOADED: "loaded"}.get(refers_to, str(refers_to))


def _finite(value, what: str, unit: str) -> float:
    """``value`` as a float when it is a finite number (not text, not a bool), else ParameterError."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ParameterError(f"{what} {plain(value)} must be a finite number, {unit}")
    return float(value)


def _positive(value, what: str, unit: str) -> float:
    value = _finite(value, what, unit)
    if value <= 0:
        raise ParameterError(f"{what} {plain(value)} must be positive, {unit}")
    return value


@dataclass(frozen=True)
class HistoryRecord:
    """One campaign's identification as the history store holds it.

    Attributes
    ----------
    bridge_id : str
    start_utc, end_utc : datetime
        The first and last crossing of the campaign (aware, UTC).
    frequency_hz, uncertainty_hz : float or None
        The answer and its standard uncertainty (1σ), Hz: finite and positive; both None for a refusal.
    reason : str or None
        Why there is no answer (None when there is one).
    refers_to : str
        Which frequency the answer is (:data:`ishm.refers_to.LOADED` or ``UNLOADED``).
    method, ishm_version : str
    n_evidence, n_consistent, n_runs : int
        Independent pieces of evidence, those that agree, crossings in the campaign.
    trains : tuple of str
        The trains' names (as the crossings describe them), in run order.
    speeds_kmh : tuple of float
        The runs' speeds, km/h (finite, positive).
    temperature_c : float or None
        The temperature at the campaign, °C, where known; ``temperature_from`` says where it came from.
    identification : dict
        The identification's full JSON (no NaN or infinity anywhere in it).
    record_id : int or None
        The store's id (None before it is stored).
    """

    bridge_id: str
    start_utc: _dt.datetime
    end_utc: _dt.datetime
    frequency_hz: float | None
    uncertainty_hz: float | None
    reason: str | None
    refers_to: str
    method: str
    ishm_version: str
    n_evidence: int
    n_consistent: int
    n_runs: int
    trains: tuple = ()
    speeds_kmh: tuple = ()
    temperature_c: float | None = None
    temperature_from: str | None = None
    identification: dict = field(default_factory=dict, repr=False, compare=False)
    record_id: int | None = field(default=None, compare=False)

    def __post_init__(self):
        if not str(self.bridge_id).strip():
            raise ParameterError("a history record needs a bridge id (a non-empty text)")
        object.__setattr__(self, "start_utc", parse_utc(self.start_utc, what="start_utc"))
        object.__setattr__(self, "end_utc", parse_utc(self.end_utc, what="end_utc"))
        if self.end_utc < self.start_utc:
            raise ParameterError(f"bridge {self.bridge_id}: end_utc {format_utc(self.end_utc)} is before "
                                 f"start_utc {format_utc(self.start_utc)}")
        where = f"bridge {self.bridge_id}, {format_utc(self.start_utc)}"
        if (self.frequency_hz is None) == (self.reason is None):
            raise ParameterError(f"{where}: a record holds an answer with its uncertainty, or a refusal with its "
                                 "reason, not both or neither")
        if self.frequency_hz is not None:
            for name in ("frequency_hz", "uncertainty_hz"):
                object.__setattr__(self, name, _positive(getattr(self, name), f"{where}: {name}", "Hz"))
        elif self.uncertainty_hz is not None:
            raise ParameterError(f"{where}: a refusal has no uncertainty (uncertainty_hz "
                                 f"{plain(self.uncertainty_hz)} with no frequency_hz)")
        if self.temperature_c is not None:
            object.__setattr__(self, "temperature_c", _finite(self.temperature_c, f"{where}: temperature_c", "°C"))
        object.__setattr__(self, "trains", tuple(self.trains))
        object.__setattr__(self, "speeds_kmh", tuple(_positive(v, f"{where}: speeds_kmh", "km/h")
                                                     for v in self.speeds_kmh))
        try:
            json.dumps(self.identification, allow_nan=False)
        except ValueError:
            raise ParameterError(f"{where}: the identification's JSON holds NaN or infinity; JSON has no such "
                                 "numbers (write it with ishm identify --json)") from None
        except TypeError as exc:
            raise ParameterError(f"{where}: the identification is not JSON ({exc})") from None

    @property
    def mid_utc(self) -> _dt.datetime:
        """The middle of the campaign's time span (UTC)."""
        return self.start_utc + (self.end_utc - self.start_utc) / 2

    @property
    def answered(self) -> bool:
        return self.frequency_hz is not None

    def with_temperature(self, temperature_c: float | None, source: str | None) -> "HistoryRecord":
        """A copy with the temperature (°C) and where it came from."""
        return replace(self, temperature_c=None if temperature_c is None else float(temperature_c),
                       temperature_from=None if temperature_c is None else source)

    def describe(self) -> str:
        """One line: the bridge, the time span, the answer or the refusal."""
        when = f"{self.start_utc:%Y-%m-%d %H:%M}–{self.end_utc:%H:%M} UTC"
        if self.answered:
            what = f"{self.frequency_hz:.4f} ± {self.uncertainty_hz:.4f} Hz ({refers_label(self.refers_to)})"
        else:
            what = f"refused: {self.reason}"
        temp = "" if self.temperature_c is None else f", {self.temperature_c:.1f} °C"
        return f"{self.bridge_id} {when}: {what}; {self.n_runs} runs{temp}"


def record_from_identification(identification: dict, *, bridge_id: str, start_utc, end_utc, trains=(),
                               speeds_kmh=None, temperature_c=None, temperature_from=None,
                               ishm_version: str | None = None) -> HistoryRecord:
    """The :class:`HistoryRecord` of an identification's JSON (``Identification.to_dict()``).

    ``speeds_kmh`` defaults to the runs' speeds in the JSON; ``ishm_version`` to this ishm's.

    Raises
    ------
    ParameterError
        When ``identification`` is not an ishm identification (its ``format`` field) or lacks a field.
    """
    from ishm import __version__

    if not isinstance(identification, dict) or identification.get("format") != "ishm-identification":
        raise ParameterError("not an ishm identification: its JSON must have \"format\": \"ishm-identification\" "
                             "(as ishm identify --json writes it)")
    try:
        runs = identification["runs"]
        evidence = identification["evidence"]
        record = HistoryRecord(
            bridge_id=str(bridge_id), start_utc=start_utc, end_utc=end_utc,
            frequency_hz=identification["frequency_hz"], uncertainty_hz=identification["uncertainty_hz"],
            reason=identification["reason"], refers_to=identification["refers_to"], method=identification["method"],
            ishm_version=ishm_version or __version__, n_evidence=int(evidence["independent"]),
            n_consistent=int(evidence["consistent"]), n_runs=len(runs), trains=tuple(trains),
            speeds_kmh=tuple(r["speed_kmh"] for r in runs) if speeds_kmh is None else tuple(speeds_kmh),
            identification=identification)
    except (KeyError, TypeError) as exc:
        raise ParameterError(f"the identification's JSON lacks the field {exc} (write it with ishm identify --json)") \
            from None
    return record.with_temperature(temperature_c, temperature_from)
