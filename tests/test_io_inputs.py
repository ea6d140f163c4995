"""ishm.io.inputs: reading many files and folders of crossings, and a simulation's manifest."""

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


# =============================================================================== files
def test_three_logger_exports_read_and_identify_without_a_raw_warning():
    from ishm.identification import identify

    files = [EXPORTS / name for name in ("dewesoft.csv", "catman.txt", "phyphox.csv")]
    with warnings.catch_warnings():
        warnings.simplefilter("error")                  # any warning fails the test
        crossings = read_many(files)
        result = identify(crossings, files=[f.name for f in files])
    # one instrumented bogie per run: the identification declines, and says why
    assert result.frequency_hz is None and "fewer than two instrumented bogies" in result.reason
    assert [c.extra["source_file"] for c in crossings] == [f.name for f in files]


# =============================================================================== folders
def _campaign(folder: Path, speeds=(120.0, 90.0, 150.0), *, manifest: bool = True, npz_at: int | None = None) -> list:
    """Crossing files named as ``ishm simulate`` names them, and its manifest (listing them in ``speeds`` order)."""
    from ishm.io import write_crossing_npz
    from sim.simulate import crossing_filename

    folder.mkdir(parents=True, exist_ok=True)
    files = []
    for k, v in enumerate(speeds):
        path = folder / crossing_filename(v)
        if k == npz_at:
            files.append(write_crossing_npz(tiny_crossing(v), path.with_suffix(".npz")))
        else:
            files.append(write_crossing(tiny_crossing(v), path))
    if manifest:
        _write_manifest(folder, [Path(f).name for f in files])
    return [Path(f) for f in files]


def _write_manifest(folder: Path, names: list) -> Path:
    """A manifest in the layout of sim.simulate.simulate_to_folder."""
    import json

    doc = {"format": "ishm-simulation-manifest", "version": 1, "bridge": {}, "train": {}, "settings": {},
           "crossings": [{"file": n, "speed_kmh": None} for n in names]}
    path = folder / "manifest.json"
    path.write_text(json.dumps(doc, indent=1))
    return path


def test_a_folder_with_a_manifest_is_exactly_its_files_in_its_order(tmp_path):
    from ishm.io import expand_inputs

    files = _campaign(tmp_path / "runs", npz_at=1)
    write_crossing(tiny_crossing(200.0), tmp_path / "runs" / "extra.csv")     # not listed: not read
    assert expand_inputs([tmp_path / "runs"]) == files
    assert [p.suffix for p in files] == [".csv", ".npz", ".csv"]
    crossings = read_many([tmp_path / "runs"])
    assert [c.speed_kmh for c in crossings] == [120.0, 90.0, 150.0]
    assert all(c.equals(read_crossing(f)) for c, f in zip(crossings, files))


def test_a_folder_without_manifest_is_its_crossing_files_sorted(tmp_path, caplog):
    from ishm.io import expand_inputs

    folder = tmp_path / "recordings"
    folder.mkdir()
    for name in ("b.csv", "a.npz", "c.csv"):
        crossing = tiny_crossing(100.0)
        if name.endswith(".npz"):
            from ishm.io import write_crossing_npz

            write_crossing_npz(crossing, folder / name)
        else:
            write_crossing(crossing, folder / name)
    for other in ("notes.txt", "map.toml", "summary.json", ".hidden.csv"):
        (folder / other).write_text("not a crossing\n")
    (folder / "sub").mkdir()
    with caplog.at_level("WARNING", logger="ishm.io.inputs"):
        assert expand_inputs(folder) == [folder / "a.npz", folder / "b.csv", folder / "c.csv"]
    assert not caplog.records                      # recordings, not a simulation: nothing to warn
    assert expand_inputs([folder / "notes.txt", folder]) == [folder / "notes.txt"] + expand_inputs(folder)


def test_simulation_files_without_manifest_are_read_with_a_warning(tmp_path, caplog):
    files = _campaign(tmp_path / "runs", manifest=False)
    with caplog.at_level("WARNING", logger="ishm.io.inputs"):
        crossings = read_many([tmp_path / "runs"])
    assert [c.speed_kmh for c in crossings] == [90.0, 120.0, 150.0]             # sorted by name
    assert sorted(files) == [tmp_path / "runs" / n for n in sorted(f.name for f in files)]
    [record] = caplog.records
    assert "no manifest.json" in record.getMessage() and "unfinished" in record.getMessage()


def test_a_file_the_manifest_lists_must_be_there(tmp_path):
    files = _campaign(tmp_path / "runs")
    files[1].unlink()
    with pytest.raises(CrossingFormatError) as err:
        read_many([tmp_path / "runs"])
    msg = str(err.value)
    assert "\n" not in msg and "manifest.json" in msg and f"lists {files[1].name}, which is missing" in msg


@pytest.mark.parametrize("text, says", [
    ("{", "not valid JSON"),
    ('{"format": "something-else"}', "not an ishm simulation manifest"),
    ('{"format": "ishm-simulation-manifest", "version": 9, "crossings": []}', "version 9"),
    ('{"format": "ishm-simulation-manifest", "version": 1, "crossings": [{"file": "../x.csv"}]}', "a file in"),
    ('{"format": "ishm-simulation-manifest", "version": 1, "crossings": []}', "lists no crossing files"),
])
def test_a_bad_manifest_is_one_clear_line(tmp_path, text, says):
    _campaign(tmp_path / "runs", manifest=False)
    (tmp_path / "runs" / "manifest.json").write_text(text)
    with pytest.raises(CrossingFormatError, match=says) as err:
        read_many([tmp_path / "runs"])
    assert "\n" not in str(err.value) and "manifest.json" in str(err.value)


