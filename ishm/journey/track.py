"""The train's path along the line from its position fixes, and its motion through each bridge passage.

:func:`line_path` turns fixes into positions along the line: GPS fixes are
projected on a plane (:func:`ishm.journey.gps.to_local_m`), smoothed in time
(a local straight-line fit over ``smooth_s``) into the path the train ran,
and each fix is placed along that path (its arc length); chainage fixes are
positions along the line already.  On the way, isolated jumps (a fix far off
its neighbours, reached at an impossible speed and left again) are rejected
and said so, a jump that stays (the stream shifts) is refused, and dropouts
(no fix for longer than ``max_gap_s``) are listed.

:func:`support_passes` finds when the train passes a point of the register
(the path comes within ``max_lateral_m`` of it); :func:`fit_motion` fits the
leading axle's position over one passage: a polynomial in time of the lowest
degree (1 to 3) that the fixes call for — a higher degree only when it lowers
chi-square by more than 10.8 (p = 0.001) with the fixes' stated errors — so
that a constant speed stays constant and braking shows as braking.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from ishm.errors import ParameterError
from ishm.journey.gps import Fixes, to_local_m

__all__ = ["LinePath", "Motion", "line_path", "support_passes", "fit_motion", "CHI2_STEP"]

logger = logging.getLogger(__name__)

#: Chi-square drop (1 degree of freedom, p = 0.001) that justifies one more polynomial degree.
CHI2_STEP = 10.83


@dataclass(frozen=True, eq=False)
class LinePath:
    """Positions along the line of a journey's fixes.

    Attributes
    ----------
    times_s : ndarray
        Fix times, s since the recording's start (rejected fixes left out).
    s_m : ndarray
        Each fix's position along the line, m: arc length of the smoothed
        path (GPS) or chainage.
    sigma_m : ndarray
        Stated 1-sigma error of each fix, m.
    path_en : ndarray or None
        The smoothed path (east, north), m, at ``times_s`` (GPS only).
    origin : tuple or None
        (lat, lon) of the plane's origin, degrees (GPS only).
    s_smooth_m : ndarray
        The smoothed positions along the line at ``times_s``, m (for finding
        when the train is where; the fits use ``s_m``).
    dropouts : list of (float, float)
        Intervals without a fix longer than the allowed gap, s.
    notes : list of str
        What was rejected, and why.
    anchor_sigma_m : ndarray or None
        For positions from a travelled distance (:mod:`ishm.journey.odometer`):
        the 1-sigma error, m, that all positions share at each time (the
        anchor's, growing with the distance from it); added in quadrature to
        the motion fit's uncertainty, which ``sigma_m`` (the stream's own
        sample noise) gives.  None for fixes whose errors are independent.
    anchor : dict or None
        How a travelled distance was placed on the line (JSON-ready), for the
        crossing's position fit.
    """

    times_s: np.ndarray
    s_m: np.ndarray
    sigma_m: np.ndarray
    path_en: np.ndarray | None
    origin: tuple | None
    s_smooth_m: np.ndarray
    dropouts: list
    notes: list
    anchor_sigma_m: np.ndarray | None = None
    anchor: dict | None = None

    @property
    def is_gps(self) -> bool:
        return self.path_en is not None

    @property
    def from_distance(self) -> bool:
        """True for positions from a travelled distance placed by an anchor."""
        return self.anchor_sigma_m is not None

    def anchor_sigma_at(self, t) -> np.ndarray:
        """The anchor's 1-sigma position error, m, at times ``t`` (s); zeros for independent fixes."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.anchor_sigma_m is None:
            return np.zeros(t.shape)
        return np.interp(t, self.times_s, self.anchor_sigma_m)


