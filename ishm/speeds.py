"""Resonance and cancellation speeds of a train crossing a bridge.

Two families of characteristic speeds govern how strongly a bridge mode with
natural frequency ``n_1`` (Hz) is excited by a train, and hence how clearly
it is imprinted on the accelerations measured on the train's bogies:

Resonance speeds (regularly spaced axle groups)
    Axle groups (bogies, coaches) at a regular spacing ``s`` pass a point at
    the frequency ``v / s``.  When an integer multiple of that frequency
    equals ``n_1`` the free vibrations left by successive loads add up::

        v_crit,i = s * n_1 / i                 [m/s],   i = 1, 2, 3, ...
                 = 3.6 * s * n_1 / i           [km/h]

    (Reiterer et al. 2023, Eq. 5; Guo et al. 2012, Eq. 15, ``V = 3.6 f d / i``.)
    Lower orders ``i`` give stronger resonance.

Cancellation speeds (single load, span ``L``)
    A single constant load crossing a simply supported span at speed ``v``
    leaves the first mode in free vibration with an amplitude that vanishes
    when the crossing time ``L / v`` is an odd number of half natural
    periods beyond the first, i.e.::

        v_canc,i = 2 * L * n_1 / (2 i + 1)     [m/s],   i = 1, 2, 3, ...

    At these speeds each load leaves no free vibration behind, so no
    resonance can build up whatever the axle spacing.

    **Numbering.**  Reiterer et al. (2023) print their Eq. 6 as
    ``2 L n_1 / (2 i - 1)`` but label their figures with the ``(2 i + 1)``
    numbering (``v_canc,3 ~ 154.8 km/h`` and ``v_canc,4 ~ 120.4 km/h`` for
    ``L = 33.3 m``, ``n_1 = 4.52 Hz``).  The ``(2 i - 1)`` term at ``i = 1``,
    ``2 L n_1``, is the speed at which the load's crossing frequency
    ``v / (2 L)`` equals ``n_1`` -- the critical speed of a single load, where
    the free vibration does *not* vanish (it is ``pi / 2`` times the static
    deflection, see :func:`single_load_residual_ratio`).  This module uses
    the ``(2 i + 1)`` numbering with ``i >= 1`` throughout, matching the
    paper's figures.

Derivation of the single-load residual
    With mode shape ``sin(pi x / L)``, modal force ``F sin(Omega t)``,
    ``Omega = pi v / L``, ``omega = 2 pi n_1`` and no damping, the modal
    coordinate obeys ``q'' + omega^2 q = F sin(Omega t)`` for
    ``0 <= t <= T = L / v``.  From rest,
    ``q = F / (omega^2 - Omega^2) * (sin(Omega t) - (Omega / omega) sin(omega t))``.
    At exit ``Omega T = pi`` so::

        q(T)  = -F Omega / (omega (omega^2 - Omega^2)) * sin(omega T)
        q'(T) = -F Omega / (omega^2 - Omega^2) * (1 + cos(omega T))

    and the free-vibration amplitude ``sqrt(q^2 + (q' / omega)^2)`` is::

        A = 2 F Omega |cos(omega T / 2)| / (omega |omega^2 - Omega^2|)

    With the speed parameter ``K = Omega / omega = v / (2 L n_1)`` and the
    static modal deflection ``F / omega^2``::

        A / (F / omega^2) = 2 K |cos(pi / (2 K))| / |1 - K^2|
                          = pi |sinc((K - 1) / (2 K))| / (1 + K)

    (numpy's normalised ``sinc``), finite everywhere (``pi / 2`` at
    ``K = 1``) and zero exactly when ``K = 1 / (2 i + 1)``, ``i >= 1``.

References
----------
Reiterer, M., et al. (2023), drive-by bridge frequency identification,
Eqs. 5-6.  Guo, W. W., et al. (2012), Eq. 15.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ishm.errors import ParameterError
from ishm.messages import plain

__all__ = [
    "CANCELLATION_NUMBERING",
    "CriticalSpeed",
    "RunSpeedAssessment",
    "SpeedRange",
    "SpeedReport",
    "cancellation_speeds",
    "resonance_speeds",
    "single_load_residual_ratio",
    "speed_report",
]

#: km/h per m/s.
KMH_PER_M_S = 3.6
#: Orders computed when ``orders`` is not given.
DEFAULT_MAX_ORDER = 10
#: Human-readable statement of the cancellation-speed numbering used here.
CANCELLATION_NUMBERING = "2L n1/(2i+1), i>=1"


# ---------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------
def _positive(value: Any, name: str, unit: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}={plain(value)} must be a finite number > 0 ({unit})") from None
    if isinstance(value, (bool, np.bool_)) or not math.isfinite(v) or v <= 0.0:
        raise ParameterError(f"{name}={plain(value)} must be a finite number > 0 ({unit})")
    return v


def _orders(orders: Any, name: str = "orders") -> tuple[int, ...]:
    """Normalise ``orders``: None -> 1..DEFAULT_MAX_ORDER, int n -> 1..n, iterable -> sorted set."""
    msg = f"{name}={plain(orders)} must be None, a positive integer n (orders 1..n) or an iterable of integers >= 1"
    if orders is None:
        return tuple(range(1, DEFAULT_MAX_ORDER + 1))
    if isinstance(orders, (bool, np.bool_)):
        raise ParameterError(msg)
    if isinstance(orders, (int, np.integer)):
        if orders < 1:
            raise ParameterError(msg)
        return tuple(range(1, int(orders) + 1))
    if isinstance(orders, (str, bytes)) or not isinstance(orders, Iterable):
        raise ParameterError(msg)
    out = []
    for o in orders:
        if isinstance(o, (bool, np.bool_)) or not isinstance(o, (int, np.integer)) or o < 1:
            raise ParameterError(msg)
        out.append(int(o))
    if not out:
        raise ParameterError(msg)
    return tuple(sorted(set(out)))


def _max_speed(max_speed_kmh: Any) -> float:
    if max_speed_kmh is None:
        return math.inf
    return _positive(max_speed_kmh, "max_speed_kmh", "km/h")


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class CriticalSpeed:
    """One characteristic speed.

    Attributes
    ----------
    kind : {"resonance", "cancellation"}
        Family of the speed.
    order : int
        ``i`` in ``s n_1 / i`` (resonance) or ``2 L n_1 / (2 i + 1)``
        (cancellation), ``i >= 1``.
    speed_m_s : float
        Speed in m/s.
    speed_kmh : float
        Speed in km/h.
    """

    kind: str
    order: int
    speed_m_s: float
    speed_kmh: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "kind": self.kind,
            "order": self.order,
            "speed_m_s": self.speed_m_s,
            "speed_kmh": self.speed_kmh,
        }


def _make(kind: str, order: int, speed_m_s: float) -> CriticalSpeed:
    return CriticalSpeed(kind, order, float(speed_m_s), float(speed_m_s * KMH_PER_M_S))


# ---------------------------------------------------------------------------
# speeds
# ---------------------------------------------------------------------------
def resonance_speeds(
    frequency_hz: float,
    spacing_m: float,
    *,
    max_speed_kmh: float | None = None,
    orders: int | Iterable[int] | None = None,
) -> tuple[CriticalSpeed, ...]:
    """Resonance speeds ``v_crit,i = s n_1 / i`` of regularly spaced axle groups.

    Reiterer et al. (2023) Eq. 5; Guo et al. (2012) Eq. 15 give the same
    in km/h as ``V = 3.6 f d / i``.

    Parameters
    ----------
    frequency_hz : float
        Bridge natural frequency ``n_1`` in Hz (> 0).
    spacing_m : float
        Regular spacing ``s`` of the axle groups (e.g. coach length) in m (> 0).
    max_speed_kmh : float, optional
        Keep only speeds ``<= max_speed_kmh`` (> 0).
    orders : int or iterable of int, optional
        Orders ``i >= 1`` to compute: an int ``n`` means ``1..n``; default
        ``1..10``.

    Returns
    -------
    tuple of CriticalSpeed
        ``kind="resonance"``, sorted by increasing order (decreasing speed).

    Examples
    --------
    The reference bridge (n1 = 4.52 Hz) under coaches 17.5 m apart:

    >>> from ishm import resonance_speeds
    >>> [round(c.speed_kmh, 1) for c in resonance_speeds(4.52, 17.5, orders=3)]
    [284.8, 142.4, 94.9]
    """
    n1 = _positive(frequency_hz, "frequency_hz", "Hz")
    s = _positive(spacing_m, "spacing_m", "m")
    vmax = _max_speed(max_speed_kmh)
    out = (_make("resonance", i, s * n1 / i) for i in _orders(orders))
    return tuple(c for c in out if c.speed_kmh <= vmax)


def cancellation_speeds(
    frequency_hz: float,
    span_m: float,
    *,
    max_speed_kmh: float | None = None,
    orders: int | Iterable[int] | None = None,
) -> tuple[CriticalSpeed, ...]:
    """Cancellation speeds ``v_canc,i = 2 L n_1 / (2 i + 1)``, ``i >= 1``.

    At these speeds a single constant load crossing a simply supported,
    undamped span leaves no free vibration of mode 1 (see the module
    docstring for the derivation and :func:`single_load_residual_ratio`).

    Numbering: Reiterer et al. (2023) print Eq. 6 as ``2 L n_1 / (2 i - 1)``
    but label their figures with the ``(2 i + 1)`` numbering
    (``v_canc,3 ~ 154.8 km/h``, ``v_canc,4 ~ 120.4 km/h`` for ``L = 33.3 m``,
    ``n_1 = 4.52 Hz``).  The ``(2 i - 1)`` term at ``i = 1``, ``2 L n_1``,
    is the critical speed of a single load, where the free vibration does
    *not* vanish.  We print the ``(2 i + 1)`` numbering, ``i >= 1``.

    Parameters
    ----------
    frequency_hz : float
        Bridge natural frequency ``n_1`` in Hz (> 0).
    span_m : float
        Span length ``L`` in m (> 0).
    max_speed_kmh : float, optional
        Keep only speeds ``<= max_speed_kmh`` (> 0).
    orders : int or iterable of int, optional
        Orders ``i >= 1``: an int ``n`` means ``1..n``; default ``1..10``.

    Returns
    -------
    tuple of CriticalSpeed
        ``kind="cancellation"``, sorted by increasing order (decreasing speed).

    Examples
    --------
    The 33.3 m reference bridge: v_canc,3 and v_canc,4 of Reiterer et al.'s figures.

    >>> from ishm import cancellation_speeds
    >>> [round(c.speed_kmh, 1) for c in cancellation_speeds(4.52, 33.3, orders=4)]
    [361.2, 216.7, 154.8, 120.4]
    """
    n1 = _positive(frequency_hz, "frequency_hz", "Hz")
    length = _positive(span_m, "span_m", "m")
    vmax = _max_speed(max_speed_kmh)
    out = (_make("cancellation", i, 2.0 * length * n1 / (2 * i + 1)) for i in _orders(orders))
    return tuple(c for c in out if c.speed_kmh <= vmax)


def single_load_residual_ratio(
    speed_m_s: Any, frequency_hz: float, span_m: float
) -> float | np.ndarray:
    """Mode-1 free-vibration amplitude after one load crosses, over its static value.

    For a constant load crossing an undamped simply supported span ``L`` at
    speed ``v``, with ``K = v / (2 L n_1)`` (module docstring)::

        R(K) = 2 K |cos(pi / (2 K))| / |1 - K^2| = pi |sinc((K - 1) / (2 K))| / (1 + K)

    ``R = 0`` at the cancellation speeds ``K = 1 / (2 i + 1)``, ``R = pi / 2``
    at the single-load critical speed ``v = 2 L n_1`` (``K = 1``) and
    ``R -> 0`` like ``2 K`` for slow (quasi-static) crossings.

    Parameters
    ----------
    speed_m_s : float or array_like
        Crossing speed(s) in m/s (> 0).
    frequency_hz : float
        Natural frequency ``n_1`` in Hz (> 0).
    span_m : float
        Span ``L`` in m (> 0).

    Returns
    -------
    float or ndarray
        Dimensionless ratio ``A / (F / omega^2)``, same shape as ``speed_m_s``.
    """
    n1 = _positive(frequency_hz, "frequency_hz", "Hz")
    length = _positive(span_m, "span_m", "m")
    v = np.asarray(speed_m_s, dtype=np.float64)
    if v.size == 0 or not np.all(np.isfinite(v)) or np.any(v <= 0.0):
        raise ParameterError(f"speed_m_s={plain(speed_m_s)} must be finite and > 0 (m/s)")
    k = v / (2.0 * length * n1)
    r = np.pi * np.abs(np.sinc((k - 1.0) / (2.0 * k))) / (1.0 + k)
    return float(r) if r.ndim == 0 else r


# ---------------------------------------------------------------------------
# report
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class RunSpeedAssessment:
    """Where one run speed lies relative to the characteristic speeds.

    Relative distances are ``|v_run - v_c| / v_c``.

    Attributes
    ----------
    speed_kmh, speed_m_s : float
        The run speed.
    nearest_resonance : CriticalSpeed
        Closest resonance speed (orders ``1..max_order``, any speed).
    resonance_relative_distance : float
        Relative distance to it.
    near_resonance : bool
        ``resonance_relative_distance <= tolerance``.
    nearest_cancellation : CriticalSpeed
        Closest cancellation speed (orders ``1..max_order``, any speed).
    cancellation_relative_distance : float
        Relative distance to it.
    near_cancellation : bool
        ``cancellation_relative_distance <= tolerance``.
    single_load_residual_ratio : float
        :func:`single_load_residual_ratio` at this speed.
    """

    speed_kmh: float
    speed_m_s: float
    nearest_resonance: CriticalSpeed
    resonance_relative_distance: float
    near_resonance: bool
    nearest_cancellation: CriticalSpeed
    cancellation_relative_distance: float
    near_cancellation: bool
    single_load_residual_ratio: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "speed_kmh": self.speed_kmh,
            "speed_m_s": self.speed_m_s,
            "nearest_resonance": self.nearest_resonance.to_dict(),
            "resonance_relative_distance": self.resonance_relative_distance,
            "near_resonance": self.near_resonance,
            "nearest_cancellation": self.nearest_cancellation.to_dict(),
            "cancellation_relative_distance": self.cancellation_relative_distance,
            "near_cancellation": self.near_cancellation,
            "single_load_residual_ratio": self.single_load_residual_ratio,
        }


@dataclass(frozen=True)
class SpeedRange:
    """A recommended run-speed interval around one resonance speed.

    Attributes
    ----------
    resonance_order : int
        Order ``i`` of the resonance speed the range surrounds.
    resonance_speed_kmh : float
        ``v_crit,i`` in km/h.
    low_kmh, high_kmh : float
        Interval limits in km/h.
    low_m_s, high_m_s : float
        Interval limits in m/s.
    """

    resonance_order: int
    resonance_speed_kmh: float
    low_kmh: float
    high_kmh: float
    low_m_s: float
    high_m_s: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "resonance_order": self.resonance_order,
            "resonance_speed_kmh": self.resonance_speed_kmh,
            "low_kmh": self.low_kmh,
            "high_kmh": self.high_kmh,
            "low_m_s": self.low_m_s,
            "high_m_s": self.high_m_s,
        }


@dataclass(frozen=True)
class SpeedReport:
    """Characteristic speeds of one bridge/train pair and run-speed advice.

    Attributes
    ----------
    frequency_hz, span_m, spacing_m : float
        Inputs: natural frequency (Hz), span (m), axle-group spacing (m).
    max_speed_kmh : float
        Upper speed limit of the lists (km/h).
    tolerance : float
        Relative half-width used for the ``near_*`` flags and ranges.
    max_order : int
        Highest order computed for both families.
    resonance : tuple of CriticalSpeed
        Resonance speeds ``<= max_speed_kmh``.
    cancellation : tuple of CriticalSpeed
        Cancellation speeds ``<= max_speed_kmh`` (numbering
        :data:`CANCELLATION_NUMBERING`).
    runs : tuple of RunSpeedAssessment
        One per requested run speed, in the given order.
    recommended_speeds : tuple of SpeedRange
        See :func:`speed_report`.
    """

    frequency_hz: float
    span_m: float
    spacing_m: float
    max_speed_kmh: float
    tolerance: float
    max_order: int
    resonance: tuple[CriticalSpeed, ...]
    cancellation: tuple[CriticalSpeed, ...]
    runs: tuple[RunSpeedAssessment, ...]
    recommended_speeds: tuple[SpeedRange, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (only str, float, int, bool, list, dict)."""
        return {
            "frequency_hz": self.frequency_hz,
            "span_m": self.span_m,
            "spacing_m": self.spacing_m,
            "max_speed_kmh": self.max_speed_kmh,
            "tolerance": self.tolerance,
            "max_order": self.max_order,
            "resonance_formula": "s n1/i, i>=1",
            "cancellation_numbering": CANCELLATION_NUMBERING,
            "resonance": [c.to_dict() for c in self.resonance],
            "cancellation": [c.to_dict() for c in self.cancellation],
            "runs": [r.to_dict() for r in self.runs],
            "recommended_speeds": [r.to_dict() for r in self.recommended_speeds],
        }


