"""Excitation families of a train's axle pattern, and the labels of the speed-frequency map.

The families are checked against train geometries worked out by hand; the
map's labels by their extents after a draw (every family labelled, no two
text boxes overlapping, all inside the axes).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from ishm import Channel, Crossing, TrainGeometry
from ishm.maps import excitation_families, map_overlays, speed_frequency_map

# three conventional coaches of 25 m, two bogies each (centres 17.5 m apart in a coach, 7.5 m across the
# coupling), wheelbase 2.5 m: axles at bogie centre -+1.25 m
CONVENTIONAL = TrainGeometry(
    axle_distances_m=[0.0, 2.5, 17.5, 20.0, 25.0, 27.5, 42.5, 45.0, 50.0, 52.5, 67.5, 70.0],
    axle_bogies=(1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6), bogie_spacing_m=25.0, name="three coaches")
# six Jacobs bogies, wheelbase 2.7 m, 17.5 m apart but 16.7 m between the first two (no bogie_spacing_m)
ARTICULATED = TrainGeometry(
    axle_distances_m=[0.0, 2.7, 16.7, 19.4, 34.2, 36.9, 51.7, 54.4, 69.2, 71.9, 86.7, 89.4],
    axle_bogies=(6, 6, 5, 5, 4, 4, 3, 3, 2, 2, 1, 1), name="six Jacobs bogies")


def test_conventional_train_families_by_hand():
    fams = [(f.key, f.distance_m, f.count) for f in excitation_families(CONVENTIONAL)]
    # centre gaps 17.5, 7.5, 17.5, 7.5, 17.5; axle gaps 15, 5, 15, 5, 15; bogie centres 25 m apart: 4 pairs
    assert fams == [("spacing", 25.0, 4), ("centres", 17.5, 3), ("centres", 7.5, 2), ("wheelbase", 2.5, 6),
                    ("gap", 15.0, 3), ("gap", 5.0, 2)]


def test_articulated_train_families_by_hand():
    # centre gaps 16.7, 17.5 x4: 16.7 m is 1 of 5 (< 25 %) and forms no family; axle gaps 14.0, 14.8 x4
    fams = [(f.key, f.distance_m, f.count) for f in excitation_families(ARTICULATED)]
    assert fams == [("spacing", 17.5, 4), ("wheelbase", 2.7, 6), ("gap", 14.8, 4)]
    single = TrainGeometry([0.0, 10.0], axle_bogies=(None, None))
    assert excitation_families(single) == ()


def _crossings(train, speeds_kmh, fs_hz=100.0, duration_s=12.0):
    t = np.arange(int(fs_hz * duration_s)) / fs_hz
    out = []
    for v in speeds_kmh:
        x = np.sin(2 * np.pi * (v / 3.6 / 17.5) * t) + 0.01 * np.cos(2 * np.pi * 7.0 * t)
        out.append(Crossing(data=x[:, None], fs_hz=fs_hz, channels=(Channel("b2_front", "bogie", 2, "front"),),
                            speed_kmh=v, entry_time_s=1.0, span_m=20.0, train=train,
                            extra={"bridge_frequencies_hz": [4.5]}))
    return out


def test_map_lines_are_i_v_over_d_for_every_family():
    fmap = speed_frequency_map(_crossings(CONVENTIONAL, [100.0, 150.0, 200.0]), "b2_front", window="whole")
    ov = map_overlays(fmap, orders=3)
    assert [f["distance_m"] for f in ov["families"]] == [25.0, 17.5, 7.5, 2.5, 15.0, 5.0]
    for fam in ov["families"]:
        for line in fam["lines"]:
            np.testing.assert_allclose(line["frequencies_hz"], line["order"] * fmap.speeds_kmh / 3.6 / fam["distance_m"],
                                       rtol=1e-12)
    assert ov["families"][0]["lines"][1]["label"] == "2·v/s" and ov["families"][4]["lines"][2]["label"] == "3·v/15 m"


def test_map_npz_round_trip_keeps_families(tmp_path):
    fmap = speed_frequency_map(_crossings(ARTICULATED, [100.0, 150.0]), "b2_front", window="whole")
    back = type(fmap).from_npz(fmap.to_npz(tmp_path / "m.npz"))
    assert back.excitation_families == fmap.excitation_families and len(back.excitation_families) == 3


@pytest.mark.parametrize("train, speeds, fmax", [
    (CONVENTIONAL, np.arange(60.0, 301.0, 20.0), 25.0),      # six families, many resonance/cancellation speeds
    (ARTICULATED, np.arange(100.0, 201.0, 10.0), 12.0),      # the demo's view
])
def test_map_labels_every_family_and_no_text_boxes_overlap(train, speeds, fmax):
    from ishm.plotting import MAP_LABEL_GID, plot_speed_frequency_map

    fmap = speed_frequency_map(_crossings(train, speeds), "b2_front", window="whole", fmax_hz=fmax)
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