def line_path(fixes: Fixes, *, max_gap_s: float = 3.0, max_speed_kmh: float = 400.0,
              smooth_s: float = 4.0) -> LinePath:
    """Positions along the line of ``fixes``, with jumps rejected and dropouts listed.

    Raises
    ------
    ParameterError
        For a jump that stays: two consecutive fixes further apart than
        ``max_speed_kmh`` (plus 4 sigma) allows, not followed by a return.
    """
    t = fixes.times_s
    if fixes.is_gps:
        origin = (float(np.mean(fixes.lat_deg)), float(np.mean(fixes.lon_deg)))
        e, n = to_local_m(fixes.lat_deg, fixes.lon_deg, origin)
        pts = np.column_stack([e, n])
    else:
        origin, pts = None, fixes.chainage_m[:, None]
    keep, notes = _reject_jumps(t, pts, fixes.sigma_m, max_speed_kmh / 3.6, fixes.source)
    t, pts, sigma = t[keep], pts[keep], fixes.sigma_m[keep]
    gaps = np.flatnonzero(np.diff(t) > max_gap_s)
    dropouts = [(float(t[k]), float(t[k + 1])) for k in gaps]
    for a, b in dropouts:
        logger.info("%s: GPS dropout of %.1f s from %.1f s to %.1f s", fixes.source, b - a, a, b)
    if not fixes.is_gps:
        return LinePath(t, pts[:, 0].copy(), sigma, None, None, _local_line(t, pts[:, 0], smooth_s), dropouts, notes)
    smooth = np.column_stack([_local_line(t, pts[:, i], smooth_s) for i in range(2)])
    step = np.hypot(*np.diff(smooth, axis=0).T)
    s_path = np.concatenate([[0.0], np.cumsum(step)])
    tangent = _tangents(smooth)
    s_fix = s_path + np.sum((pts - smooth) * tangent, axis=1)
    return LinePath(t, s_fix, sigma, smooth, origin, s_path, dropouts, notes)


def _reject_jumps(t: np.ndarray, pts: np.ndarray, sigma: np.ndarray, v_max: float, source: str) -> tuple:
    """Mask of the fixes kept: isolated jumps out (noted), a lasting jump refused."""
    keep = np.ones(t.size, bool)
    notes = []

    def too_far(i, j):
        d = float(np.linalg.norm(pts[j] - pts[i]))
        return d > v_max * (t[j] - t[i]) + 4 * math.hypot(sigma[i], sigma[j]), d

    k = 1
    while k < t.size:
        prev = int(np.flatnonzero(keep[:k])[-1])
        far, d = too_far(prev, k)
        if not far:
            k += 1
            continue
        nxt = k + 1
        if nxt < t.size and not too_far(prev, nxt)[0] and too_far(k, nxt)[0]:
            keep[k] = False
            notes.append(f"rejected the fix at {t[k]:.1f} s: it jumps {d:.0f} m off its neighbours "
                         f"(faster than {3.6 * v_max:.0f} km/h) and back")
            logger.warning("%s: %s", source, notes[-1])
            k += 1
            continue
        raise ParameterError(f"{source}: the position jumps {d:.0f} m between {t[prev]:.1f} s and {t[k]:.1f} s "
                             f"after the start (faster than {3.6 * v_max:.0f} km/h) and stays there; the stream is "
                             "inconsistent: repair it, or give another GPS log with --gps")
    return keep, notes


def _local_line(t: np.ndarray, y: np.ndarray, width_s: float) -> np.ndarray:
    """Each sample's value from a straight line fitted to the samples within ±width_s/2 of it."""
    tc = t - t.mean()
    c = [np.concatenate([[0.0], np.cumsum(a)]) for a in (np.ones_like(tc), tc, tc * tc, y, tc * y)]
    lo = np.searchsorted(t, t - width_s / 2, side="left")
    hi = np.searchsorted(t, t + width_s / 2, side="right")
    n, st, stt, sy, sty = (a[hi] - a[lo] for a in c)
    det = n * stt - st * st
    ok = det > 1e-9 * np.maximum(n * stt, 1e-30)
    slope = np.where(ok, (n * sty - st * sy) / np.where(ok, det, 1.0), 0.0)
    intercept = (sy - slope * st) / n
    return intercept + slope * tc


def _tangents(path: np.ndarray) -> np.ndarray:
    d = np.gradient(path, axis=0)
    norm = np.hypot(d[:, 0], d[:, 1])
    norm[norm == 0] = 1.0
    return d / norm[:, None]


def support_passes(path: LinePath, point, *, max_lateral_m: float = 30.0) -> list:
    """The times the train passes ``point``: [(time_s, s_m, sign)] in time order.

    ``point`` is (lat, lon) degrees for a GPS path, a chainage in m for a
    chainage path; ``s_m`` is the point's position along the path and
    ``sign`` +1 when the positions increase with time there, -1 when they
    decrease (chainage counted against the direction of travel).
    """
    if not path.is_gps:
        return _chainage_passes(path, float(point))
    e, n = to_local_m([point[0]], [point[1]], path.origin)
    q = np.array([float(e[0]), float(n[0])])
    d = np.hypot(*(path.path_en - q).T)
    near = d < max(200.0, 4 * max_lateral_m)
    passes = []
    for run in np.split(np.flatnonzero(near), np.flatnonzero(np.diff(np.flatnonzero(near)) > 1) + 1):
        if run.size == 0:
            continue
        k = int(run[np.argmin(d[run])])
        tangent = _tangents(path.path_en)[k]
        along = float(np.dot(q - path.path_en[k], tangent))
        r = q - path.path_en[k]
        lateral = abs(float(tangent[0] * r[1] - tangent[1] * r[0]))
        if lateral > max_lateral_m:
            continue
        s_path = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path.path_en, axis=0).T))])
        s_q = float(s_path[k] + along)
        passes.append((float(np.interp(s_q, s_path, path.times_s)), s_q, 1))
    return passes


