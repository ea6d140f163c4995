"""The linear least squares of the bridge fit: the vehicle's transmissibility for one candidate.

For a candidate bridge the model's columns (frequency, run, column, sample) are each knot's share
of the predicted residual (:meth:`ishm.bridgefit.model.BridgeModel.misfits`); the transmissibility
T and the dynamic loads' gain are the coefficients.  Every function here takes the runs' data
(run, sample; the cross-run residual on the fitted stretch, m/s²) and their weights (weighting,
run), one fit per weighting: row 0 each run by its noise (every run counting equally where the floor
is small; :func:`ishm.bridgefit.whiten.noise_weights`), row 1 every run by its residual power.
"""

from __future__ import annotations

import numpy as np

__all__ = ["normal_equations", "all_runs_fit", "leave_one_out_fits", "explain"]


def normal_equations(cols: np.ndarray, data: np.ndarray) -> tuple:
    """Each run's normal equations for the columns ``cols`` (frequency, run, column, sample): the
    columns per run (f, run, col, sample; contiguous), their Gram matrices (f, run, col, col) and
    right-hand sides (f, run, col) against ``data`` (run, sample).  A weighted fit is the weighted
    sum of the runs' shares."""
    per_run = np.ascontiguousarray(cols)
    gram = np.matmul(per_run, per_run.transpose(0, 1, 3, 2))
    rhs = np.matmul(per_run, data[None, :, :, None])[..., 0]
    return per_run, gram, rhs


def all_runs_fit(weights: np.ndarray, gram: np.ndarray, rhs: np.ndarray) -> tuple:
    """The fits to all runs, one per weighting of ``weights`` (weighting, run), from each run's
    normal equations (:func:`normal_equations`): the coefficients (frequency, weighting, column)
    and the right-hand sides (the same shape).  A ridge of 1e-10 of the mean diagonal keeps the
    equations solvable."""
    A = np.einsum("wk,fkcd->fwcd", weights, gram)
    b = np.einsum("wk,fkc->fwc", weights, rhs)
    A = A + (1e-10 * np.trace(A, axis1=2, axis2=3) / A.shape[2])[..., None, None] * np.eye(A.shape[2])
    return np.linalg.solve(A, b[..., None])[..., 0], b


def leave_one_out_fits(weights: np.ndarray, gram: np.ndarray, rhs: np.ndarray) -> tuple:
    """For every weighting of ``weights``, the fit to all runs and with each run left out (the sum
    of the runs' shares minus the run's): the coefficients and the right-hand sides, shapes
    (f, weighting, 1 + run, col).  The same ridge as :func:`all_runs_fit`."""
    w = weights
    share_A = np.einsum("wk,fkcd->fwkcd", w, gram)                          # (f, weighting, run, col, col)
    share_b = np.einsum("wk,fkc->fwkc", w, rhs)
    A = share_A.sum(2, keepdims=True) - np.concatenate([np.zeros_like(share_A[:, :, :1]), share_A], axis=2)
    b = share_b.sum(2, keepdims=True) - np.concatenate([np.zeros_like(share_b[:, :, :1]), share_b], axis=2)
    ridge = 1e-10 * np.trace(A, axis1=3, axis2=4) / A.shape[3]
    A = A + ridge[..., None, None] * np.eye(A.shape[3])
    return np.linalg.solve(A, b[..., None])[..., 0], b


def explain(cols: np.ndarray, data: np.ndarray, weights: np.ndarray, run_power: np.ndarray, residual: bool,
            leave_out: bool = True) -> np.ndarray:
    """Misfits of the model columns ``cols`` (frequency, run, column, sample) on the fitted stretch.

    The share of the weighted data power (``run_power`` per run, weighted by ``weights``) that each
    fit leaves unexplained: shape (frequency, weighting, 1 + run) for the fit to all runs and with
    each run left out; without ``leave_out`` only the fits to all runs (shape (frequency,
    weighting, 1)).  With ``residual``: what the noise-weighted fit to all runs leaves of each run's
    data instead, (frequency, run, sample), in the data's units.
    """
    power = weights @ run_power
    per_run, gram, rhs = normal_equations(cols, data)
    w = weights                                                              # (weighting, run)
    if not leave_out and not residual:
        coef, b = all_runs_fit(weights, gram, rhs)
        explained = np.sum(coef * b, axis=2)
        return (np.maximum(power[None] - explained, 0.0) / power[None])[..., None]
    leave = np.concatenate([np.zeros((w.shape[0], 1)), w], axis=1)         # what each fit leaves out
    yy = power[:, None] - leave * np.concatenate([[0.0], run_power])[None, :]   # (weighting, 1 + run)
    coef, b = leave_one_out_fits(weights, gram, rhs)                        # (f, weighting, 1 + run, col)
    if residual:
        return data[None] - np.einsum("fc,fkci->fki", coef[:, 0, 0], per_run)
    explained = np.sum(coef * b, axis=3)
    return np.maximum(yy[None] - explained, 0.0) / yy[None]
