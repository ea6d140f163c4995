r"""Change detection on a bridge's standardised residuals: a CUSUM with a stated false-alarm rate.

On the standardised residuals z_t (N(0, 1) while the bridge behaves as in its reference period,
:mod:`ishm.history.compensate`) the lower and upper CUSUMs are

.. math::

    S^-_t = \max(0, S^-_{t-1} - z_t - k), \qquad S^+_t = \max(0, S^+_{t-1} + z_t - k),

and an alarm is raised when one exceeds h.  The reference k is half the shift to detect (in units of
the residuals' standard deviation, default 1σ → k = 0.5).  h is chosen so that the in-control average
run length (ARL0, campaigns between false alarms) is the one asked for, by Siegmund's approximation
for a one-sided CUSUM of N(μ, 1) observations,

.. math::

    \mathrm{ARL} \approx \frac{e^{-2 \Delta b} + 2 \Delta b - 1}{2 \Delta^2}, \quad \Delta = \mu - k,
    \; b = h + 1.166,

(b² when Δ = 0); both sides together (``side="both"``) share the ARL0, each getting twice it
(1/ARL = 1/ARL⁺ + 1/ARL⁻).  :func:`arl_markov` gives the same ARL by the Markov-chain
approximation of Brook and Evans (1972) as a check.  Damage lowers the frequency, so ``side="down"``
(the lower CUSUM alone) is the default.

An alert names the bridge and the campaign of the alarm, when the change started (the campaign after
the CUSUM's last zero before the alarm), its size (the weighted mean of the residuals from the start
on, minus that before it, Hz and % of f0, with its standard error) and the evidence (campaigns after
and before).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq
from scipy.stats import norm

from ishm.errors import ParameterError
from ishm.history.record import format_utc

__all__ = ["CusumDesign", "Alert", "Detection", "design_cusum", "arl_siegmund", "arl_markov", "cusum",
           "detect_change", "SIDES", "DAYS_PER_YEAR"]

SIDES = ("down", "up", "both")
DAYS_PER_YEAR = 365.25
_SIEGMUND_SHIFT = 1.166


def arl_siegmund(h: float, k: float, mu: float = 0.0) -> float:
    """Siegmund's approximation of a one-sided CUSUM's average run length (observations), N(mu, 1) data."""
    delta, b = mu - k, h + _SIEGMUND_SHIFT
    if abs(delta) < 1e-9:
        return b * b
    return (math.exp(-2.0 * delta * b) + 2.0 * delta * b - 1.0) / (2.0 * delta * delta)


def arl_markov(h: float, k: float, mu: float = 0.0, *, n_states: int = 200) -> float:
    """The same ARL by the Markov-chain approximation (Brook & Evans 1972), ``n_states`` states in [0, h)."""
    w = 2.0 * h / (2 * n_states - 1)
    levels = np.arange(n_states) * w
    upper = (np.arange(n_states) + 0.5) * w
    # from level i, S' = max(0, S + z - k) with z ~ N(mu, 1): S' lands in state j when (j±½)w bounds it
    cdf = norm.cdf(upper[None, :] - levels[:, None] + k - mu)
    r = np.diff(np.concatenate([np.zeros((n_states, 1)), cdf], axis=1), axis=1)
    arl = np.linalg.solve(np.eye(n_states) - r, np.ones(n_states))
    return float(arl[0])


@dataclass(frozen=True)
class CusumDesign:
    """A CUSUM's reference ``k`` and threshold ``h`` (in σ of the residuals) for the ARL0 asked for."""

    k: float
    h: float
    side: str
    arl0: float
    arl0_markov: float
    shift_sigma: float
    arl_at_shift: float

    def false_alarm_text(self, campaigns_per_year: float | None = None) -> str:
        """The expected false-alarm rate, per campaign and (given the campaigns per year) per year."""
        text = (f"one false alarm per {self.arl0:.0f} campaigns expected while the bridge is unchanged "
                f"(ARL0 by Siegmund's approximation; {self.arl0_markov:.0f} by the Markov-chain approximation)")
        if campaigns_per_year:
            text += (f"; at {campaigns_per_year:.0f} campaigns a year, one per {self.arl0 / campaigns_per_year:.1f} "
                     "years")
        return text

    def summary(self) -> str:
        sides = {"down": "lower (a frequency drop)", "up": "upper (a rise)", "both": "two-sided"}[self.side]
        return (f"CUSUM {sides}: k = {self.k:.3f}, h = {self.h:.3f} (σ of the residuals); a "
                f"{self.shift_sigma:g}σ shift is flagged after {self.arl_at_shift:.1f} campaigns on average")


