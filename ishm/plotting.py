"""Figures.  The only module that imports matplotlib (lazily, Agg backend when headless).

Every function takes result objects or arrays, accepts ``ax=None`` and returns
the figure.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_time_history", "plot_spectra", "plot_identification", "plot_scalogram",
           "write_identification_figures"]

_KIND_COLOURS = {"on-bridge": "tab:orange", "approach": "tab:blue", "free-decay": "tab:green"}


def _axes(ax, figsize=(9, 4)):
    import matplotlib

    if ax is None:
        if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo"):
            try:
                import matplotlib.pyplot as plt  # noqa: F401
            except ImportError:  # pragma: no cover
                matplotlib.use("Agg")
        from matplotlib.figure import Figure

        fig = Figure(figsize=figsize, layout="constrained")
        ax = fig.add_subplot()
        return fig, ax
    return ax.figure, ax


def plot_time_history(crossing, channels, windows=(), *, ax=None, title=None):
    """Channels of a crossing over time, with windows shaded (units of the channels)."""
    fig, ax = _axes(ax)
    t = crossing.times_s
    for name in channels:
        ch = crossing.channel(name)
        ax.plot(t, crossing.samples(name), lw=0.6, label=f"{name} [{ch.units}]")
    seen = set()
    for w in windows:
        label = None if w.kind in seen else w.kind
        seen.add(w.kind)
        ax.axvspan(w.start_s, w.end_s, color=_KIND_COLOURS.get(w.kind, "grey"), alpha=0.15, label=label)
        if w.bogie is not None:
            ax.text(0.5 * (w.start_s + w.end_s), 0.98, f"b{w.bogie}", transform=ax.get_xaxis_transform(),
                    ha="center", va="top", fontsize=7)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("signal")
    ax.legend(loc="upper right", fontsize=7)
    if title:
        ax.set_title(title)
    return fig


def plot_spectra(curves, *, lines=(), bands=(), ax=None, fmax_hz=None, title=None, ylabel="amplitude"):
    """Spectra ``curves = [(f_hz, values, label, style_dict), ...]`` with marker lines and bands.

    ``lines``: ``[(frequency_hz, label, colour), ...]``; ``bands``:
    ``[(low_hz, high_hz, label, colour), ...]``.
    """
    fig, ax = _axes(ax)
    for f, y, label, style in curves:
        ax.plot(f, y, label=label, **(style or {}))
    for lo, hi, label, colour in bands:
        ax.axvspan(lo, hi, color=colour, alpha=0.15, label=label)
    for f0, label, colour in lines:
        ax.axvline(f0, color=colour, ls="--", lw=1, label=label)
    if fmax_hz:
        ax.set_xlim(0, fmax_hz)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=7)
    if title:
        ax.set_title(title)
    return fig


# --------------------------------------------------------------------------- speed-frequency maps
def plot_speed_frequency_map(fmap, *, ax=None, overlays=True, fmax_hz=None, cmap="viridis", log=False,
                             orders=3, speed_orders=5, title=None):
    """Speed–frequency map (Reiterer et al. 2023, Figs. 6–11) as a colour image.

    Parameters
    ----------
    fmap : ishm.maps.SpeedFrequencyMap
        The map: speed (km/h) on x, frequency (Hz) on y, spectrum value as colour.
    ax : matplotlib Axes, optional
        Axes to draw into; a new figure (no display needed) when ``None``.
    overlays : bool, default True
        Draw what :func:`ishm.maps.map_overlays` knows: dashed excitation
        lines ``i·v/s``, the bridge frequency n1 (horizontal line), bogie and
        car-body bands (shaded), resonance speeds (dotted verticals) and
        cancellation speeds (dash-dotted verticals).
    fmax_hz : float, optional
        Upper frequency limit of the plot, Hz; default the map's.
    cmap : str, default "viridis"
        Matplotlib colour map.
    log : bool, default False
        Logarithmic colour scale (three decades below the maximum).
    orders, speed_orders : int or iterable of int
        Orders of the excitation lines and of the resonance/cancellation speeds.
    title : str, optional
        Axes title; default channel, window, spectrum and normalisation.

    Returns
    -------
    matplotlib.figure.Figure
        The figure, with a colour bar labelled with units and normalisation.
    """
    from matplotlib import patheffects
    from matplotlib.colors import LogNorm, Normalize

    from ishm.maps import map_overlays

    fig, ax = _axes(ax, figsize=(9, 5))
    v, f, a = fmap.speeds_kmh, fmap.frequencies_hz, fmap.amplitude
    ftop = float(f[-1]) if fmax_hz is None else float(fmax_hz)
    sel = f <= ftop + 1e-12
    if np.count_nonzero(sel) < 2:
        from ishm.errors import ParameterError

        raise ParameterError(f"fmax_hz={fmax_hz!r} leaves fewer than 2 frequency bins of the map to plot")
    f, a = f[sel], a[:, sel]
    amax = float(np.max(a)) if a.size else 1.0
    if log:
        hi = amax if amax > 0 else 1.0
        norm = LogNorm(vmin=hi * 1e-3, vmax=hi, clip=True)
        a = np.clip(a, hi * 1e-3, None)
    else:
        norm = Normalize(vmin=0.0, vmax=amax if amax > 0 else 1.0)
    if v.size == 1:   # one speed: a column 1 km/h wide
        df = float(f[1] - f[0]) if f.size > 1 else 1.0
        f_edges = np.append(f - 0.5 * df, f[-1] + 0.5 * df)
        mesh = ax.pcolormesh(np.array([v[0] - 0.5, v[0] + 0.5]), f_edges, a.T, cmap=cmap, norm=norm,
                             shading="flat", rasterized=True)
    else:
        mesh = ax.pcolormesh(v, f, a.T, cmap=cmap, norm=norm, shading="nearest", rasterized=True)
    cbar = fig.colorbar(mesh, ax=ax)
    cbar.set_label(fmap.value_label)
    x0, x1 = ax.get_xlim()
    if overlays:
        ov = map_overlays(fmap, orders=orders, speed_orders=speed_orders)
        xs = np.array([x0, x1])
        styles = ("--", (0, (5, 2, 1, 2)), (0, (2, 2)), (0, (8, 3)))
        outline = [patheffects.Stroke(linewidth=2.4, foreground="black", alpha=0.6), patheffects.Normal()]
        for k, line in enumerate(ov["excitation"]):
            # i·v/s is a straight line through the origin: extend it over the whole x range
            slope_hz_per_kmh = float(line["frequencies_hz"][-1] / line["speeds_kmh"][-1])
            ax.plot(xs, slope_hz_per_kmh * xs, color="white", lw=1.2, ls=styles[k % len(styles)],
                    label=f"excitation {line['label']}", path_effects=outline)
        for band, colour, name in ((ov["bogie_band"], "tab:orange", "bogie"),
                                   (ov["carbody_band"], "tab:pink", "car body")):
            for b in band:
                ax.axhspan(b["low_hz"], b["high_hz"], facecolor=colour, alpha=0.25, edgecolor=colour,
                           lw=0.8, label=f"{name} {b['label']}")
        for b in ov["bridge_frequency"]:
            ax.axhline(b["frequency_hz"], color="red", lw=1.3, label=f"bridge {b['label']}")
        for k, s in enumerate(ov["resonance_speeds"]):
            ax.axvline(s["speed_kmh"], color="red", ls=":", lw=1.3,
                       label="resonance speeds s·n1/i" if k == 0 else None)
            ax.text(s["speed_kmh"], 1.0, f"crit,{s['order']}", transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=7, color="red")
        for k, s in enumerate(ov["cancellation_speeds"]):
            ax.axvline(s["speed_kmh"], color="cyan", ls="-.", lw=1.1,
                       label="cancellation speeds 2L·n1/(2i+1)" if k == 0 else None)
            ax.text(s["speed_kmh"], 1.0, f"canc,{s['order']}", transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=7, color="darkcyan")
        if ax.get_legend_handles_labels()[0]:
            # below the axes, so that it hides no part of the map
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncols=4, fontsize=7, frameon=False)
    ax.set_xlim(x0, x1)
    ax.set_ylim(float(f[0]), float(f[-1]))
    ax.set_xlabel("train speed [km/h]")
    ax.set_ylabel("frequency [Hz]")
    if title is None:
        kind = "amplitude spectrum" if fmap.spectrum == "amplitude" else "PSD"
        title = f"{fmap.channel}, {fmap.window}: {kind} ({fmap.window_function}), normalisation {fmap.normalisation}"
    ax.set_title(title, fontsize=9, pad=12)
    return fig


__all__.append("plot_speed_frequency_map")


def plot_identification(result, *, ax=None):
    """The campaign evidence spectrum of an :class:`ishm.identify.Identification`, with the estimate
    (the loaded answer on the spectrum of the loaded bridge, and the unloaded n1 when that is the answer)."""
    from ishm.identification import LOADED

    fig, ax = _axes(ax)
    f, y = result.spectrum_f_hz, result.spectrum
    model = result.method == "cross-run-model"
    if y is not None:
        ax.plot(f, y, color="k", lw=1.2,
                label="bridge model fitted to all runs" if model else "campaign evidence (sum of runs)")
    lo, hi = result.band_hz
    ax.axvspan(lo, hi, color="tab:blue", alpha=0.06, label="search band")
    if not model:      # (the model's evidence is the fit over all runs, not per-run peaks)
        for r in result.runs:
            if r.peak_hz is not None:
                ax.axvline(r.peak_hz, color="tab:green" if r.consistent else "tab:grey", lw=0.8, ls=":")
    # the spectrum is of the loaded bridge: its answer is marked there, and an unloaded n1 beside it
    ld = result.loaded
    if ld["frequency_hz"] is not None:
        ax.axvspan(ld["frequency_hz"] - ld["uncertainty_hz"], ld["frequency_hz"] + ld["uncertainty_hz"],
                   color="tab:red", alpha=0.3,
                   label=f"{'loaded ' if result.refers_to != LOADED else ''}{ld['frequency_hz']:.3f} ± "
                         f"{ld['uncertainty_hz']:.3f} Hz")
    elif ld["candidate_hz"] is not None and ld["candidate_uncertainty_hz"] is not None:
        ax.axvspan(ld["candidate_hz"] - ld["candidate_uncertainty_hz"],
                   ld["candidate_hz"] + ld["candidate_uncertainty_hz"], color="tab:grey", alpha=0.25,
                   label=f"refused candidate {ld['candidate_hz']:.2f} ± {ld['candidate_uncertainty_hz']:.2f} Hz")
    if result.refers_to != LOADED and result.frequency_hz is not None:
        ax.axvline(result.frequency_hz, color="tab:blue", lw=1.5, ls="--",
                   label=f"unloaded n1 {result.frequency_hz:.3f} ± {result.uncertainty_hz:.3f} Hz")
    if result.frequency_hz is not None:
        title = (f"identified {result.frequency_hz:.3f} Hz"
                 f"{'' if result.refers_to == LOADED else ' unloaded'} ({result.method})")
    else:
        reason = result.reason if len(result.reason) <= 110 else result.reason[:107] + "…"
        title = f"not identified: {reason}"
    ax.set_xlim(0, hi * 1.15)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("share of the cross-run residual explained" if model else "bridge evidence power (normalised)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    return fig


def plot_scalogram(scalogram, *, t0_s=0.0, windows=(), ax=None, title=None):
    """Wavelet amplitude (√power) over time and frequency, with windows marked."""
    fig, ax = _axes(ax)
    amp = np.sqrt(scalogram.power)
    mesh = ax.pcolormesh(t0_s + scalogram.time_s, scalogram.frequency_hz, amp, shading="auto", cmap="magma")
    fig.colorbar(mesh, ax=ax, label="wavelet amplitude [m/s²]")
    for w in windows:
        ax.axvline(w.start_s, color="w", lw=0.8, ls="--")
        ax.axvline(w.end_s, color="w", lw=0.8, ls="--")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("frequency [Hz]")
    if title:
        ax.set_title(title)
    return fig


def write_identification_figures(result, crossings, folder, *, files=None, fmax_hz=None) -> list:
    """Write the figures a reader of an identification wants into ``folder``; return their paths.

    - ``identification.png``: the evidence spectrum and the estimate;
    - per crossing, ``<name>_time.png``: the first bogie channel (and a bridge
      channel if recorded) over time with that bogie's approach and on-bridge
      windows shaded; ``<name>_spectra.png``: its spectra on the bridge and on
      the approach with n1 (if identified) and the excitation lines v·i/s;
      ``<name>_scalogram.png``: its wavelet scalogram;
    - ``map_<channel>.png`` and ``.npz``: the speed–frequency map of that
      channel when the crossings cover three or more speeds.
    """
    from pathlib import Path

    from ishm.maps import speed_frequency_map
    from ishm.spectral import amplitude_spectrum, scalogram
    from ishm.identification import LOADED
    from ishm.windows import approach_window, bogie_window

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []

    def save(fig, name):
        path = folder / name
        fig.savefig(path, dpi=120)
        written.append(path)

    save(plot_identification(result), "identification.png")
    lo, hi = result.band_hz
    top = fmax_hz or 1.2 * hi
    names = list(files) if files is not None else [f"run{i + 1}" for i in range(len(crossings))]
    first = None
    for c, name in zip(crossings, names):
        stem = Path(name).stem
        bogie_ch = [ch for ch in c.channels if ch.body == "bogie" and ch.quantity == "acceleration"]
        if not bogie_ch:
            continue
        ch = bogie_ch[0]
        first = first or ch.name
        try:
            w_on, w_app = bogie_window(c, ch.index), approach_window(c, ch.index)
        except Exception:  # noqa: BLE001 - a crossing without windows still gets its scalogram
            w_on = w_app = None
        bridge = [b.name for b in c.find_channels(body="bridge", quantity="acceleration")][:1]
        windows = [w for w in (w_app, w_on) if w is not None and w.covered_by(c)]
        save(plot_time_history(c, [ch.name] + bridge, windows, title=f"{stem}: {c.speed_kmh:g} km/h"),
             f"{stem}_time.png")
        curves = []
        for w, label, style in ((w_on, "on the bridge", None), (w_app, "approach", {"ls": ":"})):
            if w is not None and w.covered_by(c):
                f, a = amplitude_spectrum(c.samples(ch.name)[w.indices(c)], c.fs_hz, pad_to_resolution_hz=0.02)
                curves.append((f, a, label, style))
        if curves:
            lines = []
            seen = result.loaded["frequency_hz"]          # what the bogies see: the loaded bridge
            if seen is not None:
                lines.append((seen, f"identified {seen:.2f} Hz" if result.refers_to == LOADED else
                              f"loaded {seen:.2f} Hz", "k"))
            s = c.train.bogie_spacing_m if c.train is not None else None
            if s and c.speed_m_s:
                lines += [(i * c.speed_m_s / s, "v·i/s" if i == 1 else None, "tab:orange")
                          for i in range(1, int(top * s / c.speed_m_s) + 1)]
            save(plot_spectra(curves, lines=lines, fmax_hz=top, title=f"{ch.name} at {c.speed_kmh:g} km/h",
                              ylabel=f"amplitude [{ch.units}]"), f"{stem}_spectra.png")
        sc = scalogram(c.samples(ch.name), c.fs_hz, frequencies_hz=np.linspace(max(0.5, lo / 2), top, 60))
        save(plot_scalogram(sc, t0_s=c.t0_s, windows=[w for w in (w_on,) if w is not None],
                            title=f"{ch.name} at {c.speed_kmh:g} km/h"), f"{stem}_scalogram.png")
    speeds = {c.speed_kmh for c in crossings}
    if first is not None and len(speeds) >= 3 and all(first in c.channel_names for c in crossings):
        fmap = speed_frequency_map(crossings, first, fmax_hz=top, normalisation="per-speed")
        fmap.to_npz(folder / f"map_{first}.npz")
        save(plot_speed_frequency_map(fmap, fmax_hz=top), f"map_{first}.png")
    return written
