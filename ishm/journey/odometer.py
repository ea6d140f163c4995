"""Travelled distance — an odometer counting from an arbitrary origin — placed on the line by an anchor.

A distance stream (quantity ``distance``, m; :mod:`ishm.journey.recording`)
says how far the train has gone, smoothly and densely, but not where it is.
Two anchors place it:

:class:`StartChainage`
    The chainage at the stream's first sample (km) and whether chainage
    increases with travel (``up``) or decreases (``down``):
    chainage(t) = c0 ± (d(t) − d(t_first)), matched against a register by
    chainage.  Its error, common to every position (not independent from
    sample to sample), is the start's own error ``sigma_m``
    (``--odometer-sigma``, default :data:`DEFAULT_ODOMETER_SIGMA_M`) and the
    odometer's scale error ``scale_sigma_pct`` (``--odometer-scale-sigma``,
    default :data:`DEFAULT_SCALE_SIGMA_PCT` %: worn wheels make an odometer
    read a few tenths of a per cent off) times the distance travelled since
    the first sample, in quadrature.

:func:`gps_tie`
    The recording's GPS fixes (a register by coordinates): around each
    bridge the fixes' positions along the GPS path (arc length, m) are fitted
    by least squares, weighted by the fixes' stated errors, as
    s = offset + scale · (d − d_ref), over the fixes within
    :data:`TIE_HALF_LENGTH_M` of the bridge.  The travelled distance is then
    the position along the path — smoother than GPS, and carried through a GPS
    dropout — with the tie's uncertainty (its covariance, scaled up by the
    residual when the fixes scatter more than stated, never down).

Either way the stream's own sample noise (from its third differences,
at least :data:`NOISE_FLOOR_M`) is what the motion fit over a passage sees,
and the anchor's error is added to the fit's uncertainty
(:attr:`ishm.journey.track.LinePath.anchor_sigma_m`).

A stream that runs backwards by more than :data:`BACKWARD_TOLERANCE_M` (or 5
times its noise, if larger), or jumps forward faster than the jump speed, is
refused with :class:`OdometerError`; so is a stream without an anchor.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from ishm.errors import ParameterError
from ishm.journey.track import LinePath

__all__ = ["OdometerError", "StartChainage", "DistanceStream", "GpsTie", "distance_stream", "chainage_path",
           "gps_tie", "tie_path", "DEFAULT_ODOMETER_SIGMA_M", "DEFAULT_SCALE_SIGMA_PCT", "BACKWARD_TOLERANCE_M",
           "NOISE_FLOOR_M", "TIE_HALF_LENGTH_M", "MIN_TIE_FIXES", "MAX_TIE_SCALE_ERROR"]

logger = logging.getLogger(__name__)

#: 1-sigma error of the chainage at the stream's first sample (``--start-chainage``), m, unless stated.
DEFAULT_ODOMETER_SIGMA_M = 5.0
#: 1-sigma scale error of an odometer, per cent of the distance travelled, unless stated.
DEFAULT_SCALE_SIGMA_PCT = 0.3
#: A travelled distance may fall back by this much (m), or 5 times its sample noise if larger, and no more.
BACKWARD_TOLERANCE_M = 0.5
#: Smallest sample noise, m, the motion fit is given (a noise-free stream would make every wiggle significant).
NOISE_FLOOR_M = 0.001
#: The GPS fixes within this distance along the path (m) of a bridge's first support tie the odometer there.
TIE_HALF_LENGTH_M = 1000.0
#: Fewest GPS fixes a tie takes.
MIN_TIE_FIXES = 8
#: A tie's scale further than this from 1 (fraction) is no wheel wear: a wrong unit or a wrong stream.
MAX_TIE_SCALE_ERROR = 0.02
_MIN_TIE_SPREAD_M = 50.0


class OdometerError(ParameterError):
    """A travelled-distance stream that cannot be placed on the line: no anchor, a wrong anchor, or a stream
    that runs backwards or jumps."""


@dataclass(frozen=True)
class StartChainage:
    """The anchor of a travelled distance by chainage.

    Parameters
    ----------
    chainage_km : float
        Chainage of the position stream's reference point (the leading axle,
        or ``antenna_offset_m`` behind it) at the distance stream's first
        sample, km.
    direction : str
        ``up`` when chainage increases as the train travels, ``down`` when it
        decreases.
    sigma_m : float
        1-sigma error of ``chainage_km``, m.
    scale_sigma_pct : float
        1-sigma scale error of the odometer, per cent of the distance
        travelled (0 for an odometer known to be exact).
    """

    chainage_km: float
    direction: str
    sigma_m: float = DEFAULT_ODOMETER_SIGMA_M
    scale_sigma_pct: float = DEFAULT_SCALE_SIGMA_PCT

    def __post_init__(self):
        if not math.isfinite(self.chainage_km):
            raise ParameterError(f"chainage_km={self.chainage_km!r} must be a finite chainage, km")
        if self.direction not in ("up", "down"):
            raise ParameterError(f"direction={self.direction!r} must be 'up' (chainage increases with travel) or "
                                 "'down' (it decreases)")
        if not (math.isfinite(self.sigma_m) and self.sigma_m > 0):
            raise ParameterError(f"sigma_m={float(self.sigma_m):g} must be a finite number > 0 m (the error of the "
                                 "start chainage)")
        if not (math.isfinite(self.scale_sigma_pct) and self.scale_sigma_pct >= 0):
            raise ParameterError(f"scale_sigma_pct={float(self.scale_sigma_pct):g} must be a finite number >= 0 % "
                                 "(the odometer's scale error)")

    def to_dict(self) -> dict:
        return {"kind": "start_chainage", "chainage_km": self.chainage_km, "direction": self.direction,
                "sigma_m": self.sigma_m, "scale_sigma_pct": self.scale_sigma_pct}


@dataclass(frozen=True, eq=False)
class DistanceStream:
    """A checked travelled-distance stream on the recording's clock.

    Attributes
    ----------
    times_s : ndarray
        s since the recording's start.
    distance_m : ndarray
        Distance travelled, m, from the odometer's own origin (never decreasing
        beyond its noise).
    noise_m : float
        The samples' own 1-sigma noise, m (from third differences; at least
        :data:`NOISE_FLOOR_M`).
    dropouts : list of (float, float)
        Gaps between samples longer than the allowed gap, s.
    channel, source : str
    """

    times_s: np.ndarray
    distance_m: np.ndarray
    noise_m: float
    dropouts: list
    channel: str
    source: str

    def at(self, t) -> np.ndarray:
        """The distance (m) at times ``t`` (s), linearly interpolated."""
        return np.interp(np.asarray(t, dtype=float), self.times_s, self.distance_m)


def distance_stream(recording, *, max_gap_s: float = 3.0, max_speed_kmh: float = 400.0) -> DistanceStream | None:
    """The recording's travelled-distance stream, checked; None when it has none.

    Raises
    ------
    OdometerError
        A stream with fewer than 4 samples or non-finite ones, that runs
        backwards by more than its noise allows, or that jumps forward faster
        than ``max_speed_kmh``.
    """
    ch = recording.position_channels().get("distance")
    if ch is None:
        return None
    where = f"{recording.source}: the travelled distance (channel {ch.name!r})"
    t, d = ch.times(), np.asarray(ch.values, dtype=float)
    if d.size < 4:
        raise OdometerError(f"{where} has {d.size} sample(s); at least 4 are needed")
    if not np.all(np.isfinite(d)):
        k = int(np.flatnonzero(~np.isfinite(d))[0])
        raise OdometerError(f"{where} is not finite at {t[k]:.1f} s after the start; repair the stream")
    noise = _noise_m(t, d)
    tolerance = max(BACKWARD_TOLERANCE_M, 5.0 * noise)
    peak = np.maximum.accumulate(d)
    drop = peak - d
    k = int(np.argmax(drop))
    if drop[k] > tolerance:
        i = int(np.flatnonzero(d[:k + 1] == peak[k])[-1])
        raise OdometerError(f"{where} runs backwards by {drop[k]:.1f} m between {t[i]:.1f} s and {t[k]:.1f} s after "
                            f"the start, more than the {tolerance:.2g} m its noise allows; a travelled distance "
                            "never decreases: repair the stream, or give it as chainage")
    v_max = max_speed_kmh / 3.6
    step, dt = np.diff(d), np.diff(t)
    jump = np.flatnonzero(step > v_max * dt + 4.0 * math.sqrt(2.0) * noise + BACKWARD_TOLERANCE_M)
    if jump.size:
        j = int(jump[0])
        raise OdometerError(f"{where} jumps {step[j]:.0f} m between {t[j]:.1f} s and {t[j + 1]:.1f} s after the "
                            f"start (faster than {max_speed_kmh:.0f} km/h); repair the stream")
    gaps = np.flatnonzero(dt > max_gap_s)
    dropouts = [(float(t[g]), float(t[g + 1])) for g in gaps]
    for a, b in dropouts:
        logger.info("%s: travelled-distance dropout of %.1f s from %.1f s to %.1f s", recording.source, b - a, a, b)
    return DistanceStream(t, d, noise, dropouts, ch.name, recording.source)


def _noise_m(t: np.ndarray, d: np.ndarray) -> float:
    """1-sigma sample noise (m) from the third differences of evenly spaced samples (var = 20 sigma²).

    The largest 1 % of them are left out, so that a glitch does not pass for noise; at least
    :data:`NOISE_FLOOR_M`.
    """
    dt = np.diff(t)
    even = (np.abs(dt[1:] - dt[:-1]) <= 0.01 * dt[:-1])
    even3 = even[1:] & even[:-1]
    d3 = np.sort(np.abs(np.diff(d, 3)[even3]))
    if d3.size < 10:
        logger.warning("the travelled distance has too few evenly spaced samples to estimate its noise; the motion "
                       "fit takes %g m", NOISE_FLOOR_M)
        return NOISE_FLOOR_M
    kept = d3[:max(10, int(0.99 * d3.size))]
    return max(NOISE_FLOOR_M, float(np.sqrt(np.mean(kept**2) / 20.0)))


def chainage_path(stream: DistanceStream, anchor: StartChainage) -> LinePath:
    """Chainage (m) of every sample of ``stream`` from ``anchor``, with the anchor's error growing with travel."""
    travelled = stream.distance_m - stream.distance_m[0]
    sign = 1.0 if anchor.direction == "up" else -1.0
    s = anchor.chainage_km * 1000.0 + sign * travelled
    anchor_sigma = np.hypot(anchor.sigma_m, anchor.scale_sigma_pct / 100.0 * travelled)
    return LinePath(stream.times_s, s, np.full(s.size, stream.noise_m), None, None, s, list(stream.dropouts), [],
                    anchor_sigma_m=anchor_sigma, anchor={**anchor.to_dict(), "channel": stream.channel,
                                                         "sample_noise_m": round(stream.noise_m, 6)})


