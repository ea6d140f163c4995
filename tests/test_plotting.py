"""Tests of ishm.plotting: what each figure shows, read back from the drawn figure.

Time histories and scalograms take their axis labels from the channels' metadata and mark the
windows and frequencies; the speed-frequency map labels every excitation family and no two of
its labels overlap (their extents after a draw); the coherence figure draws its chance levels.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from ishm import Channel, Crossing, ParameterError, TrainGeometry
from ishm.coherence import campaign_coherence
from ishm.maps import map_overlays, speed_frequency_map
from ishm.spectral import scalogram
from ishm.windows import approach_window, bogie_window

from _trains import ARTICULATED, CONVENTIONAL, train_crossings

def _crossing() -> Crossing:
    fs = 100.0
    t = np.arange(1000) / fs
    data = np.column_stack([np.sin(2 * np.pi * 4.5 * t), 1e-3 * np.sin(2 * np.pi * 4.5 * t), 10 * t])
    chans = (Channel("b2_front", "bogie", 2, "front", 1.0, "acceleration", "m/s2"),
             Channel("bridge_mid_disp", "bridge", None, "midspan", 16.65, "displacement", "m"),
             Channel("w1_force", "wheelset", 1, None, None, "force", "N"))
    geo = TrainGeometry([0.0, 2.5, 17.5, 20.0], axle_bogies=(1, 1, 2, 2), bogie_spacing_m=17.5)
    return Crossing(data, fs, chans, speed_kmh=100.0, entry_time_s=3.0, span_m=20.0, train=geo)


def test_time_history_names_quantity_and_units():
    from ishm.plotting import plot_time_history

    c = _crossing()
    fig = plot_time_history(c, ["b2_front"], [approach_window(c, 2), bogie_window(c, 2)])
    assert fig.axes[0].get_ylabel() == "acceleration [m/s²]"
    fig = plot_time_history(c, ["b2_front", "bridge_mid_disp"])
    assert [ax.get_ylabel() for ax in fig.axes] == ["acceleration [m/s²]", "displacement [m]"]
    with pytest.raises(ParameterError, match="at most two quantities"):
        plot_time_history(c, ["b2_front", "bridge_mid_disp", "w1_force"])


def _noise_runs(lengths, seed: int = 0, fs_hz: float = 200.0):
    """Runs with channels a (white) and b (a plus independent white noise of equal variance)."""
    geo = TrainGeometry([0.0, 2.5, 17.5, 20.0], axle_bogies=(1, 1, 2, 2), bogie_spacing_m=17.5)
    runs = []
    for k, n in enumerate(lengths):
        rng = np.random.default_rng([seed, k])
        a = rng.standard_normal(n)
        b = a + rng.standard_normal(n)
        runs.append(Crossing(np.column_stack([a, b]), fs_hz, (Channel("a", "bogie", 2), Channel("b", "bogie", 2)),
                             speed_kmh=100.0, entry_time_s=1.0, span_m=20.0, train=geo))
    return runs


def test_scalogram_marks_frequencies_and_bogie_windows():
    from ishm.plotting import plot_scalogram

    c = _crossing()
    sc = scalogram(c.samples("b2_front"), c.fs_hz, frequencies_hz=np.linspace(1.0, 10.0, 20))
    windows = [approach_window(c, 2), bogie_window(c, 2)]
    fig = plot_scalogram(sc, windows=windows, frequencies=[(4.45, "loaded n1"), (4.52, "unloaded n1")])
    ax = fig.axes[0]
    horizontal = sorted(float(line.get_ydata()[0]) for line in ax.lines
                        if len(set(line.get_ydata())) == 1 and line.get_ydata()[0] > 1.5)
    assert horizontal == [4.45, 4.52]
    edges = {round(float(line.get_xdata()[0]), 9) for line in ax.lines if len(set(line.get_xdata())) == 1}
    assert {round(w.start_s, 9) for w in windows} | {round(w.end_s, 9) for w in windows} <= edges
    assert {t.get_text() for t in ax.texts} == {"b2 approach", "b2 on-bridge"}
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["loaded n1 4.45 Hz", "unloaded n1 4.52 Hz"]


@pytest.mark.slow
def test_plot_returns_figure_with_colorbar(sweep, tmp_path):
    from matplotlib.figure import Figure

    from ishm.plotting import plot_speed_frequency_map

    fmap = speed_frequency_map(sweep, "b2_front", fmax_hz=25.0, normalisation="per-speed",
                               bogie_frequency_range_hz=(4.7, 5.4), carbody_frequency_range_hz=(0.76, 1.0))
    fig = plot_speed_frequency_map(fmap, fmax_hz=15.0)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 2
    ax, cax = fig.axes
    assert ax.get_xlabel() == "train speed [km/h]" and ax.get_ylabel() == "frequency [Hz]"
    assert "maximum of its speed" in cax.get_ylabel()
    assert ax.get_ylim()[1] <= 15.0
    labels = ax.get_legend_handles_labels()[1]
    assert any("v/s" in lab for lab in labels) and any("n1" in lab for lab in labels)
    fig.savefig(tmp_path / "map.png", dpi=60)
    # log scale, no overlays, one speed
    fig2 = plot_speed_frequency_map(speed_frequency_map(sweep[-1:], "b2_front", window="whole"),
                                    overlays=False, log=True)
    assert len(fig2.axes) == 2 and fig2.axes[0].get_legend() is None
    fig2.savefig(tmp_path / "map1.png", dpi=60)


@pytest.mark.parametrize("train, speeds, fmax", [
    (CONVENTIONAL, np.arange(60.0, 301.0, 20.0), 25.0),      # six families, many resonance/cancellation speeds
    (ARTICULATED, np.arange(100.0, 201.0, 10.0), 12.0),      # the demo's view
])
def test_map_labels_every_family_and_no_text_boxes_overlap(train, speeds, fmax):
    from ishm.plotting import MAP_LABEL_GID, plot_speed_frequency_map

    fmap = speed_frequency_map(train_crossings(train, speeds), "b2_front", window="whole", fmax_hz=fmax)
    fig = plot_speed_frequency_map(fmap)
    fig.set_dpi(120)
    fig.draw_without_rendering()                      # the extents as they will be drawn
    ax = fig.axes[0]
    texts = [t for t in ax.texts if (t.get_gid() or "").startswith(MAP_LABEL_GID)]
    ov = map_overlays(fmap)
    for fam in ov["families"]:
        assert any(t.get_gid() == f"{MAP_LABEL_GID}:family:{fam['distance_m']:g}" for t in texts), fam["name"]
    for key in ("resonance_speeds", "cancellation_speeds"):
        for sp in ov[key]:
            assert any(t.get_gid() == f"{MAP_LABEL_GID}:{key}:{sp['order']}" for t in texts)
    frame = ax.get_window_extent()
    boxes = []
    for t in texts:
        box = t.get_bbox_patch().get_window_extent()
        assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1
        boxes.append((t.get_text(), box))
    for (a, ba), (b, bb) in itertools.combinations(boxes, 2):
        assert not ba.overlaps(bb), f"labels {a!r} and {b!r} overlap"
    # the legend names every family, with long line samples
    legend = ax.get_legend()
    names = [t.get_text() for t in legend.get_texts()]
    assert all(any(f"= {fam['distance_m']:g} m" in n for n in names) for fam in ov["families"])
    assert legend.handlelength >= 4


def test_plot_coherence_draws_chance_levels_and_the_frequency():
    from ishm.plotting import plot_coherence

    runs = _noise_runs([3000, 3600])
    a = campaign_coherence(runs, "a", "b", window="whole")
    fig = plot_coherence([a], frequency_hz=20.0, frequency_label="n1 20.00 Hz")
    ax = fig.axes[0]
    flat = [float(line.get_ydata()[0]) for line in ax.lines if len(set(line.get_ydata())) == 1]
    assert a.significance in flat
    assert any(set(line.get_xdata()) == {20.0} for line in ax.lines)
    assert "n1 20.00 Hz" in [t.get_text() for t in ax.get_legend().get_texts()]
    assert ax.get_ylim()[1] <= 1.0


# ----------------------------------------------------------------------- save_figure
@pytest.mark.parametrize("suffix, magic", [(".png", b"\x89PNG"), (".pdf", b"%PDF"), (".svg", b"<?xml")])
def test_save_figure_writes_the_format_of_the_suffix_and_no_temporary(tmp_path, suffix, magic):
    from ishm.plotting import plot_time_history, save_figure

    path = save_figure(plot_time_history(_crossing(), ["b2_front"]), tmp_path / f"f{suffix}")
    assert path.read_bytes().startswith(magic)
    assert [p.name for p in tmp_path.iterdir()] == [f"f{suffix}"]


def test_save_figure_interrupted_leaves_the_old_file_and_no_temporary(tmp_path):
    from ishm.plotting import plot_time_history, save_figure

    fig = plot_time_history(_crossing(), ["b2_front"])
    target = tmp_path / "f.png"
    target.write_bytes(b"the previous figure")

    def interrupted(fh, **kwargs):                  # SIGTERM half-way through the write
        fh.write(b"\x89PNG half")
        raise KeyboardInterrupt

    fig.savefig = interrupted
    with pytest.raises(KeyboardInterrupt):
        save_figure(fig, target)
    assert target.read_bytes() == b"the previous figure"
    assert [p.name for p in tmp_path.iterdir()] == ["f.png"]
