"""Time history and scalogram figures: axis labels from the channels' metadata, marked windows and frequencies."""

from __future__ import annotations

import numpy as np
import pytest

from ishm import Channel, Crossing, ParameterError, TrainGeometry
from ishm.spectral import scalogram
from ishm.windows import approach_window, bogie_window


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
