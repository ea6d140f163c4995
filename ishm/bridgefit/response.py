"""The first bending mode's response to moving loads: moving forces, and moving masses too.

Pure functions of arrays: loads sampled on each run's time grid (one step per run, s), the
mode's frequencies (Hz) and damping ratio; the response is the modal coordinate for a unit
modal mass (m·kg per N of load).
"""

from __future__ import annotations

import numpy as np

__all__ = ["modal_response", "moving_mass_response"]

#: The most memory, bytes, the powers of z kept for :func:`modal_response` take.
_POWERS_BYTES = 64 * 2 ** 20


def modal_response(loads: np.ndarray, steps_s: np.ndarray, freqs_hz: np.ndarray, zeta: float,
                   powers: dict | None = None) -> np.ndarray:
    """Response of q'' + 2ζωq' + ω²q = p(t) from rest, for every run and frequency.

    ``loads`` (run, t) is p sampled at each run's step ``steps_s`` (s); the
    result is (frequency, run, t).  ``loads`` may also stack several loads of
    the same runs, (load·run, t), the steps given once per run; or, for runs whose speed
    changes, each step of each run (run, t), s: step n the time from sample n − 1 to sample n
    (then q[n] = Σ_{m≤n} dt_m·h(t_n − t_m)·p[m], computed by :func:`moving_mass_response`).  The
    impulse-invariant discretisation:
    q[n] = Σ_{m<n} dt·h((n−m)·dt)·p[m] with h(t) = exp(−ζωt)·sin(ω_d t)/ω_d
    the exact impulse response (poles exp(s·dt), so the frequency and damping
    are exact; the bridge fit's grid gives at least nine steps per period at
    the band's top, and the discretisation's small input delay is a smooth
    phase that the fitted T(f) absorbs).  The convolution is the complex
    first-order recursion s[n] = z·s[n−1] + p[n], z = exp((−ζω + iω_d)·dt),
    q = dt·Im(s)/ω_d, evaluated blockwise: a cumulative sum of p·z^(−i)
    within each block (short enough that |z|^(−i) stays below e²) and the
    carries between blocks by the recursion itself.  ``powers``, a dict the
    caller keeps, holds each frequency's powers of z for the next call with
    the same steps and damping (they do not depend on the loads).
    """
    freqs_hz = np.asarray(freqs_hz, dtype=float)
    w = 2 * np.pi * freqs_hz[:, None]
    steps_s = np.asarray(steps_s, dtype=float)
    if steps_s.ndim == 2:                       # steps that change along each run's grid
        n_load = loads.shape[0] // steps_s.shape[0]
        return moving_mass_response(loads, np.zeros(loads.shape), np.tile(steps_s, (n_load, 1)), freqs_hz, zeta)
    dt = steps_s[None, :]
    n_f, n_run = w.shape[0], steps_s.size
    n_load, n_t = loads.shape[0] // n_run, loads.shape[1]
    block = int(np.clip(2.0 / max(float(np.max(zeta * w * dt)), 1e-12), 1, 256))
    n_blocks = -(-n_t // block)
    zi, zi_inv, z = _powers(freqs_hz, steps_s, zeta, block, powers)
    zi1 = (zi * z[..., None])[:, None, :, None, :]                             # z^(i+1)
    zi, zi_inv = zi[:, None, :, None, :], zi_inv[:, None, :, None, :]
    p = np.zeros((loads.shape[0], n_blocks * block))
    p[:, :n_t] = loads
    p = p.reshape(n_load, n_run, n_blocks, block)
    # p·z^(−i) (f, load, run, block, i): p is real, its products with z^(−i)'s real and imaginary parts
    local = np.empty((n_f, n_load, n_run, n_blocks, block), dtype=complex)
    np.multiply(p[None], zi_inv.real, out=local.real)
    np.multiply(p[None], zi_inv.imag, out=local.imag)
    np.cumsum(local, axis=4, out=local)
    local *= zi
    carry = np.zeros((n_f, n_load, n_run, 1), dtype=complex)
    for j in range(n_blocks):                   # s in block j = local + z^(i+1)·(s at the end of block j−1)
        local[:, :, :, j] += zi1[:, :, :, 0] * carry
        carry = local[:, :, :, j, -1:]
    s = local.reshape(n_f, n_load, n_run, n_blocks * block)[..., :n_t]
    wd = w * np.sqrt(1.0 - zeta * zeta)
    return (s.imag * (dt / wd)[:, None, :, None]).reshape(n_f, n_load * n_run, n_t)


def _powers(freqs_hz: np.ndarray, steps_s: np.ndarray, zeta: float, block: int, kept: dict | None) -> tuple:
    """z^i and z^(−i) for i < ``block`` (shape (frequency, step, i) each) and z (frequency, step) of
    each frequency (Hz) and step (s), z = exp((−ζω + iω_d)·dt); ``kept`` (or None) holds them by
    frequency for the same steps, damping and block."""
    if kept is None:
        kept = {}
    key = (steps_s.tobytes(), float(zeta), block)
    found = {f: kept.get((key, f)) for f in freqs_hz.tolist()}     # (threads may share ``kept``: read once)
    missing = [f for f, powers in found.items() if powers is None]
    if missing:
        w = 2 * np.pi * np.asarray(missing)[:, None]
        wd = w * np.sqrt(1.0 - zeta * zeta)
        log_z = (-zeta * w + 1j * wd) * steps_s[None, :]                               # (f, step)
        zi = np.exp(log_z[..., None] * np.arange(block))                                # z^i, (f, step, i)
        zi_inv, z = 1.0 / zi, np.exp(log_z)
        if len(kept) + len(missing) > _POWERS_BYTES // (32 * steps_s.size * block):
            kept.clear()                            # bounded: start afresh
        for j, f in enumerate(missing):
            found[f] = kept[(key, f)] = (zi[j], zi_inv[j], z[j])
    rows = [found[f] for f in freqs_hz.tolist()]
    return tuple(np.array([r[m] for r in rows]) for m in range(3))


def moving_mass_response(loads: np.ndarray, added: np.ndarray, steps_s: np.ndarray, freqs_hz: np.ndarray,
                         zeta: float) -> np.ndarray:
    """Response of (1 + a(t))·q'' + 2ζωq' + ω²q = p(t) from rest: the first mode carrying moving masses.

    ``added`` (run, t) is a(t) = Σ_a m_a·φ²(x_a(t)) over the modal mass, the wheelsets' added
    modal mass at each step, or (frequency, run, t) one a(t) per frequency; ``loads``, ``steps_s`` and
    the result as in :func:`modal_response` (``steps_s`` per run, or per step of each run: (run, t), s),
    which this equals for a = 0.  With the coefficients frozen over a step (the mass changes
    over an axle's passage, many steps), the pole of step n is z_n = exp((−σ_n + iω_n)·dt) with
    ω_n² + σ_n² = ω²/(1 + a_n), σ_n = ζω/(1 + a_n), and the load p_n/(1 + a_n); the recursion
    s[n] = z_n·s[n−1] + p_n/(1 + a_n), q = dt·Im(s)/ω_n, is evaluated blockwise with the
    cumulative sums of log z_n (within a block the damping's growth stays below e²).  Carrying
    s unchanged while ω_n changes is exact only for a constant mass: against an accurate ODE
    solution, one axle crossing in 1 s, the waveform is off by 0.4 % of its peak at a = 0.05 and
    1.5 % at a = 0.2, the frequency the fit finds by < 0.1 %.  The convective terms of a moving
    mass (a′·q′, m·v²·φ·φ″·q) are left out.
    """
    w = 2 * np.pi * np.asarray(freqs_hz, dtype=float)[:, None, None]
    added = np.asarray(added, dtype=float)
    one_a = 1.0 + (added if added.ndim == 3 else added[None])                   # (1 or f, run, t)
    sigma = zeta * w / one_a
    wd = np.sqrt(np.maximum(w * w / one_a - sigma * sigma, 0.0))                # (f, run, t)
    steps_s = np.asarray(steps_s, dtype=float)
    varying = steps_s.ndim == 2
    dt = steps_s[None] if varying else steps_s[None, :, None]                  # (1, run, t or 1)
    n_t = loads.shape[1]
    block = int(np.clip(2.0 / max(float(np.max(zeta * w * dt)), 1e-12), 1, 256))
    n_blocks = -(-n_t // block)
    pad = n_blocks * block - n_t
    log_z = np.pad((-sigma + 1j * wd) * dt, ((0, 0), (0, 0), (0, pad)))
    # with steps that change, each load is an impulse of its own step's length (below, the
    # response is not scaled by one step)
    p = np.pad(loads[None] * (dt if varying else 1.0) / one_a, ((0, 0), (0, 0), (0, pad)))
    shape = log_z.shape[:2] + (n_blocks, block)
    R = np.cumsum(log_z.reshape(shape), axis=3)                                 # Z_n − Z_(block start − 1)
    growth = np.exp(R)
    local = p.reshape(p.shape[:2] + (n_blocks, block)) / growth
    np.cumsum(local, axis=3, out=local)
    carry = np.zeros(shape[:2], dtype=complex)
    for j in range(n_blocks):                   # s = exp(R)·(s at the end of block j−1 + Σ exp(−R_m)·p_m)
        local[:, :, j] = growth[:, :, j] * (local[:, :, j] + carry[..., None])
        carry = local[:, :, j, -1]
    s = local.reshape(shape[:2] + (n_blocks * block,))[..., :n_t]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(wd > 0, s.imag * (1.0 if varying else dt) / wd, 0.0)