def design_cusum(arl0: float, *, shift_sigma: float = 1.0, side: str = "down") -> CusumDesign:
    """The CUSUM (k = shift/2, h from Siegmund's approximation) whose in-control ARL is ``arl0`` campaigns.

    Raises
    ------
    ParameterError
        For an ARL0 below 10 campaigns, a shift that is not positive, or an unknown side.
    """
    if side not in SIDES:
        raise ParameterError(f"side {side!r} must be one of {', '.join(SIDES)}")
    if not (math.isfinite(arl0) and arl0 >= 10):
        raise ParameterError(f"ARL0 {arl0:g} must be at least 10 campaigns between false alarms")
    if not (math.isfinite(shift_sigma) and shift_sigma > 0):
        raise ParameterError(f"the shift to detect {shift_sigma:g} must be a positive number of σ")
    k = shift_sigma / 2.0
    per_side = 2.0 * arl0 if side == "both" else arl0
    h = brentq(lambda h: arl_siegmund(h, k) - per_side, 1e-6, 100.0)
    both = (lambda f: 1.0 / (2.0 / f(h, k))) if side == "both" else (lambda f: f(h, k))
    return CusumDesign(k, h, side, float(arl0), float(both(arl_markov)), float(shift_sigma),
                       float(arl_siegmund(h, k, mu=shift_sigma)))


def cusum(z, k: float) -> tuple:
    """The lower and upper CUSUMs (S⁻, S⁺) of ``z`` with reference ``k``, as arrays."""
    lo, up = np.zeros(len(z)), np.zeros(len(z))
    s_lo = s_up = 0.0
    for i, v in enumerate(np.asarray(z, float)):
        s_lo, s_up = max(0.0, s_lo - v - k), max(0.0, s_up + v - k)
        lo[i], up[i] = s_lo, s_up
    return lo, up


@dataclass(frozen=True)
class Alert:
    """A detected change: where, when it started, its size (Hz and relative to f0, ± 1σ) and the evidence."""

    bridge_id: str
    direction: str
    alarm_utc: object
    alarm_index: int
    start_utc: object
    start_index: int
    size_hz: float
    size_uncertainty_hz: float
    size_rel: float
    size_rel_uncertainty: float
    n_after: int
    n_before: int
    statistic: float

    def describe(self) -> str:
        return (f"ALERT bridge {self.bridge_id}: frequency {self.direction} detected at the campaign of "
                f"{format_utc(self.alarm_utc)[:16]} (CUSUM {self.statistic:.2f}); the change started with the "
                f"campaign of {format_utc(self.start_utc)[:16]}; size {self.size_hz:+.4f} ± "
                f"{self.size_uncertainty_hz:.4f} Hz ({100 * self.size_rel:+.2f} ± {100 * self.size_rel_uncertainty:.2f} "
                f"% of f0, 1σ), from {self.n_after} campaign(s) since the start against {self.n_before} before")

    def to_dict(self) -> dict:
        return {"bridge_id": self.bridge_id, "direction": self.direction, "alarm_utc": format_utc(self.alarm_utc),
                "start_utc": format_utc(self.start_utc), "alarm_index": self.alarm_index,
                "start_index": self.start_index, "size_hz": self.size_hz,
                "size_uncertainty_hz": self.size_uncertainty_hz, "size_rel": self.size_rel,
                "size_rel_uncertainty": self.size_rel_uncertainty, "n_after": self.n_after,
                "n_before": self.n_before, "cusum": self.statistic}


@dataclass(frozen=True)
class Detection:
    """The CUSUM run over one bridge's residuals: its design, the statistics and the alerts (empty: none)."""

    bridge_id: str
    design: CusumDesign
    lower: np.ndarray
    upper: np.ndarray
    alerts: tuple
    n: int


def _alarm(stat: np.ndarray, h: float):
    above = np.nonzero(stat > h)[0]
    return None if above.size == 0 else int(above[0])


def _weighted_mean(r, u):
    w = 1.0 / u**2
    return float(np.sum(w * r) / np.sum(w)), float(1.0 / math.sqrt(np.sum(w)))


def detect_change(residuals, design: CusumDesign, *, f0_hz: float) -> Detection:
    """Run ``design``'s CUSUM over ``residuals`` (:class:`ishm.history.Residuals`); an alert per side that alarms.

    ``f0_hz`` (the model's frequency at T0) turns the size into a relative change.
    """
    lower, upper = cusum(residuals.z, design.k)
    alerts = []
    for direction, stat, wanted in (("drop", lower, ("down", "both")), ("rise", upper, ("up", "both"))):
        if design.side not in wanted:
            continue
        i = _alarm(stat, design.h)
        if i is None:
            continue
        zeros = np.nonzero(stat[: i + 1] == 0.0)[0]
        start = 0 if zeros.size == 0 else int(zeros[-1]) + 1
        r, u = residuals.r_hz, residuals.u_hz
        after, u_after = _weighted_mean(r[start:], u[start:])
        if start > 0:
            before, u_before = _weighted_mean(r[:start], u[:start])
        else:
            before, u_before = 0.0, 0.0              # no campaign before: against the model itself
        size, size_u = after - before, math.hypot(u_after, u_before)
        alerts.append(Alert(residuals.bridge_id, direction, residuals.times_utc[i], i, residuals.times_utc[start],
                            start, size, size_u, size / f0_hz, size_u / f0_hz, len(r) - start, start,
                            float(stat[i])))
    return Detection(residuals.bridge_id, design, lower, upper, tuple(alerts), len(residuals))
