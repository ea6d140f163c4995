r"""Environmental compensation: a bridge's frequency against temperature, fitted on a reference period.

The model, for an answer f (Hz) at temperature T (°C), is bilinear with a knee at T_k (0 °C by default,
or fitted), below which frozen ballast and bearings stiffen the bridge at another rate:

.. math::

    f(T) = f_0 \, [1 + \alpha (T - T_0) + (\beta - \alpha) \min(T - T_k, 0)],

with f_0 the frequency at the reference temperature T_0 (≥ T_k), α the relative slope above the knee and
β below it (per °C).  Written as f = a + b (T - T_0) + c min(T - T_k, 0) it is linear in (a, b, c): f_0 = a,
α = b/a, β = (b + c)/a.  Each answer's variance is its own uncertainty squared plus an extra scatter τ²
shared by all (answers scatter more than their stated uncertainty when the model leaves something out:
wind, traffic, humidity): the fit is weighted least squares with weights 1/(σ_i² + τ²), τ the restricted
maximum-likelihood (REML) estimate.  The coefficients' uncertainties are from the covariance
(XᵀV⁻¹X)⁻¹, propagated to f_0, α and β to first order.  A fitted knee is the maximum-likelihood one over a
0.1 °C grid, with the 1σ interval where −2 log L rises by 1.

Every answered record with a temperature gets a residual r = f − f̂(T) (Hz) with its variance
σ² + τ² + x C xᵀ (the answer's, the extra scatter and the model's own), and the standardised residual
z = r / sqrt(variance), which is N(0, 1) while the bridge behaves as in the reference period.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar

from ishm.errors import ParameterError
from ishm.history.record import format_utc, parse_utc, refers_label
from ishm.messages import plain

__all__ = ["Compensation", "Residuals", "fit_compensation", "check_temperatures", "DEFAULT_T0_C", "DEFAULT_KNEE_C"]

DEFAULT_T0_C = 10.0
DEFAULT_KNEE_C = 0.0
#: Fewest reference answers below the knee for the freezing branch to be fitted.
MIN_BELOW_KNEE = 3
#: Fewest reference answers for a fit at all.
MIN_REFERENCE = 6
_KNEE_RANGE_C = (-5.0, 5.0)


@dataclass(frozen=True)
class Residuals:
    """Compensated residuals of one bridge in time order: ``r_hz`` ± ``u_hz`` (1σ) and ``z`` = r/u.

    ``u_hz`` holds each answer's own uncertainty, the extra scatter τ and the temperature model's
    uncertainty at its temperature.  The model's part is one error shared by every residual:
    ``model_rows`` (the model's design row at each temperature) and ``model_covariance`` (of its
    coefficients, Hz²) carry it, so that an average over residuals does not average it away.
    """

    bridge_id: str
    times_utc: tuple
    record_ids: tuple
    temperature_c: np.ndarray
    frequency_hz: np.ndarray
    predicted_hz: np.ndarray
    r_hz: np.ndarray
    u_hz: np.ndarray
    z: np.ndarray
    skipped: tuple = ()
    model_rows: np.ndarray | None = None
    model_covariance: np.ndarray | None = None

    def __len__(self):
        return len(self.times_utc)

    @property
    def own_u_hz(self) -> np.ndarray:
        """Each residual's uncertainty without the model's shared part (answer and τ), Hz (1σ)."""
        if self.model_rows is None:
            return self.u_hz
        shared = np.einsum("ij,jk,ik->i", self.model_rows, self.model_covariance, self.model_rows)
        return np.sqrt(np.maximum(self.u_hz**2 - shared, 0.0))


@dataclass(frozen=True)
class Compensation:
    """A fitted temperature model of one bridge's frequency (see the module's docstring for the model).

    ``coefficients`` maps ``f0_hz``, ``alpha_per_c``, ``beta_per_c`` (None: no freezing branch fitted)
    and ``knee_c`` to ``(value, standard uncertainty)``; ``tau_hz`` is the extra scatter (Hz, 1σ).
    """

    bridge_id: str
    refers_to: str
    t0_c: float
    knee_c: float
    knee_fitted: bool
    knee_uncertainty_c: float | None
    theta: np.ndarray = field(repr=False)
    covariance: np.ndarray = field(repr=False)
    tau_hz: float = 0.0
    freezing: bool = True
    n_reference: int = 0
    n_below_knee: int = 0
    reference: tuple = ()
    notes: tuple = ()

    def _design(self, t_c) -> np.ndarray:
        return _design(np.asarray(t_c, float), self.t0_c, self.knee_c, self.freezing)

    def predict(self, t_c) -> tuple:
        """The model's frequency at ``t_c`` (°C) and its standard uncertainty (Hz), as arrays."""
        x = self._design(np.atleast_1d(t_c))
        return x @ self.theta, np.sqrt(np.einsum("ij,jk,ik->i", x, self.covariance, x))

    @property
    def coefficients(self) -> dict:
        a, b = self.theta[0], self.theta[1]
        c = self.theta[2] if self.freezing else None
        ga = np.array([-b / a**2, 1.0 / a] + ([0.0] if self.freezing else []))
        out = {"f0_hz": (float(a), float(math.sqrt(self.covariance[0, 0]))),
               "alpha_per_c": (float(b / a), float(math.sqrt(ga @ self.covariance @ ga)))}
        if self.freezing:
            gb = np.array([-(b + c) / a**2, 1.0 / a, 1.0 / a])
            out["beta_per_c"] = (float((b + c) / a), float(math.sqrt(gb @ self.covariance @ gb)))
        else:
            out["beta_per_c"] = (None, None)
        out["knee_c"] = (self.knee_c, self.knee_uncertainty_c if self.knee_fitted else 0.0)
        return out

    def residuals(self, records) -> Residuals:
        """The residuals of this bridge's answered records with a temperature (others listed in ``skipped``)."""
        keep, skipped = [], []
        for r in sorted(records, key=lambda r: r.start_utc):
            if r.bridge_id != self.bridge_id:
                continue
            why = _unusable(r, self.refers_to)
            if why:
                skipped.append(f"{format_utc(r.start_utc)}: {why}")
            else:
                keep.append(r)
        t = np.array([r.temperature_c for r in keep], float)
        f = np.array([r.frequency_hz for r in keep], float)
        s = np.array([r.uncertainty_hz for r in keep], float)
        pred, u_model = self.predict(t) if keep else (np.empty(0), np.empty(0))
        u = np.sqrt(s**2 + self.tau_hz**2 + u_model**2)
        rows = self._design(t) if keep else np.empty((0, self.theta.size))
        return Residuals(self.bridge_id, tuple(r.mid_utc for r in keep), tuple(r.record_id for r in keep), t, f,
                         pred, f - pred, u, (f - pred) / u, tuple(skipped), model_rows=rows,
                         model_covariance=self.covariance)

    def summary(self) -> str:
        co = self.coefficients
        f0, alpha, beta = co["f0_hz"], co["alpha_per_c"], co["beta_per_c"]
        lines = [f"bridge {self.bridge_id}: temperature model of the {refers_label(self.refers_to)} frequency on "
                 f"{self.n_reference} reference answers ({self.n_below_knee} below the knee), "
                 f"{format_utc(self.reference[0])[:10]} to {format_utc(self.reference[1])[:10]}",
                 f"  f0 = {f0[0]:.4f} ± {f0[1]:.4f} Hz at T0 = {self.t0_c:g} °C",
                 f"  alpha = {100 * alpha[0]:+.3f} ± {100 * alpha[1]:.3f} %/°C above the knee"]
        if beta[0] is None:
            lines.append("  beta: not fitted (too few reference answers below the knee); the linear model is used "
                         "at every temperature")
        else:
            lines.append(f"  beta = {100 * beta[0]:+.3f} ± {100 * beta[1]:.3f} %/°C below the knee")
        lines.append(f"  knee at {self.knee_c:.1f} °C (fitted, ± {self.knee_uncertainty_c:.1f} °C)" if self.knee_fitted
                     else f"  knee at {self.knee_c:g} °C (given)")
        lines.append(f"  extra scatter tau = {self.tau_hz:.4f} Hz (1σ, beyond the answers' own uncertainty)")
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)

    def to_dict(self) -> dict:
        co = self.coefficients
        return {"bridge_id": self.bridge_id, "refers_to": self.refers_to, "t0_c": self.t0_c,
                "reference_utc": [format_utc(t) for t in self.reference], "n_reference": self.n_reference,
                "n_below_knee": self.n_below_knee, "knee_fitted": self.knee_fitted,
                **{k: {"value": v[0], "uncertainty": v[1]} for k, v in co.items()},
                "tau_hz": self.tau_hz, "notes": list(self.notes)}


