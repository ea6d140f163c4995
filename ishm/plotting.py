"""Figures.  The only module that imports matplotlib (lazily, Agg backend when headless).

Every function takes result objects or arrays, accepts ``ax=None`` and returns
the figure.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_time_history", "plot_spectra", "plot_identification", "plot_scalogram",
           "write_identification_figures", "save_figure"]

_KIND_COLOURS = {"on-bridge": "tab:orange", "approach": "tab:blue", "free-decay": "tab:green"}
_WINDOW_TEXT = {"on-bridge": "on the bridge", "approach": "on the approach", "whole": "whole record"}


def save_figure(fig, path, *, dpi: int = 130):
    """Write ``fig`` to ``path`` under a temporary name and rename it, so a figure is complete or absent.

    The format is the suffix of ``path`` (``.png``, ``.pdf``, ``.svg``);
    ``dpi`` is the resolution of a raster format, dots per inch.  The folder
    of ``path`` must exist.  Returns ``path`` as a :class:`~pathlib.Path`.
    """
    from pathlib import Path

    from ishm.io.atomic import atomic_write

    path = Path(path)
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format=path.suffix[1:].lower(), dpi=dpi)
    return path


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


def _unit_text(units: str) -> str:
    """Units as printed on an axis: ``m/s2`` -> ``m/s²``."""
    import re

    return re.sub(r"(?<=[A-Za-z)])2\b", "²", units or "-")


def _quantity_label(quantity: str, units: str) -> str:
    """Axis label naming the quantity and its units, e.g. ``acceleration [m/s²]``."""
    name = quantity if quantity and quantity != "other" else "signal"
    return f"{name} [{_unit_text(units)}]"


def plot_time_history(crossing, channels, windows=(), *, ax=None, title=None):
    """Channels of a crossing over time, with windows shaded.

    The y axis names the channels' quantity and units from their metadata
    (``acceleration [m/s²]``); channels of a second quantity (e.g. a bridge
    displacement beside accelerations) go on a second y axis on the right.

    Raises
    ------
    ishm.errors.ParameterError
        If the channels hold more than two quantities (units).
    """
    fig, ax = _axes(ax)
    t = crossing.times_s
    groups = {}
    for name in channels:
        ch = crossing.channel(name)
        groups.setdefault((ch.quantity, ch.units), []).append(name)
    if len(groups) > 2:
        from ishm.errors import ParameterError

        raise ParameterError("plot_time_history draws at most two quantities (one per y axis); got "
                             + ", ".join(_quantity_label(q, u) for q, u in groups))
    axes = [ax] if len(groups) <= 1 else [ax, ax.twinx()]
    colours = iter(f"C{k}" for k in range(10))
    lines = []
    for target, ((quantity, units), names) in zip(axes, groups.items()):
        for name in names:
            lines += target.plot(t, crossing.samples(name), lw=0.6, color=next(colours), label=name)
        target.set_ylabel(_quantity_label(quantity, units))
    seen = set()
    for w in windows:
        label = None if w.kind in seen else w.kind
        seen.add(w.kind)
        ax.axvspan(w.start_s, w.end_s, color=_KIND_COLOURS.get(w.kind, "grey"), alpha=0.15, label=label)
        if w.bogie is not None:
            ax.text(0.5 * (w.start_s + w.end_s), 0.98, f"b{w.bogie}", transform=ax.get_xaxis_transform(),
                    ha="center", va="top", fontsize=7)
    ax.set_xlabel("time [s]")
    handles = lines + [h for h in ax.get_legend_handles_labels()[0] if h not in lines]
    ax.legend(handles=handles, loc="upper right", fontsize=7)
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
        Draw what :func:`ishm.maps.map_overlays` knows: the excitation lines
        ``i·v/d`` of every distance d of the train's axle pattern
        (:func:`ishm.maps.excitation_families`: bogie spacing s, bogie
        centres, wheelbase, axle gap), each family in its own colour and dash
        pattern; the bridge frequency n1 (horizontal line), bogie and car-body
        bands (shaded), resonance speeds (dotted verticals) and cancellation
        speeds (dash-dotted verticals).  Every family and every speed gets a
        label on the map, placed where its box overlaps no other (further
        orders only where there is room); the legend below the map names each
        family with its distance.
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
    ax.set_xlim(x0, x1)
    ax.set_ylim(float(f[0]), float(f[-1]))
    labels = _draw_map_overlays(ax, map_overlays(fmap, orders=orders, speed_orders=speed_orders)) if overlays else []
    ax.set_xlim(x0, x1)
    ax.set_ylim(float(f[0]), float(f[-1]))
    ax.set_xlabel("train speed [km/h]")
    ax.set_ylabel("frequency [Hz]")
    if title is None:
        kind = "amplitude spectrum" if fmap.spectrum == "amplitude" else "PSD"
        title = f"{fmap.channel}, {fmap.window}: {kind} ({fmap.window_function}), normalisation {fmap.normalisation}"
    ax.set_title(title, fontsize=9, pad=12)
    _place_labels(ax, labels)          # last: the layout no longer changes
    return fig


__all__.append("plot_speed_frequency_map")

#: Colour and dash pattern of each excitation family, in the order of ``excitation_families``.
_FAMILY_STYLES = (("white", (0, (6, 3))), ("orange", (0, (7, 2, 1.5, 2))), ("magenta", (0, (1.5, 1.5))),
                  ("lime", (0, (10, 3))), ("yellow", (0, (4, 1.5, 1.5, 1.5, 1.5, 1.5))),
                  ("lightskyblue", (0, (2, 3))))
#: Text gid prefixes of the map's labels (tests find them by these).
MAP_LABEL_GID = "ishm-map-label"


def _draw_map_overlays(ax, ov) -> list:
    """Lines, bands and legend of :func:`ishm.maps.map_overlays` on a map's axes (limits already set); returns
    the labels for :func:`_place_labels` (placed once the figure's layout is final)."""
    from matplotlib import patheffects

    x0, x1 = ax.get_xlim()
    xs = np.array([x0, x1])
    outline = [patheffects.Stroke(linewidth=2.6, foreground="black", alpha=0.6), patheffects.Normal()]
    labels = []           # (text, candidates [(x, y)], colour, required, gid)
    for k, fam in enumerate(ov["families"]):
        colour, dashes = _FAMILY_STYLES[k % len(_FAMILY_STYLES)]
        what = "s" if fam["key"] == "spacing" else "d"
        ax.plot(xs, np.full(2, np.nan), color=colour, lw=1.4, ls=dashes, path_effects=outline,
                label=f"i·v/{what}: {what} = {fam['distance_m']:g} m, {fam['name']}")
        first = True
        for line in fam["lines"]:
            # i·v/d is a straight line through the origin: draw it over the whole x range
            slope_hz_per_kmh = float(line["frequencies_hz"][-1] / line["speeds_kmh"][-1])
            ax.plot(xs, slope_hz_per_kmh * xs, color=colour, lw=1.2, ls=dashes, path_effects=outline)
            spots = _along_line(ax, slope_hz_per_kmh)
            if spots:
                labels.append((line["label"], spots, colour, first, f"{MAP_LABEL_GID}:family:{fam['distance_m']:g}"))
                first = False
    for band, colour, name in ((ov["bogie_band"], "tab:orange", "bogie"),
                               (ov["carbody_band"], "tab:pink", "car body")):
        for b in band:
            ax.axhspan(b["low_hz"], b["high_hz"], facecolor=colour, alpha=0.25, edgecolor=colour,
                       lw=0.8, label=f"{name} {b['label']}")
    for b in ov["bridge_frequency"]:
        ax.axhline(b["frequency_hz"], color="red", lw=1.3, label=f"bridge {b['label']}")
    rows = [0.965 - 0.065 * r for r in range(6)]          # rows of speed labels from the top, axes fraction
    for key, colour, ls, text, legend in (
            ("resonance_speeds", "red", ":", "crit", "resonance speeds s·n1/i"),
            ("cancellation_speeds", "cyan", "-.", "canc", "cancellation speeds 2L·n1/(2i+1)")):
        for k, sp in enumerate(ov[key]):
            ax.axvline(sp["speed_kmh"], color=colour, ls=ls, lw=1.3, label=legend if k == 0 else None)
            y0, y1 = ax.get_ylim()
            labels.append((f"{text},{sp['order']}", [(sp["speed_kmh"], y0 + r * (y1 - y0)) for r in rows],
                           colour, True, f"{MAP_LABEL_GID}:{key}:{sp['order']}"))
    if ax.get_legend_handles_labels()[0]:
        # below the axes, so that it hides no part of the map; long handles tell the dash patterns apart
        # (on grey, so that the white and yellow samples show)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncols=2, fontsize=7, frameon=True,
                  handlelength=6, facecolor="0.72", edgecolor="0.72", framealpha=1.0)
    return labels


