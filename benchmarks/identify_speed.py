"""Benchmark: `ishm identify` on 16 crossing CSVs (target: <= 2 s).

    python benchmarks/identify_speed.py

Simulates 16 crossings of the 33.3 m reference bridge (80-200 km/h, 1 kHz,
all bogie sensors, track irregularity and noise), writes them as crossing
CSVs, then times `ishm identify` on them two ways:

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


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--no-docs", action="store_true", help="do not write this run into docs/benchmarks.md")
    p.parse_args()
    speeds = np.linspace(80, 200, 16)
    st = SimulationSettings(fs_hz=1000.0, channels=("bogies",), irregularity=Irregularity(seed=1),
                            noise_rms_m_s2=0.0049, direction="reverse")
    with tempfile.TemporaryDirectory() as tmp:
        simulate_to_folder(sim.bridge_preset("steel-33"), sim.train_preset("articulated-004"), speeds, tmp, st)
        files = sorted(str(p) for p in Path(tmp).glob("crossing_*.csv"))
        size = sum(Path(f).stat().st_size for f in files) / 1e6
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
    print(f"ishm identify on {len(files)} crossings ({size:.0f} MB of CSV, 24 bogie channels each), best of {REPEATS}:")
    print(f"  fresh process (as a user runs it): {min(fresh):.2f} s (exit {done.returncode})")
    print(f"  in process, modules imported:      {min(inside):.2f} s (exit {code})")


if __name__ == "__main__":
    from _docs import documented      # beside this script: its report goes into docs/benchmarks.md

    with documented(__file__):
        main()