@dataclass(frozen=True)
class GpsTie:
    """Position along the GPS path (m) = ``offset_m`` + ``scale`` · (distance − ``d_ref_m``), with its covariance.

    ``cov`` is of (offset, scale); ``residual_rms_m`` is the rms of the fixes
    about the tie; ``scaled_by`` the factor applied to the fixes' stated
    errors (1 when their scatter agrees with them).
    """

    offset_m: float
    scale: float
    cov: np.ndarray
    d_ref_m: float
    residual_rms_m: float
    n_fixes: int
    scaled_by: float

    def position_m(self, distance_m) -> np.ndarray:
        return self.offset_m + self.scale * (np.asarray(distance_m, dtype=float) - self.d_ref_m)

    def sigma_m(self, distance_m) -> np.ndarray:
        u = np.asarray(distance_m, dtype=float) - self.d_ref_m
        c = self.cov
        return np.sqrt(np.maximum(c[0, 0] + 2 * c[0, 1] * u + c[1, 1] * u * u, 0.0))

    def to_dict(self) -> dict:
        return {"kind": "gps_tie", "scale": round(self.scale, 7),
                "scale_sigma": round(float(math.sqrt(self.cov[1, 1])), 7),
                "residual_rms_m": round(self.residual_rms_m, 3), "n_fixes": self.n_fixes,
                "stated_sigma_scaled_by": round(self.scaled_by, 3)}