def _along_line(ax, slope_hz_per_kmh: float, n: int = 24) -> list:
    """Points (km/h, Hz) on the visible part of ``f = slope · v``, from the right end leftwards."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    lo = max(x0, y0 / slope_hz_per_kmh)
    hi = min(x1, y1 / slope_hz_per_kmh)
    if hi <= lo:
        return []
    xs = lo + (hi - lo) * np.linspace(0.94, 0.06, n)
    return [(float(x), float(slope_hz_per_kmh * x)) for x in xs]


def _place_labels(ax, labels) -> None:
    """Put each label at the first of its candidate points where its box overlaps no other label.

    Required labels (one per excitation family, every speed label) are placed
    first; the others only where there is room.  A label with no free spot is
    left out (the legend still names its line).  Boxes are compared in display
    coordinates after a layout pass.
    """
    import logging

    fig = ax.figure
    fig.draw_without_rendering()            # the layout: axes where they will be drawn
    frame = ax.get_window_extent()
    placed = []
    ordered = [lab for lab in labels if lab[3]] + [lab for lab in labels if not lab[3]]
    for text, spots, colour, required, gid in ordered:
        for x, y in spots:
            t = ax.text(x, y, text, fontsize=7, ha="center", va="center", color="black", gid=gid, zorder=5,
                        bbox={"boxstyle": "round,pad=0.2", "facecolor": colour, "alpha": 0.85, "lw": 0})
            box = _label_box(t)
            inside = (box.x0 >= frame.x0 and box.x1 <= frame.x1 and box.y0 >= frame.y0 and box.y1 <= frame.y1)
            if inside and not any(box.overlaps(b) for b in placed):
                placed.append(box)
                break
            t.remove()
        else:
            if required:
                logging.getLogger("ishm.plotting").info("map label %s: no free place; the legend names it", text)


def _label_box(text):
    """Display-coordinate box of a text with its rounded bbox pad and a 1-pixel margin."""
    bb = text.get_window_extent()
    pad = 0.2 * text.get_fontsize() * text.figure.dpi / 72.0 + 1.0
    return bb.expanded(1.0, 1.0).padded(pad)


def plot_identification(result, *, ax=None):
    """The campaign evidence spectrum of an :class:`ishm.identification.Identification`, with the estimate
    (the loaded answer on the spectrum of the loaded bridge, and the unloaded n1 when that is the answer)."""
    from ishm.refers_to import LOADED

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


def plot_scalogram(scalogram, *, t0_s=0.0, windows=(), frequencies=(), units="m/s²", ax=None, title=None):
    """Wavelet amplitude (√power) over time and frequency, with windows and frequencies marked.

    Parameters
    ----------
    scalogram : ishm.spectral.Scalogram
        The scalogram of one channel.
    t0_s : float, default 0
        Time of its first sample, s.
    windows : sequence of ishm.windows.Window
        Windows to mark (e.g. a bogie on the approach and on the bridge): their
        edges as dashed lines, their span as a labelled bracket above the plot.
    frequencies : sequence of (frequency_hz, label)
        Frequencies to mark as horizontal lines, e.g. ``[(4.45, "loaded n1")]``.
    units : str, default "m/s²"
        Units of the channel (for the colour bar).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _axes(ax)
    amp = np.sqrt(scalogram.power)
    mesh = ax.pcolormesh(t0_s + scalogram.time_s, scalogram.frequency_hz, amp, shading="auto", cmap="magma")
    fig.colorbar(mesh, ax=ax, label=f"wavelet amplitude [{_unit_text(units)}]")
    top = ax.get_xaxis_transform()
    for w in windows:
        colour = _KIND_COLOURS.get(w.kind, "grey")
        for edge in (w.start_s, w.end_s):
            ax.axvline(edge, color=colour, lw=1.0, ls="--")
        ax.plot([w.start_s, w.end_s], [1.01, 1.01], color=colour, lw=3, transform=top, clip_on=False,
                solid_capstyle="butt")
        who = "" if w.bogie is None else f"b{w.bogie} "
        ax.text(0.5 * (w.start_s + w.end_s), 1.025, f"{who}{w.kind}", transform=top,
                ha="center", va="bottom", fontsize=7, color=colour)
    styles = ("-", "--", ":")
    for k, (f0, label) in enumerate(frequencies):
        ax.axhline(f0, color="cyan", lw=1.2, ls=styles[k % len(styles)], label=f"{label} {f0:.2f} Hz")
    if frequencies:
        ax.legend(loc="upper right", fontsize=7)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("frequency [Hz]")
    if title:
        ax.set_title(title, pad=16 if windows else 6)
    return fig


