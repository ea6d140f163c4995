"""The first bending mode's response to moving loads: moving forces, and moving masses too.

Pure functions of arrays: loads sampled on each run's time grid (one step per run, s), the
mode's frequencies (Hz) and damping ratio; the response is the modal coordinate for a unit
modal mass (m·kg per N of load).
"""

from __future__ import annotations

import functools

import numpy as np

from ishm.numerics import fast_length

__all__ = ["modal_response", "moving_mass_response"]

#: The most memory, bytes, the transfer functions kept for :func:`modal_response` take.
_TRANSFERS_BYTES = 32 * 2 ** 20


def modal_response(loads: np.ndarray, steps_s: np.ndarray, freqs_hz: np.ndarray, zeta: float,
                   transfers: dict | None = None) -> np.ndarray:
    """Response of q'' + 2ζωq' + ω²q = p(t) from rest, for every run and frequency (0 < ζ < 1).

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
    phase that the fitted T(f) absorbs).  The convolution is evaluated exactly
    by FFT: the loads padded to N ≥ 2·n_t − 1 samples, times the closed-form DFT
    of h cut at n_t samples (a geometric sum in the pole z = exp((−ζω + iω_d)·dt)),
    so no sample wraps round.  ``transfers``, a dict the caller keeps, holds each
    frequency's DFT for the next call with the same steps, damping and length
    (they do not depend on the loads).
    """
    freqs_hz = np.asarray(freqs_hz, dtype=float)
    steps_s = np.asarray(steps_s, dtype=float)
    if steps_s.ndim == 2:                       # steps that change along each run's grid
        n_load = loads.shape[0] // steps_s.shape[0]
        return moving_mass_response(loads, np.zeros(loads.shape), np.tile(steps_s, (n_load, 1)), freqs_hz, zeta)
    n_run = steps_s.size
    n_load, n_t = loads.shape[0] // n_run, loads.shape[1]
    n_fft = fast_length(max(2 * n_t - 1, 1))
    transfer = _transfers(freqs_hz, steps_s, zeta, n_t, n_fft, transfers)            # (f, run, bin)
    spectra = np.fft.rfft(loads, n_fft).reshape(n_load, n_run, -1)
    q = np.fft.irfft(transfer[:, None] * spectra[None], n_fft)[..., :n_t]           # (f, load, run, t)
    return q.reshape(freqs_hz.size, n_load * n_run, n_t)


def _transfers(freqs_hz: np.ndarray, steps_s: np.ndarray, zeta: float, n_t: int, n_fft: int,
               kept: dict | None) -> np.ndarray:
    """The real FFT (bins 0 … n_fft/2) of each frequency's (Hz) and run's sampled impulse response
    dt·h(k·dt), k < ``n_t``, zero up to ``n_fft``: (frequency, run, bin), s² per unit modal mass.

    dt·h(k·dt) = dt·Im(z^k)/ω_d with z = exp(−σ + iθ), σ = ζω·dt, θ = ω_d·dt; with
    w = exp(−2πi·bin/n_fft) the geometric sums of z^k and z̄^k give its DFT, n = ``n_t``:
    dt/ω_d · (Im z − Im z^n·w^(n−1) + |z|²·Im z^(n−1)·w^n) / (2·(1 − Re z) − 4·sin²(π·bin/n_fft)
    + (|z|² − 1)·w), the denominator (1 − zw)(1 − z̄w)/w written with no difference of nearly
    equal numbers where z and w are near 1 (a fine grid); real coefficients of the powers of w,
    one matrix product each.  ``kept`` (or None) holds them by frequency for the same steps,
    damping and lengths.
    """
    if kept is None:
        kept = {}
    key = (steps_s.tobytes(), float(zeta), n_t, n_fft)
    found = {f: kept.get((key, f)) for f in freqs_hz.tolist()}     # (threads may share ``kept``: read once)
    missing = [f for f, transfer in found.items() if transfer is None]
    if missing:
        w = 2 * np.pi * np.asarray(missing)[:, None]
        wd = w * np.sqrt(1.0 - zeta * zeta)
        sigma, theta = zeta * w * steps_s, wd * steps_s                              # (f, run)
        z = np.exp(-sigma + 1j * theta)
        z_n1 = np.exp((n_t - 1) * (-sigma + 1j * theta))
        z_abs2 = np.exp(-2.0 * sigma)
        numerator = np.stack([z.imag, -(z_n1 * z).imag, z_abs2 * z_n1.imag], axis=-1) * (steps_s / wd)[..., None]
        one_less_re_z = -np.expm1(-sigma) + 2.0 * np.exp(-sigma) * np.sin(0.5 * theta) ** 2   # 1 − Re z
        denominator = np.stack([2.0 * one_less_re_z, np.expm1(-2.0 * sigma)], axis=-1)
        of_numerator, of_denominator, sine2 = _rotations(n_t, n_fft)
        transfer = (numerator @ of_numerator).view(complex)                           # (f, run, bin)
        below = (denominator @ of_denominator).view(complex)
        below.real -= sine2
        transfer /= below
        if len(kept) + len(missing) > _TRANSFERS_BYTES // (16 * steps_s.size * transfer.shape[-1]):
            kept.clear()                            # bounded: start afresh
        for j, f in enumerate(missing):
            found[f] = kept[(key, f)] = transfer[j]
    return np.array([found[f] for f in freqs_hz.tolist()])


@functools.lru_cache(maxsize=16)
def _rotations(n_t: int, n_fft: int) -> tuple:
    """At the real FFT's bins, the powers of w = exp(−2πi·bin/n_fft) as real rows (real and imaginary
    parts interleaved; read-only): (1, w^(n−1), w^n) for the numerator, (1, w) for the denominator,
    n = ``n_t``; and 4·sin²(π·bin/n_fft)."""
    bins = np.arange(n_fft // 2 + 1)

    def rows(powers):
        return np.exp(-2j * np.pi * (bins * np.array(powers)[:, None] % n_fft) / n_fft).view(float)

    out = rows([0, n_t - 1, n_t]), rows([0, 1]), 4.0 * np.sin(np.pi * bins / n_fft) ** 2
    for array in out:
        array.setflags(write=False)
    return out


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

