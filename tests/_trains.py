"""Train geometries worked out by hand and crossings built on them, shared by the map and plot tests.

Not a test module (pytest collects ``test_*.py`` only); the tests import it by name, as pytest puts
this folder on ``sys.path``.
"""

from __future__ import annotations

import numpy as np

from ishm import Channel, Crossing, TrainGeometry

# three conventional coaches of 25 m, two bogies each (centres 17.5 m apart in a coach, 7.5 m across the
# coupling), wheelbase 2.5 m: axles at bogie centre -+1.25 m
CONVENTIONAL = TrainGeometry(
    axle_distances_m=[0.0, 2.5, 17.5, 20.0, 25.0, 27.5, 42.5, 45.0, 50.0, 52.5, 67.5, 70.0],
    axle_bogies=(1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6), bogie_spacing_m=25.0, name="three coaches")
# six Jacobs bogies, wheelbase 2.7 m, 17.5 m apart but 16.7 m between the first two (no bogie_spacing_m)
ARTICULATED = TrainGeometry(
    axle_distances_m=[0.0, 2.7, 16.7, 19.4, 34.2, 36.9, 51.7, 54.4, 69.2, 71.9, 86.7, 89.4],
    axle_bogies=(6, 6, 5, 5, 4, 4, 3, 3, 2, 2, 1, 1), name="six Jacobs bogies")


def train_crossings(train, speeds_kmh, fs_hz=100.0, duration_s=12.0):
    """A bogie channel with the line v/17.5 m and a faint 7 Hz line, for each speed (km/h)."""
    t = np.arange(int(fs_hz * duration_s)) / fs_hz
    out = []
    for v in speeds_kmh:
        x = np.sin(2 * np.pi * (v / 3.6 / 17.5) * t) + 0.01 * np.cos(2 * np.pi * 7.0 * t)
        out.append(Crossing(data=x[:, None], fs_hz=fs_hz, channels=(Channel("b2_front", "bogie", 2, "front"),),
                            speed_kmh=v, entry_time_s=1.0, span_m=20.0, train=train,
                            extra={"bridge_frequencies_hz": [4.5]}))
    return out