def plot_coherence(results, *, frequency_hz=None, frequency_label=None, ax=None, fmax_hz=None, title=None):
    """Coherence against frequency with its chance level, and a frequency (e.g. n1) marked.

    Parameters
    ----------
    results : ishm.coherence.CampaignCoherence or sequence of them
        One curve each (e.g. on the bridge and on the approach), with its
        chance level ``significance`` as a dashed line of the same colour.
    frequency_hz : float, optional
        Frequency to mark, Hz, with the band of one segment's resolution
        around it (what "the coherence at this frequency" rests on).
    frequency_label : str, optional
        Its legend text; default ``"f = … Hz"``.
    fmax_hz : float, optional
        Upper frequency limit, Hz.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _axes(ax)
    results = [results] if hasattr(results, "coherence") else list(results)
    colours = ("tab:red", "tab:blue", "tab:green", "tab:purple")
    for k, r in enumerate(results):
        colour = colours[k % len(colours)]
        where = _WINDOW_TEXT.get(r.window, r.window)
        ax.plot(r.f_hz, r.coherence, color=colour, lw=1.3,
                label=f"{where}: {r.n_runs} runs, {r.n_segments} segments")
        ax.axhline(r.significance, color=colour, ls="--", lw=1,
                   label=f"chance level {100 * (1 - r.alpha):.0f} % ({where}) {r.significance:.3f}")
    if frequency_hz is not None:
        half = 0.5 * results[0].resolution_hz if results else 0.0
        ax.axvspan(frequency_hz - half, frequency_hz + half, color="grey", alpha=0.15,
                   label=f"resolution {2 * half:.2g} Hz")
        ax.axvline(frequency_hz, color="k", lw=1.2,
                   label=frequency_label or f"f = {frequency_hz:.2f} Hz")
    top = fmax_hz or (float(results[0].f_hz[-1]) if results else None)
    if top:
        ax.set_xlim(0, top)
    if results:     # coherence is often small: scale to what is there, never beyond 1
        shown = [r.coherence[r.f_hz <= top] if top else r.coherence for r in results]
        peak = max(max(float(np.max(c)) for c in shown), max(r.significance for r in results))
        ax.set_ylim(0, min(1.0, max(0.1, 1.25 * peak)))
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("magnitude-squared coherence [-]")
    if results:
        r = results[0]
        b = r.channel_b.replace("excitation:modal-load:mode=1", "axle load on mode 1")
        ax.set_title(title or f"coherence of {r.channel_a} and {b}"
                     + ("" if r.bogie is None else f" (bogie b{r.bogie})"), fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    return fig


__all__.append("plot_coherence")


def _identified_marks(result) -> list:
    """``[(frequency_hz, label)]`` of an identification: the loaded answer and the unloaded n1 if that is the answer."""
    from ishm.refers_to import LOADED

    marks = []
    seen = result.loaded["frequency_hz"]
    if seen is not None:
        marks.append((seen, "identified" if result.refers_to == LOADED else "loaded"))
    if result.refers_to != LOADED and result.frequency_hz is not None:
        marks.append((result.frequency_hz, "unloaded n1"))
    return marks


def _coherence_figure(result, save) -> None:
    """``coherence.png``: the identification's coherence evidence at the loaded answer (or candidate), if any."""
    import logging

    corroboration = getattr(result, "corroboration", None)
    ev = corroboration.evidence if corroboration is not None else None
    if ev is None:
        logging.getLogger("ishm.plotting").info("no coherence figure: %s", corroboration.reason if corroboration
                                                else "the identification carries no coherence evidence")
        return
    f0 = ev.frequency_hz
    what = "loaded" if result.loaded["frequency_hz"] is not None else "refused candidate"
    d = ev.to_dict()
    verdict = "significant on the bridge" if d["on_bridge"]["significant"] else "not significant on the bridge"
    verdict += ", " + ("significant" if d["approach"]["significant"] else "not significant") + " on the approach"
    save(plot_coherence([ev.on_bridge, ev.approach], frequency_hz=f0, frequency_label=f"{what} {f0:.2f} Hz",
                        fmax_hz=min(float(ev.on_bridge.f_hz[-1]), 4.0 * f0),
                        title=f"{ev.channel} and the axle load on mode 1: at {f0:.2f} Hz {verdict}"),
         "coherence.png")


