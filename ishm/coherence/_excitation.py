"""The axle excitation of the bridge, known from the axle pattern, and its coherence with a response."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from ishm.coherence._pair import CoherenceResult, _coherence, _window_slice
from ishm.coherence._significance import DEFAULT_ALPHA
from ishm.crossing import Crossing
from ishm.errors import ParameterError
from ishm.messages import plain
from ishm.speeds import KMH_PER_M_S, _orders, _positive
from ishm.windows import Window

#: Kinds of axle excitation (see :func:`axle_excitation`).
EXCITATION_KINDS = ("modal-load", "impulses")
_AT_NAMES = ("entry", "midspan", "exit")


def _check_mode(mode: Any) -> int:
    if isinstance(mode, (bool, np.bool_)) or not isinstance(mode, (int, np.integer)) or mode < 1:
        raise ParameterError(f"mode={plain(mode)} must be a bending mode number 1, 2, 3, ...")
    return int(mode)


def _check_kind(kind: Any) -> str:
    if kind not in EXCITATION_KINDS:
        raise ParameterError(f"kind={kind!r} must be one of {', '.join(map(repr, EXCITATION_KINDS))}")
    return kind


def _need_span(crossing: Crossing, what: str) -> float:
    if crossing.span_m is None:
        raise ParameterError(f"{what} needs the span: set span_m (m) for this crossing")
    return crossing.span_m


def _position(crossing: Crossing, at: Any) -> float:
    """Position x (m) on the bridge at which impulses are placed."""
    if at is None or at == "entry":
        return 0.0
    if isinstance(at, str):
        if at not in _AT_NAMES:
            raise ParameterError(
                f"at={plain(at)} must be 'entry', 'midspan', 'exit' or a position in m on the span"
            )
        L = _need_span(crossing, f"impulses at {at!r}")
        return 0.5 * L if at == "midspan" else L
    try:
        x = float(at)
    except (TypeError, ValueError):
        x = math.nan
    if isinstance(at, (bool, np.bool_)) or not math.isfinite(x):
        raise ParameterError(f"at={plain(at)} must be 'entry', 'midspan', 'exit' or a position in m on the span")
    L = _need_span(crossing, "impulses at a position")
    if not 0.0 <= x <= L:
        raise ParameterError(f"at={plain(at)} m must lie on the span, 0 <= x <= span_m = {L:g} m")
    return x


def axle_excitation(crossing: Crossing, *, kind: str = "modal-load", mode: int = 1,
                    at: str | float | None = None) -> np.ndarray:
    """The excitation implied by the axle pattern, sampled at the crossing's times.

    Axle ``j`` reaches the bridge's first support at ``t_j`` (from
    :meth:`Crossing.axle_entry_times_s`: entry time, speed, train geometry)
    and is at ``x_j(t) = v (t - t_j)`` (m) while on the span ``0 <= x_j <= L``.

    ``kind="modal-load"``
        The generalised force of bending mode ``i = mode`` produced by unit
        axle loads,

        .. math:: f_i(t) = \\sum_j \\varphi_i(x_j(t)), \\qquad
                  \\varphi_i(x) = \\sin(i \\pi x / L) \\text{ for } 0 \\le x \\le L,
                  \\; 0 \\text{ otherwise}.

        Dimensionless (N of generalised force per N of axle load).  For
        constant axle loads ``P`` the modal equation of the bridge is
        ``M q_i'' + C q_i' + K q_i = P f_i(t)``, so bridge responses are linear
        filters of ``f_i`` (exactly, for moving forces) — the input of the
        output/input coherence of Reiterer et al. (2023) §3.2.  Its spectrum
        has lines at the passing frequencies ``k v / s`` of a regular axle
        group spacing ``s``, weighted by the spectrum of one axle's half-sine
        pulse of duration ``L / v``.
    ``kind="impulses"``
        A train of unit pulses: 1 at the sample nearest the instant each axle
        passes the point ``at`` of the bridge (``"entry"``, the default:
        ``x = 0``; ``"midspan"``: ``L / 2``; ``"exit"``: ``L``; or a position
        in m), 0 elsewhere; axles falling on the same sample add, axles passing
        outside the record are dropped.  Dimensionless (axle count per sample).
        Its spectrum is the flat-topped comb of the axle pattern, without the
        span's pulse-shape weighting.

    Parameters
    ----------
    crossing : Crossing
        Needs ``speed_kmh``, ``entry_time_s`` and ``train``; ``span_m`` for
        ``"modal-load"`` and for impulses away from the entry.
    kind : {"modal-load", "impulses"}, default "modal-load"
        See above.
    mode : int, default 1
        Mode number ``i`` of the modal load (ignored for impulses).
    at : {"entry", "midspan", "exit"} or float, optional
        Where impulses are placed (only for ``kind="impulses"``).

    Returns
    -------
    ndarray, shape (n_samples,)
        Excitation at :attr:`Crossing.times_s`, dimensionless.

    Raises
    ------
    ishm.errors.ParameterError
        Missing speed, entry time, train or span; unknown ``kind``; bad
        ``mode`` or ``at``.
    """
    kind = _check_kind(kind)
    mode = _check_mode(mode)
    if kind == "modal-load" and at is not None:
        raise ParameterError("at= applies only to kind='impulses'; the modal load covers the whole span")
    t_in = crossing.axle_entry_times_s()
    v = crossing.speed_m_s
    t = crossing.times_s
    fs, t0, n = crossing.fs_hz, crossing.t0_s, crossing.n_samples
    out = np.zeros(n)
    if kind == "impulses":
        x_ref = _position(crossing, at)
        t_pass = t_in + x_ref / v
        idx = np.rint((t_pass - t0) * fs).astype(np.int64)
        idx = idx[(idx >= 0) & (idx < n)]
        np.add.at(out, idx, 1.0)
        return out
    L = _need_span(crossing, "the modal-load excitation")
    k = mode * np.pi / L
    for tj in t_in:
        i0 = max(0, math.floor((tj - t0) * fs) - 1)
        i1 = min(n, math.ceil((tj + L / v - t0) * fs) + 2)
        if i1 <= i0:
            continue
        x = v * (t[i0:i1] - tj)
        on = (x >= 0.0) & (x <= L)
        out[i0:i1] += np.where(on, np.sin(k * x), 0.0)
    return out


def excitation_coherence(
    crossing: Crossing,
    channel: str,
    *,
    kind: str = "modal-load",
    mode: int = 1,
    at: str | float | None = None,
    window: Window | None = None,
    nperseg: int | None = None,
    noverlap: int | None = None,
    nfft: int | None = None,
    taper: Any = "hann",
    detrend: str | None | bool = "constant",
    alpha: float = DEFAULT_ALPHA,
) -> CoherenceResult:
    """Coherence between a response channel and the axle excitation (output/input coherence).

    The input is :func:`axle_excitation` (``kind``, ``mode``, ``at``); the
    output a measured or simulated channel, e.g. ``bridge_mid`` or a bogie
    accelerometer.  High coherence at a frequency means the response there is
    a linear function of the axle excitation (Reiterer et al. 2023 §3.2).

    Parameters
    ----------
    crossing : Crossing
        Needs the run geometry (speed, entry time, train; span for the modal
        load).
    channel : str
        Response channel name.
    kind, mode, at
        See :func:`axle_excitation`.
    window, nperseg, noverlap, nfft, taper, detrend, alpha
        See :func:`channel_coherence`.

    Returns
    -------
    CoherenceResult
        ``channel_a`` is the channel, ``channel_b`` the excitation label
        (``"excitation:modal-load:mode=1"``, ``"excitation:impulses:at=entry"``);
        ``excitation`` records kind, mode and position.

    Raises
    ------
    ishm.errors.ParameterError
        As :func:`channel_coherence` and :func:`axle_excitation`, and when no
        axle excites the bridge inside the window.
    """
    x = crossing.samples(channel)
    e = axle_excitation(crossing, kind=kind, mode=mode, at=at)
    sl = _window_slice(crossing, window)
    if not np.any(e[sl] != 0.0):
        raise ParameterError(
            f"the {kind} excitation is zero throughout "
            + ("the record" if window is None else f"the {window.kind} window")
            + ": no axle is on the span (or passes the impulse point) there"
        )
    if kind == "impulses":
        where = "entry" if at is None else at
        label = f"excitation:impulses:at={where}"
        info = {"kind": kind, "mode": None, "at": where}
    else:
        label = f"excitation:modal-load:mode={mode}"
        info = {"kind": kind, "mode": int(mode), "at": None}
    return _coherence(crossing, x, e, sl, name_a=channel, name_b=label, window=window, nperseg=nperseg,
                      noverlap=noverlap, nfft=nfft, taper=taper, detrend=detrend, alpha=alpha,
                      excitation=info)


def excitation_frequencies(speed_kmh: float, spacing_m: float,
                           orders: int | Iterable[int] | None = None, *,
                           max_frequency_hz: float | None = None) -> np.ndarray:
    """Passing frequencies ``f_i = i v / s`` of regularly spaced axle groups, Hz.

    The frequencies at which axle groups (bogies, coaches) at spacing ``s``
    excite the bridge at speed ``v`` — the lines of the
    :func:`axle_excitation` spectrum.  Inverse of
    :func:`ishm.speeds.resonance_speeds`: ``f_i = n_1`` exactly at
    ``v = v_crit,i = s n_1 / i``.

    Parameters
    ----------
    speed_kmh : float
        Train speed, km/h (> 0).
    spacing_m : float
        Regular spacing ``s`` of the axle groups, m (> 0), e.g.
        ``crossing.train.bogie_spacing_m``.
    orders : int or iterable of int, optional
        Orders ``i >= 1``: an int ``n`` means ``1..n``; default ``1..10`` (as
        in :mod:`ishm.speeds`).
    max_frequency_hz : float, optional
        Keep only frequencies ``<= max_frequency_hz``.

    Returns
    -------
    ndarray
        Frequencies in Hz, by increasing order.
    """
    v = _positive(speed_kmh, "speed_kmh", "km/h") / KMH_PER_M_S
    s = _positive(spacing_m, "spacing_m", "m")
    fmax = math.inf if max_frequency_hz is None else _positive(max_frequency_hz, "max_frequency_hz", "Hz")
    f = np.array([i * v / s for i in _orders(orders)], dtype=float)
    return f[f <= fmax]