def _design(t_c: np.ndarray, t0_c: float, knee_c: float, freezing: bool) -> np.ndarray:
    cols = [np.ones_like(t_c), t_c - t0_c]
    if freezing:
        cols.append(np.minimum(t_c - knee_c, 0.0))
    return np.column_stack(cols)


def _unusable(r, refers_to: str) -> str | None:
    if not r.answered:
        return "refused"
    if r.temperature_c is None:
        return "no temperature"
    if r.refers_to != refers_to:
        return f"refers to the {refers_label(r.refers_to)} frequency, the model to the {refers_label(refers_to)}"
    return None


def _wls(x, y, s2, tau):
    """θ, its covariance and −2 log L (ML and REML) of the weighted fit with extra scatter ``tau`` (Hz)."""
    v = s2 + tau**2
    w = 1.0 / v
    xtw = x.T * w
    info = xtw @ x
    cov = np.linalg.inv(info)
    theta = cov @ (xtw @ y)
    r = y - x @ theta
    ml = float(np.sum(np.log(v)) + np.sum(w * r**2))
    reml = ml + float(np.linalg.slogdet(info)[1])
    return theta, cov, ml, reml


def _fit_tau(x, y, s2) -> float:
    """The REML extra scatter τ (Hz) of the weighted fit (0 when the answers scatter no more than stated)."""
    top = max(float(np.std(y)), float(np.sqrt(np.max(s2)))) * 3.0 + 1e-12
    best = minimize_scalar(lambda t: _wls(x, y, s2, t)[3], bounds=(0.0, top), method="bounded",
                           options={"xatol": top * 1e-6})
    tau = float(best.x)
    return 0.0 if _wls(x, y, s2, 0.0)[3] <= _wls(x, y, s2, tau)[3] else tau