def write_identification_figures(result, crossings, folder, *, files=None, fmax_hz=None) -> list:
    """Write the figures a reader of an identification wants into ``folder``; return their paths.

    - ``identification.png``: the evidence spectrum and the estimate;
    - per crossing, ``<name>_time.png``: the first bogie channel (and a bridge
      channel if recorded) over time with that bogie's approach and on-bridge
      windows shaded; ``<name>_spectra.png``: its spectra on the bridge and on
      the approach with n1 (if identified) and the excitation lines v·i/s;
      ``<name>_scalogram.png``: its wavelet scalogram;
    - ``coherence.png``: the coherence of a bogie channel with the axle load
      on the bridge's first mode, across the runs, on the bridge and on the
      approach, with the chance level and the loaded answer (or the refused
      candidate) marked (:func:`ishm.coherence.coherence_evidence`); left out,
      with a log message, when there is neither or the crossings do not allow it;
    - ``map_<channel>.png`` and ``.npz``: the speed–frequency map of that
      channel when the crossings cover three or more speeds.

    The scalograms mark the bogie's approach and on-bridge windows and the
    identified frequencies (the loaded answer, and the unloaded n1 when that
    is the answer).
    """
    from pathlib import Path

    from ishm.maps import speed_frequency_map
    from ishm.spectral import amplitude_spectrum, scalogram
    from ishm.refers_to import LOADED
    from ishm.windows import approach_window, bogie_window

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []

    def save(fig, name):
        written.append(save_figure(fig, folder / name, dpi=120))

    save(plot_identification(result), "identification.png")
    lo, hi = result.band_hz
    top = fmax_hz or 1.2 * hi
    names = list(files) if files is not None else [f"run{i + 1}" for i in range(len(crossings))]
    marks = _identified_marks(result)
    _coherence_figure(result, save)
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
        save(plot_scalogram(sc, t0_s=c.t0_s, windows=windows, frequencies=marks, units=ch.units,
                            title=f"{ch.name} at {c.speed_kmh:g} km/h"), f"{stem}_scalogram.png")
    speeds = {c.speed_kmh for c in crossings}
    if first is not None and len(speeds) >= 3 and all(first in c.channel_names for c in crossings):
        fmap = speed_frequency_map(crossings, first, fmax_hz=top, normalisation="per-speed")
        fmap.to_npz(folder / f"map_{first}.npz")
        save(plot_speed_frequency_map(fmap, fmax_hz=top), f"map_{first}.png")
    return written
