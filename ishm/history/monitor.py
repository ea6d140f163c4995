"""One bridge's monitoring in one call: temperatures attached, the model fitted, the residuals watched."""

from __future__ import annotations

import datetime as _dt
import logging
from dataclasses import dataclass

from ishm.errors import IshmError, ParameterError
from ishm.history.compensate import DEFAULT_KNEE_C, DEFAULT_T0_C, check_temperatures, fit_compensation
from ishm.history.detect import DAYS_PER_YEAR, design_cusum, detect_change
from ishm.history.record import format_utc, parse_utc
from ishm.history.temperature import attach_temperatures

__all__ = ["BridgeMonitoring", "monitor_bridge", "monitor_bridges", "reference_period", "DEFAULT_REFERENCE_DAYS", "DEFAULT_ARL0"]

#: The reference period when none is given: the bridge's first 90 days of campaigns.
DEFAULT_REFERENCE_DAYS = 90.0
#: The in-control ARL when none is given: ten years of daily campaigns.
DEFAULT_ARL0 = 3652.5

log = logging.getLogger(__name__)


def reference_period(records, bridge_id: str, given=None, *, days: float = DEFAULT_REFERENCE_DAYS) -> tuple:
    """``given`` (start, end) as UTC datetimes, or the first ``days`` days of the bridge's campaigns; and how chosen."""
    if given is not None:
        return (parse_utc(given[0], what="reference start"),
                parse_utc(given[1], what="reference end", end_of_day=True)), "given"
    mine = sorted(r.start_utc for r in records if r.bridge_id == bridge_id)
    if not mine:
        raise ParameterError(f"bridge {bridge_id!r} has no campaigns in the store")
    return (mine[0], mine[0] + _dt.timedelta(days=days)), f"the bridge's first {days:g} days (default)"


def campaigns_per_year(records) -> float | None:
    """The campaign rate of ``records`` (per year), from their first and last start."""
    times = sorted(r.start_utc for r in records)
    if len(times) < 2 or times[-1] == times[0]:
        return None
    return (len(times) - 1) / ((times[-1] - times[0]).total_seconds() / 86400.0 / DAYS_PER_YEAR)


@dataclass(frozen=True)
class BridgeMonitoring:
    """A bridge's compensation, residuals and CUSUM detection, with the notes on what was left out."""

    bridge_id: str
    compensation: object
    residuals: object
    detection: object
    reference_from: str
    campaigns_per_year: float | None
    notes: tuple

    def summary(self) -> str:
        d = self.detection
        lines = [self.compensation.summary(), f"  reference period: {self.reference_from}",
                 f"  {len(self.residuals)} campaigns compensated, {len(self.residuals.skipped)} left out "
                 "(refused or without a temperature)",
                 "  " + d.design.summary(), "  " + d.design.false_alarm_text(self.campaigns_per_year)]
        lines += [f"  note: {n}" for n in self.notes]
        lines += ([a.describe() for a in d.alerts] or [f"no alert on bridge {self.bridge_id}"])
        return "\n".join(lines)

    def to_dict(self) -> dict:
        d = self.detection
        return {"format": "ishm-history-detection", "version": 1, "bridge_id": self.bridge_id,
                "compensation": self.compensation.to_dict(), "reference_from": self.reference_from,
                "n_compensated": len(self.residuals), "n_left_out": len(self.residuals.skipped),
                "cusum": {"k": d.design.k, "h": d.design.h, "side": d.design.side, "arl0_campaigns": d.design.arl0,
                          "arl0_markov_campaigns": d.design.arl0_markov, "shift_sigma": d.design.shift_sigma,
                          "arl_at_shift_campaigns": d.design.arl_at_shift,
                          "campaigns_per_year": self.campaigns_per_year},
                "alerts": [a.to_dict() for a in d.alerts],
                "residuals": [{"time_utc": format_utc(t), "record_id": i, "temperature_c": float(tc),
                               "frequency_hz": float(f), "predicted_hz": float(p), "residual_hz": float(r),
                               "uncertainty_hz": float(u), "z": float(z)}
                              for t, i, tc, f, p, r, u, z in zip(self.residuals.times_utc, self.residuals.record_ids,
                                                                 self.residuals.temperature_c,
                                                                 self.residuals.frequency_hz,
                                                                 self.residuals.predicted_hz, self.residuals.r_hz,
                                                                 self.residuals.u_hz, self.residuals.z)],
                "notes": list(self.notes)}


def monitor_bridge(records, bridge_id: str, *, reference=None, temperature=None, t0_c: float = DEFAULT_T0_C,
                   knee_c=DEFAULT_KNEE_C, arl0: float = DEFAULT_ARL0, shift_sigma: float = 1.0,
                   side: str = "down") -> BridgeMonitoring:
    """Attach temperatures (a :class:`TemperatureSeries` or the records' own), fit, compensate and detect.

    Parameters as :func:`fit_compensation` and :func:`design_cusum`; ``reference`` None is the bridge's
    first :data:`DEFAULT_REFERENCE_DAYS` days.
    """
    mine = [r for r in records if r.bridge_id == bridge_id]
    if not mine:
        raise ParameterError(f"bridge {bridge_id!r} has no campaigns in the store")
    mine, notes = attach_temperatures(mine, temperature)
    period, how = reference_period(mine, bridge_id, reference)
    comp = fit_compensation(mine, bridge_id, period, t0_c=t0_c, knee_c=knee_c)
    residuals = comp.residuals(mine)
    design = design_cusum(arl0, shift_sigma=shift_sigma, side=side)
    detection = detect_change(residuals, design, f0_hz=comp.coefficients["f0_hz"][0])
    if len(notes) > 3:
        notes = notes[:3] + [f"... and {len(notes) - 3} more campaign(s) without a temperature from the series"]
    return BridgeMonitoring(bridge_id, comp, residuals, detection, how, campaigns_per_year(mine), tuple(notes))


def monitor_bridges(records, bridge_ids, **options) -> tuple:
    """:func:`monitor_bridge` on each of ``bridge_ids``; a bridge that cannot be analysed does not stop the others.

    ``options`` as :func:`monitor_bridge`.  Returns ``(monitored, failures)``: the
    :class:`BridgeMonitoring` of each bridge analysed, and ``(bridge_id, reason)`` of each that could
    not be (too few reference answers, no temperatures, ...), both in the order of ``bridge_ids``.

    Raises
    ------
    ParameterError
        When the options themselves are bad (T0 or the knee not finite, the CUSUM cannot be designed):
        no bridge could use them.
    """
    check_temperatures(options.get("t0_c", DEFAULT_T0_C), options.get("knee_c", DEFAULT_KNEE_C))
    design_cusum(options.get("arl0", DEFAULT_ARL0), shift_sigma=options.get("shift_sigma", 1.0),
                 side=options.get("side", "down"))
    monitored, failures = [], []
    for bridge in bridge_ids:
        try:
            monitored.append(monitor_bridge(records, bridge, **options))
        except IshmError as exc:
            log.info("bridge %s not analysed: %s", bridge, exc)
            failures.append((bridge, str(exc)))
    return tuple(monitored), tuple(failures)
