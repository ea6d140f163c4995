"""The dynamic loads' stand-in: the bogies' measured acceleration standing for each axle's dynamic load.

Each axle's load beyond its weight is the inertia of what it carries.  The stand-in is the run's
train-mean bogie acceleration as the other runs predict it (the cross-run cancellation's
prediction: the response to the track, without the run's own bridge-induced part, its residual),
with the bogies' geometric filter divided out (:mod:`ishm.bridgefit.geometry`), in units of its
rms over the modelled stretch; zero where a run's prediction is missing (beyond the records'
common stretch).  Positions on the campaign grid, accelerations in m/s².
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ishm.bridgefit.geometry import deconvolved, sensor_geometry
from ishm.numerics import shifted

__all__ = ["StandIn", "stand_in"]


@dataclass(frozen=True, eq=False)
class StandIn:
    """The dynamic loads' stand-in of a campaign's runs fitted (immutable: cleaning makes a new one).

    Attributes
    ----------
    rows : ndarray or None
        The stand-in (run, x on the campaign grid) in units of :attr:`scale`; None where there is
        nothing to predict (smooth rails: no cancellation) or the term is not asked for.
    scale : float
        The rms of the deconvolved prediction over the modelled stretch, m/s².
    predicted : ndarray
        The deconvolved prediction before any cleaning (run, x), m/s².
    geometry : ndarray
        Each run's bogie geometry filter G (run, wavenumber of a transform of twice the grid's length).
    missing : ndarray
        (run, x): no prediction there.
    sensor_lead : ndarray
        Per run, where the sensors are behind a bogie's first axle, m.
    filters, taps : ndarray
        The cancellation's filters among the runs fitted (run, run, tap) and their taps, samples.
    """

    rows: np.ndarray | None
    scale: float
    predicted: np.ndarray
    geometry: np.ndarray
    missing: np.ndarray
    sensor_lead: np.ndarray
    filters: np.ndarray
    taps: np.ndarray

    def deconvolved(self, rows: np.ndarray) -> np.ndarray:
        """Rows on the campaign grid (run, x) with each run's bogie geometry filter divided out
        (:func:`~ishm.bridgefit.geometry.deconvolved`); zero where the prediction is missing."""
        return deconvolved(rows, self.geometry, self.missing)

    def with_rows(self, rows: np.ndarray) -> "StandIn":
        """This stand-in with other rows (run, x; in units of :attr:`scale`)."""
        return dataclasses.replace(self, rows=rows)

    def cleaned(self, response: np.ndarray) -> "StandIn":
        """The stand-in with the bridge taken out: ``response`` (run, x on the campaign grid, m/s²) is
        the bogies' bridge-induced acceleration; the other runs' share of it, through the
        cancellation's filters, leaves each run's prediction."""
        through = np.zeros_like(response)
        for t, tap in enumerate(self.taps):            # the filters read row l at i + tap, as the cancellation
            through += self.filters[:, :, t] @ shifted(response, int(tap), 0.0)
        through[self.missing] = 0.0                     # no prediction there: nothing to clean
        return self.with_rows((self.predicted - self.deconvolved(through)) / self.scale)

    def modal_loads(self, dynamic_at: tuple, k: int, shape: tuple) -> np.ndarray:
        """The modal load (run, t; ``shape``) of the stand-in read where each axle's sensors are
        (``dynamic_at``, :attr:`ishm.bridgefit.placement.Placement.dynamic_at`) k grid steps
        further on, times φ at the axle; zero where the record ends."""
        where, value, u, run = dynamic_at
        u = u + k
        j = np.floor(u).astype(int)
        w = u - j
        n = self.rows.shape[1]
        inside = (j >= 0) & (j + 1 < n)
        jj = np.clip(j, 0, n - 2)
        a = np.where(inside, (1.0 - w) * self.rows[run, jj] + w * self.rows[run, jj + 1], 0.0)
        return np.bincount(where, value * a, minlength=int(np.prod(shape))).reshape(shape)


def stand_in(cancelled, crossings, runs: np.ndarray, on_stretch: slice, with_rows: bool) -> StandIn:
    """The dynamic loads' stand-in of the runs ``runs`` of ``cancelled`` (:class:`StandIn`).

    ``on_stretch`` is the modelled stretch of the campaign grid (its rms sets the unit); without
    ``with_rows``, or where the prediction is zero there, the stand-in has no rows.
    """
    x = cancelled.x_m
    dx = float(x[1] - x[0])
    predicted = cancelled.mean[runs] - cancelled.residual[runs]
    missing = np.isnan(predicted)
    geometry = [sensor_geometry(crossings[k], np.fft.rfftfreq(2 * x.size, dx)) for k in runs]
    g = np.array([e[1] for e in geometry])               # (run, wavenumber of a 2·len(x) transform)
    predicted = deconvolved(np.nan_to_num(predicted), g, missing)
    scale = float(np.sqrt(np.mean(predicted[:, on_stretch] ** 2)))
    rows = predicted / scale if with_rows and scale > 0 else None
    return StandIn(rows=rows, scale=scale, predicted=predicted, geometry=g, missing=missing,
                   sensor_lead=np.array([e[0] for e in geometry]), filters=cancelled.filters[np.ix_(runs, runs)],
                   taps=np.rint(cancelled.taps).astype(int))
