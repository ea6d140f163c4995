"""A bridge's frequency history as a figure (matplotlib is imported here only, when a figure is drawn)."""

from __future__ import annotations

import numpy as np

from ishm.history.record import refers_label

__all__ = ["plot_history"]


def plot_history(records, *, bridge_id: str, compensation=None, detection=None):
    """Frequency against time with its 2σ interval, refusals marked, the temperature beside it.

    Parameters
    ----------
    records : sequence of HistoryRecord
        The bridge's records (others are left out), temperatures attached where known.
    bridge_id : str
    compensation : Compensation or None
        Draws the temperature model's prediction at each campaign.
    detection : Detection or None
        Marks the alerts' start and alarm.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    mine = sorted((r for r in records if r.bridge_id == bridge_id), key=lambda r: r.start_utc)
    fig = Figure(figsize=(10, 6), layout="constrained")
    ax, ax_t = fig.subplots(2, 1, sharex=True, height_ratios=(3, 1))
    answered = [r for r in mine if r.answered]
    refused = [r for r in mine if not r.answered]
    if answered:
        t = [r.mid_utc for r in answered]
        f = np.array([r.frequency_hz for r in answered])
        u = np.array([r.uncertainty_hz for r in answered])
        ax.errorbar(t, f, yerr=2 * u, fmt="o", ms=3, lw=0.8, label=f"answer ± 2σ ({refers_label(answered[0].refers_to)})")
    if refused:
        level = min((r.frequency_hz for r in answered), default=0.0)
        ax.plot([r.mid_utc for r in refused], [level] * len(refused), "x", color="tab:red",
                label=f"refused ({len(refused)})")
    if compensation is not None:
        with_t = [r for r in answered if r.temperature_c is not None]
        if with_t:
            pred, _ = compensation.predict([r.temperature_c for r in with_t])
            ax.plot([r.mid_utc for r in with_t], pred, "-", color="tab:green", lw=1,
                    label="temperature model")
        ax.axvspan(*compensation.reference, color="0.9", label="reference period")
    for alert in () if detection is None else detection.alerts:
        ax.axvline(alert.start_utc, color="tab:orange", ls="--", label=f"change starts ({alert.direction})")
        ax.axvline(alert.alarm_utc, color="tab:red", ls=":", label="alarm")
    ax.set_ylabel("frequency, Hz")
    ax.set_title(f"bridge {bridge_id}: {len(answered)} answers, {len(refused)} refusals")
    ax.legend(loc="best", fontsize=8)
    temps = [(r.mid_utc, r.temperature_c) for r in mine if r.temperature_c is not None]
    if temps:
        ax_t.plot([p[0] for p in temps], [p[1] for p in temps], ".", ms=3, color="tab:purple")
        ax_t.axhline(0.0, color="0.6", lw=0.8)
    else:
        ax_t.text(0.5, 0.5, "no temperatures", transform=ax_t.transAxes, ha="center", va="center")
    ax_t.set_ylabel("temperature, °C")
    ax_t.set_xlabel("time (UTC)")
    return fig
