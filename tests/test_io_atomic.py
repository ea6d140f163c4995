"""ishm.io.atomic: files are written whole under their final name, with the user's umask, or not at all."""

import os
import stat

import numpy as np
import pytest

import sim
from ishm.crossing import Channel, Crossing
from ishm.io import write_crossing, write_crossing_npz
from ishm.io.atomic import atomic_write, remove_temporaries
from sim.simulate import SimulationSettings, simulate_to_folder


def _tiny_crossing() -> Crossing:
    return Crossing(data=np.arange(6.0).reshape(3, 2), fs_hz=100.0, t0_s=0.0,
                    channels=[Channel("b1_front", "bogie", 1, "front", 1.0, "acceleration", "m/s2"),
                              Channel("b2_front", "bogie", 2, "front", 1.0, "acceleration", "m/s2")])


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_written_files_get_the_umask(tmp_path, umask, mode):
    previous = os.umask(umask)
    try:
        write_crossing(_tiny_crossing(), tmp_path / "c.csv")
        write_crossing_npz(_tiny_crossing(), tmp_path / "c.npz")
        simulate_to_folder(sim.bridge_preset("fictitious-5", n_modes=1), sim.train_preset("quarter-car"), [150.0],
                           tmp_path / "sweep", SimulationSettings(fs_hz=100), workers=1)
    finally:
        os.umask(previous)
    files = [tmp_path / "c.csv", tmp_path / "c.npz", *sorted((tmp_path / "sweep").iterdir())]
    assert len(files) == 4                                   # the crossing and the manifest, nothing else
    assert {f.name: stat.S_IMODE(f.stat().st_mode) for f in files} == {f.name: mode for f in files}


def test_atomic_write_leaves_nothing_on_error(tmp_path):
    target = tmp_path / "a.txt"
    with pytest.raises(RuntimeError):
        with atomic_write(target, "w") as fh:
            fh.write("half")
            raise RuntimeError("stop")
    assert list(tmp_path.iterdir()) == []
    target.write_text("old")
    with pytest.raises(KeyboardInterrupt):
        with atomic_write(target) as fh:
            fh.write(b"new, half written")
            raise KeyboardInterrupt
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"] and target.read_text() == "old"
    with atomic_write(target, "w", encoding="utf-8") as fh:
        fh.write("new")
    assert target.read_text() == "new"


def test_remove_temporaries_removes_only_those_of_the_given_names(tmp_path):
    for name in (".a.csv.0123abcd.part", ".b.csv.0123abcd.part", "a.csv", ".a.csv.notours"):
        (tmp_path / name).write_text("x")
    assert remove_temporaries(tmp_path, ["a.csv"]) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == [".a.csv.notours", ".b.csv.0123abcd.part", "a.csv"]