def test_a_folder_without_crossing_files_is_one_clear_line(tmp_path):
    from ishm.cli import main
    from ishm.io import expand_inputs

    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "README.md").write_text("nothing here\n")
    with pytest.raises(CrossingFormatError) as err:
        expand_inputs([empty])
    assert str(err.value).startswith(f"folder {empty} holds no crossing files") and "\n" not in str(err.value)
    assert main(["identify", str(empty)]) == 2


def test_a_folder_of_logger_exports_is_read_with_their_sidecars(tmp_path):
    import shutil

    from ishm.io import expand_inputs, read_any

    folder = tmp_path / "exports"
    shutil.copytree(EXPORTS, folder)            # exports, sidecars, a README and the script that writes them
    files = expand_inputs([folder])
    assert [f.name for f in files] == ["catman.txt", "dewesoft.csv", "phyphox.csv"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        crossings = read_many([folder])
    assert all(c.equals(read_any(f)) for c, f in zip(crossings, files))


def test_identify_a_folder_reads_the_same_crossings_as_its_files(tmp_path, capsys):
    import json
    import shutil

    from ishm.cli import main

    files = _campaign(tmp_path / "runs", npz_at=2)
    exports = tmp_path / "exports"
    shutil.copytree(EXPORTS, exports)
    for folder, names in ((tmp_path / "runs", [f.name for f in files]),
                          (exports, ["catman.txt", "dewesoft.csv", "phyphox.csv"])):
        status = main(["identify", *(str(folder / n) for n in names), "--json"])
        assert status in (0, 1)                  # answered or refused: these 3-run campaigns are refused
        listed = capsys.readouterr().out
        assert main(["identify", str(folder), "--json"]) == status
        assert capsys.readouterr().out == listed
    # the runs are named by the files the folder stood for
    assert sorted(run["file"] for run in json.loads(listed)["runs"]) == names


@pytest.mark.slow
def test_identify_reads_an_ishm_simulate_folder_through_its_manifest(two_runs_folder, capsys):
    import json

    from ishm.cli import main

    out = two_runs_folder                                    # written by ishm simulate --speeds 160,120
    manifest = json.loads((out / "manifest.json").read_text())
    files = [str(out / c["file"]) for c in manifest["crossings"]]
    assert main(["identify", *files, "--json"]) == 1         # two runs: refused (exit 1), with the runs listed
    listed = capsys.readouterr().out
    assert main(["identify", str(out), "--json"]) == 1
    assert capsys.readouterr().out == listed
    assert sorted(run["file"] for run in json.loads(listed)["runs"]) == sorted(c["file"] for c in manifest["crossings"])


# =============================================================================== read and read_many
@pytest.mark.parametrize("reader", ["read", "read_many"])
def test_no_input_files_is_one_clear_line(reader):
    import ishm.io

    with pytest.raises(CrossingFormatError, match=r"^no input files given: give crossing files") as caught:
        getattr(ishm.io, reader)([])
    assert "\n" not in str(caught.value)


def test_an_upper_case_npz_suffix_is_read_as_the_binary_format(tmp_path):
    # the folder listing takes .NPZ as a crossing file: the reader must take it as npz too
    from ishm.io import read, write_crossing_npz

    written = write_crossing_npz(tiny_crossing(120.0), tmp_path / "run.npz").rename(tmp_path / "RUN.NPZ")
    for crossings in (read(written), read(tmp_path), [read_crossing(written)]):
        assert len(crossings) == 1 and crossings[0].equals(tiny_crossing(120.0))


def test_a_manifest_given_as_a_file_says_to_give_its_folder(tmp_path):
    from ishm.io import read

    _campaign(tmp_path / "runs")
    with pytest.raises(CrossingFormatError, match=r"is the manifest of an `ishm simulate` folder, not a crossing; "
                                                  r"give the folder .*runs to read the crossings it lists$"):
        read(tmp_path / "runs" / "manifest.json")
    assert [c.speed_kmh for c in read(tmp_path / "runs")] == [120.0, 90.0, 150.0]


@pytest.mark.parametrize("reader", ["read", "read_many"])
def test_warnings_name_the_line_that_called_the_reader(tmp_path, reader):
    import ishm.io
    from ishm.io import ChannelSpec, ColumnMap

    t = np.arange(60) / 100.0
    path = tmp_path / "log.csv"                                   # its time column has no unit: assumed s, warned
    path.write_text("t,A (m/s2)\n" + "".join(f"{ti:.10g},{np.sin(ti):.10g}\n" for ti in t), encoding="utf-8")
    column_map = ColumnMap(time_column="t", speed_kmh=100.0, entry_time_s=0.1, span_m=10.0, train=GEOMETRY,
                           direction="forward", channels=(ChannelSpec("A", "bogie", 2, "front", 1.25),))
    with pytest.warns(UserWarning, match="assumed seconds") as caught:
        getattr(ishm.io, reader)([path], column_map)
    assert {Path(w.filename).name for w in caught} == {Path(__file__).name}
