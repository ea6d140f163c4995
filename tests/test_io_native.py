"""Crossing data type and crossing CSV: exact round trips and clean errors."""

import json

import numpy as np
import pytest

import sim
from ishm import Channel, Crossing, CrossingFormatError, TrainGeometry, read_crossing, write_crossing
from ishm.errors import IshmError, ParameterError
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


def test_derived_fields():
    c = Crossing(np.zeros((11, 1)), 10.0, [Channel("a")], t0_s=1.0, speed_kmh=36.0, entry_time_s=2.0,
                 span_m=5.0, train=TrainGeometry([0.0, 2.0], (1, 1)))
    assert c.delta_s == 0.1 and c.speed_m_s == 10.0 and c.duration_s == pytest.approx(1.0)
    assert np.allclose(c.times_s, 1.0 + 0.1 * np.arange(11))
    assert np.allclose(c.axle_entry_times_s(), [2.0, 2.2])      # entry + distance / speed
    assert np.allclose(c.axle_exit_times_s(), [2.5, 2.7])       # + span / speed


@pytest.mark.parametrize("data, message", [
    (np.array([[0.0], [np.nan]]), "non-finite"),
    (np.zeros((1, 1)), "at least 2"),
])
def test_bad_crossing_data(data, message):
    with pytest.raises(CrossingFormatError, match=message):
        Crossing(data, 10.0, [Channel("a")])


def test_bad_metadata():
    with pytest.raises(ParameterError, match="speed_kmh"):
        Crossing(np.zeros((3, 1)), 10.0, [Channel("a")], speed_kmh=-5)
    with pytest.raises(ParameterError, match="span_m"):
        Crossing(np.zeros((3, 1)), 10.0, [Channel("a")], span_m=-1)
    with pytest.raises(ParameterError, match="body"):
        Channel("a", body="roof")
    # a sensor's place on its body must be a distance: the bridge fit reads the bogies' geometry from it
    for bad in (float("nan"), float("inf"), "1.0", True):
        with pytest.raises(ParameterError, match="offset_m"):
            Channel("a", body="bogie", index=1, offset_m=bad)
    assert Channel("a", body="bogie", index=1, offset_m=np.float64(0.95)).offset_m == 0.95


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


def test_a_simulated_crossing_carries_its_trains_nominal_design(tmp_path):
    # the train's description rides in the train metadata, through CSV and .npz; with scatter it is the
    # nominal design (what whoever ran the train knows), not the scattered bogies
    from ishm.io import write_crossing_npz
    from ishm.trains import train_spec

    nominal = sim.train_preset("shinkansen-8")
    scattered = nominal.with_scatter(0.05, seed=2)
    assert scattered.bodies[0].mass_kg != nominal.bodies[0].mass_kg
    st = SimulationSettings(fs_hz=100.0, channels=("bogies",), lead_out_s=0.2)
    c = simulate(sim.bridge_preset("fictitious-11"), scattered, [150.0], st)[0]
    spec = train_spec("shinkansen-8")[0]
    assert c.train.model == json.loads(json.dumps(spec))
    for back in (read_crossing(write_crossing(c, tmp_path / "c.csv")),
                 read_crossing(write_crossing_npz(c, tmp_path / "c.npz"))):
        assert back.train.model == c.train.model
        assert sim.train.train_from_dict(back.train.model).bodies[0].mass_kg == nominal.bodies[0].mass_kg
    # a train built without a description (moving forces) says nothing, and the header has no model
    forces = sim.train.moving_forces([0.0, 2.5], 1e5)
    bare = simulate(sim.bridge_preset("fictitious-11"), forces, [150.0],
                    SimulationSettings(fs_hz=100.0, channels=("bridge",), lead_out_s=0.2))[0]
    assert bare.train.model is None and "model" not in bare.train.to_dict()
    with pytest.raises(ParameterError, match="model must be a train description"):
        TrainGeometry([0.0, 2.5], model=[1, 2])