def _fit_knee(t, y, s2, t0_c) -> tuple:
    """The maximum-likelihood knee (°C) over a 0.1 °C grid, and its 1σ half-interval (Δ(−2 log L) = 1)."""
    lo, hi = max(_KNEE_RANGE_C[0], float(np.min(t))), min(_KNEE_RANGE_C[1], float(np.max(t)), t0_c)
    grid = np.arange(math.ceil(lo * 10 - 1e-9), math.floor(hi * 10 + 1e-9) + 1) / 10.0      # whole tenths of a °C
    scores = []
    for k in grid:
        x = _design(t, t0_c, k, True)
        if np.sum(t < k) < MIN_BELOW_KNEE:
            scores.append(np.inf)
            continue
        scores.append(_wls(x, y, s2, _fit_tau(x, y, s2))[2])
    scores = np.array(scores)
    if not np.any(np.isfinite(scores)):
        raise ParameterError(f"the knee cannot be fitted: fewer than {MIN_BELOW_KNEE} reference answers below any "
                             f"knee in {lo:g}..{hi:g} °C; give --knee (°C)")
    i = int(np.argmin(scores))
    inside = grid[scores <= scores[i] + 1.0]
    return float(grid[i]), float(max(inside.max() - grid[i], grid[i] - inside.min(), 0.05))


def check_temperatures(t0_c, knee_c) -> None:
    """Refuse (ParameterError) a T0 (°C) or knee (°C, or ``"fit"``) that is not a finite number."""
    for name, value in (("T0", t0_c), ("the knee", knee_c)):
        if name == "the knee" and value == "fit":
            continue
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
            raise ParameterError(f"{name} {plain(value)} must be a finite temperature, °C"
                                 + (" (or 'fit')" if name == "the knee" else ""))


