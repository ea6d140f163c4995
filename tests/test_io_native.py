"""The crossing files of ishm.io.native (CSV and .npz): exact round trips and clean errors."""

import json

import numpy as np
import pytest

import sim
from ishm import Channel, Crossing, CrossingFormatError, TrainGeometry, read_crossing, write_crossing
from ishm.errors import IshmError
from sim.simulate import Irregularity, SimulationSettings, simulate


@pytest.fixture(scope="module")
def simulated():
    st = SimulationSettings(fs_hz=200.0, channels=("bogies", "bridge"), noise_rms_m_s2=0.005,
                            irregularity=Irregularity(seed=3), lead_out_s=0.5)
    return simulate(sim.bridge_preset("fictitious-11"), sim.train_preset("articulated-004"), [160.0], st)[0]


def test_round_trip_full_precision_is_exact(simulated, tmp_path):
    # precision=None writes 17 significant digits: float64 values read back identical
    path = write_crossing(simulated, tmp_path / "c.csv", precision=None)
    back = read_crossing(path)
    assert back.equals(simulated)
    assert np.array_equal(back.data, simulated.data)
    assert back.train.to_dict() == simulated.train.to_dict()
    assert np.array_equal(back.axle_entry_times_s(), simulated.axle_entry_times_s())


def test_round_trip_is_exact_to_the_written_precision(simulated, tmp_path):
    path = write_crossing(simulated, tmp_path / "c.csv", precision=6)
    back = read_crossing(path)
    expected = np.array([[float("%.6g" % v) for v in row] for row in simulated.data])
    assert np.array_equal(back.data, expected)            # exactly what was written
    assert back.metadata() == simulated.metadata()
    # and a second write/read changes nothing
    again = read_crossing(write_crossing(back, tmp_path / "c2.csv", precision=6))
    assert again.equals(back)


def test_written_file_is_plain_csv(simulated, tmp_path):
    import pandas as pd

    path = write_crossing(simulated, tmp_path / "c.csv")
    frame = pd.read_csv(path, comment="#")
    assert list(frame.columns) == ["time_s", *simulated.channel_names]
    assert len(frame) == simulated.n_samples


def _native(tmp_path, body_lines, header="time_s,a", channels=None):
    channels = channels if channels is not None else ['# channel: {"name": "a"}']
    text = "\n".join(["# ishm-crossing 1", "# fs_hz: 10.0", "# t0_s: 0.0", *channels, header, *body_lines]) + "\n"
    p = tmp_path / "bad.csv"
    p.write_text(text)
    return p


@pytest.mark.parametrize("rows, message", [
    (["0,1", "0.1,nan", "0.2,3"], "NaN"),
    (["0,1", "0.1,inf", "0.2,3"], "inf"),
    (["0,1", "0.1,2,5", "0.2,3"], "fields"),
    (["0,1", "0.1,x", "0.2,3"], "not a number"),
    (["0,1", "0.2,2", "0.1,3"], "backwards"),
    (["0,1", "0.1,2", "0.1,3"], "repeats"),
    (["0,1"], "at least 2"),
    (["0,1", "0.13,2", "0.2,3"], "uniform"),
])
def test_bad_native_files_give_one_line(tmp_path, rows, message):
    with pytest.raises(CrossingFormatError, match=message) as info:
        read_crossing(_native(tmp_path, rows))
    assert "\n" not in str(info.value) and "bad.csv" in str(info.value)


def test_other_bad_files(tmp_path):
    (tmp_path / "empty.csv").write_text("")
    (tmp_path / "bin.csv").write_bytes(b"\x00\x01\x02")
    (tmp_path / "plain.csv").write_text("t,a\n0,1\n1,2\n")
    for name, msg in (("empty.csv", "empty"), ("bin.csv", "binary"), ("plain.csv", "not an ishm crossing"),
                      ("missing.csv", "no such file")):
        with pytest.raises(CrossingFormatError, match=msg):
            read_crossing(tmp_path / name)
    with pytest.raises(CrossingFormatError, match="directory"):
        read_crossing(tmp_path)
    with pytest.raises(CrossingFormatError, match="do not match"):
        read_crossing(_native(tmp_path, ["0,1", "0.1,2"], header="time_s,b"))


def test_write_is_atomic_and_refuses_missing_folder(simulated, tmp_path):
    with pytest.raises(IshmError, match="does not exist"):
        write_crossing(simulated, tmp_path / "nope" / "c.csv")
    write_crossing(simulated, tmp_path / "c.csv")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.csv"]   # no temporary left behind


def test_metadata_is_json(simulated, tmp_path):
    path = write_crossing(simulated, tmp_path / "c.csv")
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        if ":" in line:
            json.loads(line.split(":", 1)[1])


def test_binary_round_trip_is_exact(simulated, tmp_path):
    from ishm.io import write_crossing_npz

    back = read_crossing(write_crossing_npz(simulated, tmp_path / "c.npz"))
    assert back.equals(simulated)
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(CrossingFormatError, match="not an ishm binary crossing"):
        read_crossing(tmp_path / "bad.npz")


@pytest.mark.parametrize("newline", ["\r\n", "\r"])
def test_windows_and_old_mac_line_ends_read_the_same(simulated, tmp_path, newline):
    path = tmp_path / "run.csv"
    write_crossing(simulated, path, precision=17)
    other = tmp_path / "other.csv"
    other.write_bytes(path.read_text().replace("\n", newline).encode())
    assert read_crossing(other).equals(read_crossing(path))


def two_bogie_crossing(n_samples: int) -> Crossing:
    """Two bogie channels of seeded noise, a 20 m train over a 10 m span, 200 Hz."""
    data = 0.01 * np.random.default_rng(100).standard_normal((n_samples, 2))
    channels = [Channel("b1_front", "bogie", 1, "front", 1.25), Channel("b2_front", "bogie", 2, "front", 1.25)]
    geometry = TrainGeometry([0.0, 2.5, 17.5, 20.0], (1, 1, 2, 2), 17.5, "two-bogies")
    return Crossing(data, 200.0, channels, speed_kmh=100.0, entry_time_s=0.5, span_m=10.0, train=geometry)


def test_a_short_row_of_a_crossing_csv_names_its_line_and_field_count(tmp_path):
    path = write_crossing(two_bogie_crossing(20), tmp_path / "short.csv", precision=8)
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
    path = write_crossing(two_bogie_crossing(20), tmp_path / "nan.csv", precision=8)
    lines = path.read_text().splitlines()
    k = next(k for k, line in enumerate(lines) if line.startswith("time_s")) + 4
    lines[k] = lines[k].rsplit(",", 1)[0] + ",NaN"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(CrossingFormatError, match=rf"line {k + 1}: column 3 is 'NaN' \(empty, NaN or inf\)"):
        read_crossing(path)