def _chainage_passes(path: LinePath, s_q: float) -> list:
    y = path.s_m - s_q
    out = []
    for k in np.flatnonzero((y[:-1] <= 0) != (y[1:] <= 0)):
        frac = y[k] / (y[k] - y[k + 1])
        out.append((float(path.times_s[k] + frac * (path.times_s[k + 1] - path.times_s[k])), s_q,
                    1 if y[k + 1] > y[k] else -1))
    return out


@dataclass(frozen=True)
class Motion:
    """The leading axle's position over one passage: a polynomial in time with its covariance.

    ``position_m(t)`` is measured from the bridge's first support in the
    direction of travel; times are s since the recording's start.
    """

    coef: np.ndarray            # highest power first, in u = (t - t_mid) / t_half
    cov: np.ndarray
    t_mid: float
    t_half: float
    degree: int
    residual_rms_m: float
    n_fixes: int
    scaled_by: float            # factor applied to the stated errors (1 when the fit agrees with them)

    def position_m(self, t) -> np.ndarray:
        return np.polyval(self.coef, (np.asarray(t, dtype=float) - self.t_mid) / self.t_half)

    def speed_m_s(self, t) -> np.ndarray:
        return np.polyval(np.polyder(self.coef), (np.asarray(t, dtype=float) - self.t_mid) / self.t_half) / self.t_half

    def position_sigma_m(self, t) -> np.ndarray:
        u = (np.atleast_1d(np.asarray(t, dtype=float)) - self.t_mid) / self.t_half
        basis = np.vander(u, self.degree + 1)
        return np.sqrt(np.einsum("ij,jk,ik->i", basis, self.cov, basis))

    def speed_sigma_m_s(self, t) -> np.ndarray:
        u = (np.atleast_1d(np.asarray(t, dtype=float)) - self.t_mid) / self.t_half
        p = np.arange(self.degree, -1, -1)
        basis = np.where(p > 0, p * u[:, None] ** np.maximum(p - 1, 0), 0.0) / self.t_half
        return np.sqrt(np.einsum("ij,jk,ik->i", basis, self.cov, basis))


def fit_motion(times_s: np.ndarray, x_m: np.ndarray, sigma_m: np.ndarray, *, max_degree: int = 3) -> Motion:
    """The lowest-degree polynomial (1..max_degree) that fits positions ``x_m`` (m) at ``times_s`` (s).

    A degree is added only while it lowers chi-square (with the stated
    errors ``sigma_m``) by more than :data:`CHI2_STEP`.  When the final fit's
    reduced chi-square exceeds 1, the stated errors are scaled up by its
    square root (reported as ``scaled_by``), never down.
    """
    t = np.asarray(times_s, dtype=float)
    if t.size < 3:
        raise ParameterError("fewer than 3 position fixes over the passage")
    t_mid, t_half = 0.5 * (t[0] + t[-1]), max(0.5 * (t[-1] - t[0]), 1e-9)
    u = (t - t_mid) / t_half
    w = 1.0 / np.asarray(sigma_m, dtype=float)
    best = None
    for degree in range(1, min(max_degree, t.size - 2) + 1):
        A = np.vander(u, degree + 1) * w[:, None]
        coef, *_ = np.linalg.lstsq(A, x_m * w, rcond=None)
        chi2 = float(np.sum((A @ coef - x_m * w) ** 2))
        if best is not None and best[2] - chi2 <= CHI2_STEP:
            break
        best = (degree, coef, chi2, A)
    degree, coef, chi2, A = best
    dof = max(t.size - degree - 1, 1)
    scale = max(1.0, math.sqrt(chi2 / dof))
    cov = np.linalg.inv(A.T @ A) * scale**2
    resid = x_m - np.polyval(coef, u)
    return Motion(coef, cov, t_mid, t_half, degree, float(np.sqrt(np.mean(resid**2))), int(t.size), scale)