def gps_tie(stream: DistanceStream, path: LinePath, s_centre_m: float, t_centre_s: float, *,
            half_length_m: float = TIE_HALF_LENGTH_M, window_s: float = 600.0) -> GpsTie:
    """Tie ``stream`` to the GPS ``path`` around the point ``s_centre_m`` along it, passed at ``t_centre_s``.

    The fixes within ``half_length_m`` along the path and ``window_s`` in time
    of the point (and within the stream's span of time) are fitted, weighted
    by their stated errors.

    Raises
    ------
    OdometerError
        Fewer than :data:`MIN_TIE_FIXES` fixes, or less than 50 m of the path
        among them; a distance that does not change over them; a scale
        further than :data:`MAX_TIE_SCALE_ERROR` from 1.
    """
    t = path.times_s
    use = ((np.abs(path.s_m - s_centre_m) <= half_length_m) & (np.abs(t - t_centre_s) < window_s)
           & (t >= stream.times_s[0]) & (t <= stream.times_s[-1]))
    n = int(use.sum())
    if n < MIN_TIE_FIXES:
        raise OdometerError(f"only {n} GPS fix(es) within {half_length_m:g} m of the bridge to tie the travelled "
                            f"distance to; at least {MIN_TIE_FIXES} are needed")
    spread = float(np.ptp(path.s_m[use]))
    if spread < _MIN_TIE_SPREAD_M:
        raise OdometerError(f"the GPS fixes that tie the travelled distance span {spread:.0f} m of the path; at least "
                            f"{_MIN_TIE_SPREAD_M:g} m are needed")
    d = stream.at(t[use])
    if float(np.ptp(d)) <= 0:
        raise OdometerError(f"the travelled distance does not change over the {n} GPS fixes ({spread:.0f} m of "
                            "the path) that would tie it; check that it is the train's")
    d_ref = float(stream.at(t_centre_s))
    w = 1.0 / path.sigma_m[use]
    A = np.column_stack([np.ones(n), d - d_ref]) * w[:, None]
    y = path.s_m[use] * w
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    chi2 = float(np.sum((A @ coef - y) ** 2))
    scale = max(1.0, math.sqrt(chi2 / max(n - 2, 1)))
    cov = np.linalg.inv(A.T @ A) * scale**2
    resid = path.s_m[use] - (coef[0] + coef[1] * (d - d_ref))
    tie = GpsTie(float(coef[0]), float(coef[1]), cov, d_ref, float(np.sqrt(np.mean(resid**2))), n, scale)
    if abs(tie.scale - 1.0) > MAX_TIE_SCALE_ERROR:
        raise OdometerError(f"the travelled distance runs {tie.scale:.4f} m along the GPS path per metre, "
                            f"{100 * abs(tie.scale - 1):.1f} % off; more than {100 * MAX_TIE_SCALE_ERROR:g} % is no "
                            "wheel wear: check the distance channel's unit, or that it is the train's")
    return tie


def tie_path(stream: DistanceStream, tie: GpsTie) -> LinePath:
    """Positions along the GPS path (m) of every sample of ``stream`` through ``tie``, with the tie's error."""
    s = tie.position_m(stream.distance_m)
    return LinePath(stream.times_s, s, np.full(s.size, stream.noise_m * abs(tie.scale)), None, None, s,
                    list(stream.dropouts), [], anchor_sigma_m=tie.sigma_m(stream.distance_m),
                    anchor={**tie.to_dict(), "channel": stream.channel, "sample_noise_m": round(stream.noise_m, 6)})