def fit_compensation(records, bridge_id: str, reference, *, t0_c: float = DEFAULT_T0_C,
                     knee_c: float | str = DEFAULT_KNEE_C) -> Compensation:
    """Fit the temperature model of ``bridge_id`` on its answers in the ``reference`` period.

    Parameters
    ----------
    records : iterable of HistoryRecord
        With temperatures (°C) attached (:func:`ishm.history.attach_temperatures`).
    bridge_id : str
    reference : (start, end)
        The reference period (UTC, ISO 8601 or datetimes): campaigns starting in it, ends included (a
        date-only end is the end of that day).
    t0_c : float
        Reference temperature T0, °C (f0 is the frequency there); at or above the knee.
    knee_c : float or "fit"
        The knee of the freezing branch, °C, or ``"fit"`` to fit it (maximum likelihood in -5..5 °C).

    Raises
    ------
    ParameterError
        Too few reference answers with temperatures, a bad period, T0 below the knee, a T0 or knee
        that is not a finite number.
    """
    start = parse_utc(reference[0], what="reference start")
    end = parse_utc(reference[1], what="reference end", end_of_day=True)
    check_temperatures(t0_c, knee_c)
    if end <= start:
        raise ParameterError(f"the reference period {format_utc(start)} .. {format_utc(end)} must end after it starts")
    mine = [r for r in records if r.bridge_id == bridge_id and start <= r.start_utc <= end]
    answered = [r for r in mine if r.answered and r.temperature_c is not None]
    notes = []
    if not answered:
        raise ParameterError(f"bridge {bridge_id}: no answered campaign with a temperature in the reference period "
                             f"{format_utc(start)[:10]} .. {format_utc(end)[:10]} ({len(mine)} campaign(s) in it)")
    kinds = sorted({r.refers_to for r in answered}, key=lambda k: -sum(r.refers_to == k for r in answered))
    refers_to = kinds[0]
    used = [r for r in answered if r.refers_to == refers_to]
    left = len(mine) - len(used)
    if left:
        notes.append(f"{left} reference campaign(s) left out: refused, without a temperature, or of the other frequency")
    if len(used) < MIN_REFERENCE:
        raise ParameterError(f"bridge {bridge_id}: {len(used)} usable reference answer(s); the temperature model "
                             f"needs at least {MIN_REFERENCE}: widen the reference period")
    t = np.array([r.temperature_c for r in used], float)
    y = np.array([r.frequency_hz for r in used], float)
    s2 = np.array([r.uncertainty_hz for r in used], float) ** 2
    knee_fitted, knee_u = knee_c == "fit", None
    if knee_fitted:
        knee_c, knee_u = _fit_knee(t, y, s2, t0_c)
    knee_c = float(knee_c)
    if t0_c < knee_c:
        raise ParameterError(f"T0 {t0_c:g} °C must be at or above the knee {knee_c:g} °C")
    n_below = int(np.sum(t < knee_c))
    if len(used) - n_below < MIN_BELOW_KNEE:
        raise ParameterError(f"bridge {bridge_id}: {len(used) - n_below} reference answer(s) at or above the knee "
                             f"{knee_c:g} °C (at least {MIN_BELOW_KNEE} are needed to fit alpha): widen the reference "
                             "period into warmer weather")
    if float(np.ptp(t)) < 1.0:
        raise ParameterError(f"bridge {bridge_id}: the reference temperatures span {float(np.ptp(t)):.1f} °C; the "
                             "slope needs a period over a wider range of temperatures")
    freezing = n_below >= MIN_BELOW_KNEE
    if not freezing:
        notes.append(f"only {n_below} reference answer(s) below the knee {knee_c:g} °C (fewer than {MIN_BELOW_KNEE}): "
                     "no freezing branch; answers below the knee are compensated by the linear model")
    x = _design(t, t0_c, knee_c, freezing)
    tau = _fit_tau(x, y, s2)
    theta, cov, _, _ = _wls(x, y, s2, tau)
    return Compensation(bridge_id, refers_to, float(t0_c), knee_c, knee_fitted, knee_u, theta, cov, tau, freezing,
                        len(used), n_below, (start, end), tuple(notes))