def _nearest(v_m_s: float, candidates: tuple[CriticalSpeed, ...]) -> tuple[CriticalSpeed, float]:
    dist = [abs(v_m_s - c.speed_m_s) / c.speed_m_s for c in candidates]
    i = int(np.argmin(dist))
    return candidates[i], float(dist[i])


def _subtract(interval: tuple[float, float], holes: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Remove the open ``holes`` from the closed ``interval``; keep pieces of positive width."""
    pieces = [interval]
    for h_lo, h_hi in holes:
        nxt = []
        for lo, hi in pieces:
            if h_hi <= lo or h_lo >= hi:
                nxt.append((lo, hi))
                continue
            if h_lo > lo:
                nxt.append((lo, h_lo))
            if h_hi < hi:
                nxt.append((h_hi, hi))
        pieces = nxt
    return [(lo, hi) for lo, hi in pieces if hi - lo > 1e-9 * max(1.0, hi)]


def speed_report(
    frequency_hz: float,
    span_m: float,
    spacing_m: float,
    *,
    run_speeds_kmh: Iterable[float] = (),
    max_speed_kmh: float = 420.0,
    tolerance: float = 0.05,
    max_order: int = DEFAULT_MAX_ORDER,
    max_recommended: int = 3,
) -> SpeedReport:
    """Resonance/cancellation speeds, run-speed flags and recommended speed ranges.

    Reasoning behind ``recommended_speeds``: at a resonance speed
    ``v_crit,i`` the free vibrations left by successive axle groups add up,
    so the bridge response -- and with it the bridge's imprint on the bogie
    accelerations that drive-by identification relies on -- is amplified;
    low orders ``i`` are the strongest.  At a cancellation speed the free
    vibration after each load is suppressed, so nothing can accumulate even
    at a resonance speed (resonance cancellation) and the bridge frequency is
    weak in the train signal.  Hence the recommended ranges are the
    intervals ``v_crit,i * (1 +/- tolerance)`` (clipped at ``max_speed_kmh``)
    minus every interval ``v_canc,j * (1 +/- tolerance)``, taken for the
    ``max_recommended`` lowest orders ``i`` that leave a non-empty range
    with ``v_crit,i <= max_speed_kmh``.  A resonance order whose range is
    swallowed by a cancellation window is skipped.  The ranges assume an
    undamped first mode and regular axle-group spacing; treat them as
    guidance, not guarantees.

    Parameters
    ----------
    frequency_hz : float
        Bridge natural frequency ``n_1`` in Hz (> 0).
    span_m : float
        Span ``L`` in m (> 0).
    spacing_m : float
        Regular axle-group spacing ``s`` (e.g. coach length) in m (> 0).
    run_speeds_kmh : iterable of float, default ()
        Planned or recorded run speeds in km/h (each > 0).
    max_speed_kmh : float, default 420
        Upper limit of the listed and recommended speeds in km/h (> 0).
    tolerance : float, default 0.05
        Relative closeness, in (0, 1), for the ``near_resonance`` /
        ``near_cancellation`` flags and the half-width of the ranges.
    max_order : int, default 10
        Highest order ``i`` computed for both families (>= 1).
    max_recommended : int, default 3
        Maximum number of recommended ranges (>= 1).

    Returns
    -------
    SpeedReport

    Examples
    --------
    Are 135 and 150 km/h good speeds for the reference bridge under a 17.5 m train?

    >>> from ishm import speed_report
    >>> report = speed_report(4.52, 33.3, 17.5, run_speeds_kmh=(135, 150))
    >>> [(r.speed_kmh, r.near_resonance, r.near_cancellation) for r in report.runs]
    [(135.0, False, False), (150.0, False, True)]
    """
    n1 = _positive(frequency_hz, "frequency_hz", "Hz")
    length = _positive(span_m, "span_m", "m")
    s = _positive(spacing_m, "spacing_m", "m")
    vmax = _positive(max_speed_kmh, "max_speed_kmh", "km/h")
    tol, runs_kmh = _check_report_options(tolerance, max_order, max_recommended, run_speeds_kmh)

    order_range = int(max_order)
    res_all = resonance_speeds(n1, s, orders=order_range)
    canc_all = cancellation_speeds(n1, length, orders=order_range)
    resonance = tuple(c for c in res_all if c.speed_kmh <= vmax)
    cancellation = tuple(c for c in canc_all if c.speed_kmh <= vmax)

    runs = _assess_runs(runs_kmh, res_all, canc_all, n1, length, tol)
    recommended = _recommended_ranges(resonance, canc_all, tol, vmax, max_recommended)

    return SpeedReport(
        frequency_hz=n1,
        span_m=length,
        spacing_m=s,
        max_speed_kmh=vmax,
        tolerance=tol,
        max_order=order_range,
        resonance=resonance,
        cancellation=cancellation,
        runs=tuple(runs),
        recommended_speeds=tuple(recommended),
    )


def _check_report_options(tolerance, max_order, max_recommended, run_speeds_kmh) -> tuple[float, list]:
    """Check the options of :func:`speed_report`; return ``(tolerance, run speeds in km/h)``."""
    try:
        tol = float(tolerance)
    except (TypeError, ValueError):
        tol = float("nan")
    if not (0.0 < tol < 1.0):
        raise ParameterError(f"tolerance={plain(tolerance)} must be a relative tolerance in (0, 1)")
    if isinstance(max_order, (bool, np.bool_)) or not isinstance(max_order, (int, np.integer)) or max_order < 1:
        raise ParameterError(f"max_order={plain(max_order)} must be an integer >= 1")
    if (
        isinstance(max_recommended, (bool, np.bool_))
        or not isinstance(max_recommended, (int, np.integer))
        or max_recommended < 1
    ):
        raise ParameterError(f"max_recommended={plain(max_recommended)} must be an integer >= 1")
    if isinstance(run_speeds_kmh, (str, bytes)) or not isinstance(run_speeds_kmh, Iterable):
        raise ParameterError(f"run_speeds_kmh={plain(run_speeds_kmh)} must be an iterable of speeds > 0 (km/h)")
    runs_kmh = [_positive(v, "run_speeds_kmh element", "km/h") for v in run_speeds_kmh]
    return tol, runs_kmh


def _assess_runs(runs_kmh, res_all, canc_all, n1: float, length: float, tol: float) -> list:
    """One :class:`RunSpeedAssessment` per run speed (km/h): nearest resonance and cancellation, flags."""
    runs = []
    for v_kmh in runs_kmh:
        v = v_kmh / KMH_PER_M_S
        r, dr = _nearest(v, res_all)
        c, dc = _nearest(v, canc_all)
        runs.append(
            RunSpeedAssessment(
                speed_kmh=v_kmh,
                speed_m_s=v,
                nearest_resonance=r,
                resonance_relative_distance=dr,
                near_resonance=dr <= tol,
                nearest_cancellation=c,
                cancellation_relative_distance=dc,
                near_cancellation=dc <= tol,
                single_load_residual_ratio=float(single_load_residual_ratio(v, n1, length)),
            )
        )
    return runs


def _recommended_ranges(resonance, canc_all, tol: float, vmax: float, max_recommended: int) -> list:
    """Speed ranges around the lowest resonance orders, less every cancellation window (see :func:`speed_report`)."""
    holes = [(c.speed_kmh * (1 - tol), c.speed_kmh * (1 + tol)) for c in canc_all]
    recommended: list[SpeedRange] = []
    for r in resonance:
        if len({x.resonance_order for x in recommended}) >= max_recommended:
            break
        band = (r.speed_kmh * (1 - tol), min(r.speed_kmh * (1 + tol), vmax))
        for lo, hi in _subtract(band, holes):
            recommended.append(
                SpeedRange(
                    resonance_order=r.order,
                    resonance_speed_kmh=r.speed_kmh,
                    low_kmh=lo,
                    high_kmh=hi,
                    low_m_s=lo / KMH_PER_M_S,
                    high_m_s=hi / KMH_PER_M_S,
                )
            )
    return recommended
