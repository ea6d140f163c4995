"""Simulated campaigns that several test files share, each simulated once per test session.

A campaign takes seconds to minutes to simulate, so every test that asks for one of these
fixtures is marked ``slow`` (``python -m pytest -m "not slow"`` runs the unit tests alone);
:func:`pytest_collection_modifyitems` refuses a test that uses one without the marker.

Every campaign is seeded: the same crossings, sample for sample, in every session.  A campaign
is written once, as ``ishm simulate`` writes it (one ``.npz`` per speed and ``manifest.json``),
and its crossings are read back from those files: the ``.npz`` round trip is exact
(``test_io_native.py``), so the crossings equal those :func:`sim.simulate.simulate` returns.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import sim
from ishm import read_crossing
from sim.simulate import Irregularity, SimulationSettings, simulate_to_folder

#: The campaign fixtures below; a test that uses one must be marked slow.
CAMPAIGNS = ("two_runs_folder", "two_runs", "sweep_folder", "sweep", "demo_like_folder", "demo_like")


def pytest_collection_modifyitems(config, items):
    for item in items:
        used = set(getattr(item, "fixturenames", ())) & set(CAMPAIGNS)
        if used and item.get_closest_marker("slow") is None:
            raise pytest.UsageError(f"{item.nodeid} uses the simulated campaign {sorted(used)[0]} and must be "
                                    "marked @pytest.mark.slow")


def _files(folder: Path) -> list:
    """The crossing files of a simulated folder, in its manifest's order (by speed)."""
    manifest = json.loads((folder / "manifest.json").read_text(encoding="utf-8"))
    return [folder / c["file"] for c in manifest["crossings"]]


@pytest.fixture(scope="session")
def two_runs_folder(tmp_path_factory) -> Path:
    """Two crossings of the 11 m bridge, written by ``ishm simulate``: a folder of .npz files and its manifest.

    The articulated-004 train at 160 and 120 km/h (given in that order), 200 Hz, the bogie
    channels, and the command's defaults for the rest (German low-disturbance track, 0.0049 m/s²
    sensor noise, seed 0).  Two runs are too few for an identification: ``ishm identify``
    refuses them (exit 1) at once, with the runs listed.
    """
    from ishm.cli import main

    folder = tmp_path_factory.mktemp("two_runs") / "runs"
    status = main(["simulate", "--bridge", "fictitious-11", "--speeds", "160,120", "--fs", "200", "--channels",
                   "bogies", "--format", "npz", "--workers", "1", "--out", str(folder), "-q"])
    assert status == 0
    return folder


@pytest.fixture(scope="session")
def two_runs(two_runs_folder) -> list:
    """The files of :func:`two_runs_folder`, as strings, sorted by name (120 km/h first)."""
    return sorted(str(p) for p in two_runs_folder.glob("crossing_*.npz"))


@pytest.fixture(scope="session")
def sweep_folder(tmp_path_factory) -> Path:
    """A speed sweep of the 33.3 m steel bridge: articulated-004, last bogie first, 140-260 km/h.

    Four speeds (140, 180, 220, 260 km/h), 200 Hz, channels b2_front and bridge_mid, smooth rails
    and no sensor noise (the defaults of :class:`sim.simulate.SimulationSettings`).
    """
    folder = tmp_path_factory.mktemp("sweep") / "runs"
    settings = SimulationSettings(fs_hz=200.0, channels=("b2_front", "bridge_mid"), direction="reverse")
    simulate_to_folder(sim.bridge_preset("steel-33"), sim.train_preset("articulated-004"), [140, 180, 220, 260],
                       folder, settings, workers=1, file_format="npz")
    return folder


@pytest.fixture(scope="session")
def sweep(sweep_folder) -> list:
    """The crossings of :func:`sweep_folder`, slowest first."""
    return [read_crossing(f) for f in _files(sweep_folder)]


@pytest.fixture(scope="session")
def demo_like_folder(tmp_path_factory) -> Path:
    """A smaller version of the demo's campaign on the 33.3 m steel bridge, seven speeds 110-200 km/h.

    The articulated-004 train with 3 % bogie scatter (seed 1), last bogie first; German
    low-disturbance track (1-80 m) with 10 % wheel roughness (seed 1); 0.0049 m/s² sensor noise
    (seed 1); 500 Hz, the bogie channels.
    """
    folder = tmp_path_factory.mktemp("demo_like") / "runs"
    train = sim.train_preset("articulated-004").with_scatter(0.03, seed=1)
    settings = SimulationSettings(fs_hz=500.0, channels=("bogies",), noise_rms_m_s2=0.0049, direction="reverse",
                                  irregularity=Irregularity("german-low", (1.0, 80.0), wheel_roughness=0.1, seed=1),
                                  seed=1)
    simulate_to_folder(sim.bridge_preset("steel-33"), train, [110, 125, 140, 155, 170, 185, 200], folder, settings,
                       workers=1, file_format="npz")
    return folder


@pytest.fixture(scope="session")
def demo_like(demo_like_folder) -> list:
    """The crossings of :func:`demo_like_folder`, slowest first."""
    return [read_crossing(f) for f in _files(demo_like_folder)]
