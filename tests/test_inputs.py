"""Reading a command's inputs: folders of crossings and their manifest, and the messages of bad rows."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from ishm import Channel, Crossing, CrossingFormatError, TrainGeometry, read_crossing, write_crossing
from ishm.io import read_many

EXPORTS = Path(__file__).resolve().parents[1] / "examples" / "exports"
FS_HZ = 200.0
GEOMETRY = TrainGeometry([0.0, 2.5, 17.5, 20.0], (1, 1, 2, 2), 17.5, "two-bogies")


def tiny_crossing(speed_kmh: float, n_samples: int = 400) -> Crossing:
    """Two bogie channels of seeded noise plus a 4 Hz line, a 20 m train over a 10 m span."""
    rng = np.random.default_rng(int(speed_kmh))
    t = np.arange(n_samples) / FS_HZ
    data = 0.01 * rng.standard_normal((n_samples, 2)) + 0.05 * np.sin(2 * np.pi * 4.0 * t)[:, None]
    channels = [Channel("b1_front", "bogie", 1, "front", 1.25), Channel("b2_front", "bogie", 2, "front", 1.25)]
    return Crossing(data, FS_HZ, channels, t0_s=0.0, speed_kmh=speed_kmh, entry_time_s=0.5, span_m=10.0,
                    direction="forward", train=GEOMETRY)


# =============================================================================== messages
def test_a_short_row_of_a_crossing_csv_names_its_line_and_field_count(tmp_path):
    path = write_crossing(tiny_crossing(100.0, n_samples=20), tmp_path / "short.csv", precision=8)
    lines = path.read_text().splitlines()
    header_at = next(k for k, line in enumerate(lines) if line.startswith("time_s"))
    k = header_at + 6                                   # the sixth data row loses its last field
    lines[k] = lines[k].rsplit(",", 1)[0]
    lines.insert(header_at + 3, "")                     # a blank line above it: the line number still counts it
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(CrossingFormatError) as err:
        read_crossing(path)
    assert str(err.value) == (f"{path}, line {k + 2}: 2 fields where the header has 3; repair or delete that row "
                              "(a truncated or ragged row)")


def test_a_nan_cell_of_a_crossing_csv_is_shown_as_written(tmp_path):
    path = write_crossing(tiny_crossing(100.0, n_samples=20), tmp_path / "nan.csv", precision=8)
    lines = path.read_text().splitlines()
    k = next(k for k, line in enumerate(lines) if line.startswith("time_s")) + 4
    lines[k] = lines[k].rsplit(",", 1)[0] + ",NaN"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(CrossingFormatError, match=rf"line {k + 1}: column 3 is 'NaN' \(empty, NaN or inf\)"):
        read_crossing(path)


def test_three_logger_exports_read_and_identify_without_a_raw_warning():
    from ishm.identify import identify

    files = [EXPORTS / name for name in ("dewesoft.csv", "catman.txt", "phyphox.csv")]
    with warnings.catch_warnings():
        warnings.simplefilter("error")                  # any warning fails the test
        crossings = read_many(files)
        result = identify(crossings, files=[f.name for f in files])
    # one instrumented bogie per run: the identification declines, and says why
    assert result.frequency_hz is None and "fewer than two instrumented bogies" in result.reason
    assert [c.extra["source_file"] for c in crossings] == [f.name for f in files]


def test_column_map_messages_show_numpy_numbers_as_numbers():
    from ishm.io import ChannelSpec, ColumnMap

    with pytest.raises(CrossingFormatError) as err:
        ColumnMap(fs_hz=np.float64(-5.0))
    assert str(err.value) == "column map: fs_hz = -5.0 must be a positive number"
    with pytest.raises(CrossingFormatError) as err:
        ChannelSpec("A", "bogie", 2, offset_m=np.float64(np.nan))
    assert "np." not in str(err.value) and "offset_m = nan" in str(err.value)
    assert ColumnMap(speed_kmh=np.float32(90.0)).speed_kmh == 90.0          # a numpy number is a number
