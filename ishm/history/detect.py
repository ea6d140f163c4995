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
on, minus that before it, Hz and % of f0, with its standard uncertainty: the answers' own errors and
the temperature model's, shared by all residuals, through :func:`change_size`) and the evidence
(campaigns after and before).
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
           "detect_change", "log_arl_siegmund", "SIDES", "DAYS_PER_YEAR", "ARL0_RANGE",
           "MAX_SHIFT_SIGMA"]

SIDES = ("down", "up", "both")
DAYS_PER_YEAR = 365.25
_SIEGMUND_SHIFT = 1.166
_LOG_FLOAT_MAX = math.log(1.7976931348623157e308)
#: The in-control ARL asked for must lie in this range (campaigns between false alarms).
ARL0_RANGE = (10.0, 1e6)
#: The largest shift to detect, σ of the residuals (beyond it a single campaign shows the change).
MAX_SHIFT_SIGMA = 6.0


def _log_g(x: float) -> float:
    """log(e^x - x - 1) for x != 0, without overflow for large x or cancellation for small |x|."""
    if x > 30.0:
        return x + math.log1p(-(x + 1.0) * math.exp(-x))
    if abs(x) < 1e-4:
        return math.log(0.5 * x * x * (1.0 + x / 3.0 + x * x / 12.0))
    return math.log(math.expm1(x) - x)


def log_arl_siegmund(h: float, k: float, mu: float = 0.0) -> float:
    """The natural log of :func:`arl_siegmund` (finite where the ARL itself exceeds the float range)."""
    delta, b = mu - k, h + _SIEGMUND_SHIFT
    if delta == 0.0:
        return 2.0 * math.log(b)
    return _log_g(-2.0 * delta * b) - math.log(2.0 * delta * delta)


def arl_siegmund(h: float, k: float, mu: float = 0.0) -> float:
    """Siegmund's approximation of a one-sided CUSUM's average run length (observations), N(mu, 1) data.

    ``math.inf`` where the ARL exceeds the float range (about 1.8e308).
    """
    log_arl = log_arl_siegmund(h, k, mu)
    return math.inf if log_arl > _LOG_FLOAT_MAX else math.exp(log_arl)


def arl_markov(h: float, k: float, mu: float = 0.0, *, n_states: int | None = None) -> float:
    """The same ARL by the Markov-chain approximation (Brook & Evans 1972), ``n_states`` states in [0, h).

    ``n_states`` None: one per 0.05 σ of h, at least 200 and at most 1000.
    """
    if n_states is None:
        n_states = int(min(1000, max(200, math.ceil(h / 0.05))))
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

    Parameters
    ----------
    arl0 : float
        Campaigns between false alarms while the bridge is unchanged, in :data:`ARL0_RANGE`.
    shift_sigma : float
        The shift to detect, σ of the residuals, in (0, :data:`MAX_SHIFT_SIGMA`].
    side : str
        One of :data:`SIDES`.

    Raises
    ------
    ParameterError
        For an ARL0 or a shift outside its range, an unknown side, or an ARL0 that no threshold h >= 0
        reaches with this shift (even h = 0 gives more campaigns between false alarms).
    """
    if side not in SIDES:
        raise ParameterError(f"side {side!r} must be one of {', '.join(SIDES)}")
    lo, hi = ARL0_RANGE
    if not (math.isfinite(arl0) and lo <= arl0 <= hi):
        raise ParameterError(f"ARL0 {arl0:g} must be from {lo:g} to {hi:g} campaigns between false alarms")
    if not (math.isfinite(shift_sigma) and 0 < shift_sigma <= MAX_SHIFT_SIGMA):
        raise ParameterError(f"the shift to detect {shift_sigma:g} must be a positive number of σ, at most "
                             f"{MAX_SHIFT_SIGMA:g}")
    k = shift_sigma / 2.0
    per_side = 2.0 * arl0 if side == "both" else arl0
    h = _threshold(k, per_side, shift_sigma)
    both = (lambda f: 1.0 / (2.0 / f(h, k))) if side == "both" else (lambda f: f(h, k))
    return CusumDesign(k, h, side, float(arl0), float(both(arl_markov)), float(shift_sigma),
                       float(arl_siegmund(h, k, mu=shift_sigma)))


def _threshold(k: float, arl: float, shift_sigma: float) -> float:
    """The h (σ) whose one-sided in-control ARL (Siegmund) is ``arl``; the ARL grows with h without bound."""
    target = math.log(arl)

    def gap(h):
        return log_arl_siegmund(h, k) - target

    if gap(0.0) >= 0.0:
        raise ParameterError(f"no CUSUM threshold reaches an ARL0 of {arl:g} campaigns per side with a "
                             f"{shift_sigma:g}σ shift: even h = 0 gives {arl_siegmund(0.0, k):.0f}; ask for a "
                             "larger --arl0 or a smaller --shift")
    top = 1.0
    while gap(top) < 0.0:
        top *= 2.0
    return float(brentq(gap, 0.0, top, xtol=1e-10, rtol=1e-12))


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


def _weights(u: np.ndarray) -> np.ndarray:
    """Inverse-variance weights normalised to sum 1."""
    w = 1.0 / u**2
    return w / np.sum(w)


def change_size(residuals, start: int) -> tuple:
    """The weighted mean residual from campaign ``start`` on minus that before it, and its standard
    uncertainty, Hz.  The answers' own errors are independent; the temperature model's is shared, so
    it enters once, through the difference of the two groups' mean design rows (before ``start`` = 0,
    the size is against the model itself)."""
    if not 0 <= start < len(residuals):
        raise ParameterError(f"a change's start must be one of the {len(residuals)} campaigns (0 to "
                             f"{len(residuals) - 1}), not {start}")
    r, u, own = residuals.r_hz, residuals.u_hz, residuals.own_u_hz
    w_after = _weights(u[start:])
    size, var = float(w_after @ r[start:]), float(np.sum(w_after**2 * own[start:]**2))
    rows = None if residuals.model_rows is None else w_after @ residuals.model_rows[start:]
    if start > 0:
        w_before = _weights(u[:start])
        size -= float(w_before @ r[:start])
        var += float(np.sum(w_before**2 * own[:start]**2))
        if rows is not None:
            rows = rows - w_before @ residuals.model_rows[:start]
    if rows is not None:
        var += float(rows @ residuals.model_covariance @ rows)
    return size, math.sqrt(var)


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
        size, size_u = change_size(residuals, start)
        alerts.append(Alert(residuals.bridge_id, direction, residuals.times_utc[i], i, residuals.times_utc[start],
                            start, size, size_u, size / f0_hz, size_u / f0_hz, len(residuals) - start, start,
                            float(stat[i])))
    return Detection(residuals.bridge_id, design, lower, upper, tuple(alerts), len(residuals))
