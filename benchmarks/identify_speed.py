"""Benchmark: `ishm identify` on 6 runs (target: <= 1 s) and on 16 crossing CSVs (target: <= 2 s).

    python benchmarks/identify_speed.py [--no-docs]

Simulates two campaigns of the 33.3 m reference bridge (track irregularity and noise):

* 6 runs at 100-200 km/h, 500 Hz, bogie channels, npz files (a small campaign);
* 16 crossings at 80-200 km/h, 1 kHz, all bogie sensors, crossing CSVs;

then times `ishm identify` on each two ways:

* as a user runs it: a fresh Python process running the command line (the
  interpreter's start, the imports, reading and identification), best of 3;
* in this process, through the command line's entry point (reading and
  identification only; the modules are already imported), best of 3.
"""

import argparse
import contextlib
import io
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import sim
from ishm.cli import main as ishm_main
from sim.simulate import Irregularity, SimulationSettings, simulate_to_folder

REPEATS = 3

#: The two campaigns: (label, speeds in km/h, sampling rate in Hz, file format).
CAMPAIGNS = (("6 runs", np.arange(100.0, 201.0, 20.0), 500.0, "npz"),
             ("16 crossings", np.linspace(80, 200, 16), 1000.0, "csv"))


def _timed(files) -> tuple:
    """Best of REPEATS wall times (s) of `ishm identify FILES --json` in a fresh process and in this one,
    with the exit statuses."""
    fresh = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", "import sys; from ishm.cli import main; sys.exit(main())",
                               "identify", *files, "--json"], capture_output=True, text=True)
        fresh.append(time.perf_counter() - t0)
    inside = []
    for _ in range(REPEATS):
        out = io.StringIO()
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(out):
            code = ishm_main(["identify", *files, "--json"])
        inside.append(time.perf_counter() - t0)
    return min(fresh), done.returncode, min(inside), code


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--no-docs", action="store_true", help="do not write this run into docs/benchmarks.md")
    p.parse_args()
    for label, speeds, fs_hz, file_format in CAMPAIGNS:
        st = SimulationSettings(fs_hz=fs_hz, channels=("bogies",), irregularity=Irregularity(seed=1),
                                noise_rms_m_s2=0.0049, direction="reverse")
        with tempfile.TemporaryDirectory() as tmp:
            simulate_to_folder(sim.bridge_preset("steel-33"), sim.train_preset("articulated-004"), speeds, tmp, st,
                               file_format=file_format)
            files = sorted(str(p) for p in Path(tmp).glob(f"crossing_*.{file_format}"))
            size = sum(Path(f).stat().st_size for f in files) / 1e6
            fresh, fresh_code, inside, inside_code = _timed(files)
        print(f"ishm identify on {label} ({len(files)} {file_format} files, {size:.0f} MB, {fs_hz:.0f} Hz, "
              f"bogie channels), best of {REPEATS}:")
        print(f"  fresh process (as a user runs it): {fresh:.2f} s (exit {fresh_code})")
        print(f"  in process, modules imported:      {inside:.2f} s (exit {inside_code})")


if __name__ == "__main__":
    from _docs import documented      # beside this script: its report goes into docs/benchmarks.md

    with documented(__file__):
        main()
