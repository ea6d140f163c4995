"""Benchmark: `ishm identify` on 6 runs (target: <= 1 s) and on 16 crossing CSVs (target: <= 2 s).

    python benchmarks/identify_speed.py [--repeats N] [--against REV] [--no-docs]

Simulates two campaigns of the 33.3 m reference bridge (track irregularity and noise):

* 6 runs at 100-200 km/h, 500 Hz, bogie channels, npz files (a small campaign);
* 16 crossings at 80-200 km/h, 1 kHz, all bogie sensors, crossing CSVs;

then times `ishm identify` on each:

* as a user runs it: the `ishm` program in a fresh process (the interpreter's start, the
  imports, reading and identification), wall and CPU time (the child's user + system), the
  median and the least of N runs;
* where the time goes: each run has -v, whose log times each stage from the command's start
  (the identification's imports and the reading, the cancellation, the bridge fit, the rest of
  the identification); the interpreter's start, the command line's imports, the output and the
  exit are the rest of the wall time.  From the run of median wall time.

With ``--against REV`` (a git revision of this repository) each run is paired with one of that
revision's code (its ``ishm`` from ``git archive``, first on the path) on the same files, the two
in turn: the ratios of each pair's wall and CPU times, their median and spread, hold where the
machine's speed drifts during the benchmark; and the two answers' largest relative difference.
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import sim
from sim.simulate import Irregularity, SimulationSettings, simulate_to_folder

#: The two campaigns: (label, speeds in km/h, sampling rate in Hz, file format).
CAMPAIGNS = (("6 runs", np.arange(100.0, 201.0, 20.0), 500.0, "npz"),
             ("16 crossings", np.linspace(80, 200, 16), 1000.0, "csv"))
#: The `ishm` program as the console script runs it.
PROGRAM = [sys.executable, "-c", "import sys; from ishm.cli import run; sys.argv[0] = 'ishm'; sys.exit(run())"]
#: The -v log's stages, timed from the command's start: (label, the text of the log line that ends it).
STAGES = (("identification's imports and reading", "cli: read"), ("validation and cancellation", "cancellation:"),
          ("bridge fit", "fit: the loaded bridge"), ("verdict, unloaded estimate, coherence", "answer:"))


def _fresh_run(files, code_dir: str | None = None) -> tuple:
    """One fresh `ishm -v identify FILES --json` (``code_dir``'s ishm first on the path, or this
    environment's): wall s, CPU s (user + system), exit status, its log, its JSON answer."""
    env = None
    if code_dir is not None:
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([code_dir, os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))
    before = os.times()
    t0 = time.perf_counter()
    # run from the files' folder: from the repository, `python -c` would import its ishm before the path's
    done = subprocess.run([*PROGRAM, "-v", "identify", *files, "--json"], capture_output=True, text=True, env=env,
                          cwd=Path(files[0]).parent)
    wall = time.perf_counter() - t0
    after = os.times()
    cpu = (after.children_user - before.children_user) + (after.children_system - before.children_system)
    return wall, cpu, done.returncode, done.stderr, done.stdout


def _numbers(text: str) -> list:
    """Every number of a JSON answer, in order (the empty list for no answer)."""
    def walk(value):
        if isinstance(value, bool) or value is None or isinstance(value, str):
            return []
        if isinstance(value, (int, float)):
            return [float(value)]
        items = value.values() if isinstance(value, dict) else value
        return [x for item in items for x in walk(item)]

    try:
        return walk(json.loads(text))
    except ValueError:
        return []


def _largest_difference(a: str, b: str) -> float:
    """The largest relative difference between two JSON answers' numbers (inf where their shapes differ)."""
    x, y = _numbers(a), _numbers(b)
    if len(x) != len(y):
        return float("inf")
    diffs = [abs(u - v) / max(abs(u), abs(v)) for u, v in zip(x, y) if u != v and np.isfinite(u) and np.isfinite(v)]
    return max(diffs, default=0.0)


def _baseline_code(revision: str, into: str) -> str:
    """``revision``'s ishm package extracted into the folder ``into`` (git archive); its path."""
    root = Path(__file__).resolve().parents[1]
    archive = subprocess.run(["git", "-C", str(root), "archive", revision, "ishm"], capture_output=True)
    if archive.returncode != 0:
        print(f"identify_speed.py: --against {revision}: git archive failed: {archive.stderr.decode().strip()}",
              file=sys.stderr)
        sys.exit(2)
    subprocess.run(["tar", "-x", "-C", into], input=archive.stdout, check=True)
    return into


def _report_pairs(revision: str, runs, baseline_runs) -> None:
    """Print the paired ratios of ``runs`` to ``baseline_runs`` (in turn, one pair each)."""
    walls = [a[0] / b[0] for a, b in zip(runs, baseline_runs)]
    cpus = [a[1] / b[1] for a, b in zip(runs, baseline_runs)]
    statuses = sorted({r[2] for r in baseline_runs})
    print(f"  against {revision} (run in turn, {len(walls)} pairs; its exit {', '.join(map(str, statuses))}): "
          f"its wall median {statistics.median(r[0] for r in baseline_runs):.2f} s")
    print(f"    wall ratio: median {statistics.median(walls):.3f} (from {min(walls):.3f} to {max(walls):.3f}); "
          f"CPU ratio: median {statistics.median(cpus):.3f} (from {min(cpus):.3f} to {max(cpus):.3f})")
    print(f"    answers: largest relative difference {_largest_difference(runs[0][4], baseline_runs[0][4]):.1e}")


def _stage_ends(log: str) -> list:
    """Each stage's end, s from the command's start (the -v log's clock); None for a stage the log
    does not show (a refused campaign stops early)."""
    stamps = [(float(m.group(1)), m.group(2)) for m in re.finditer(r"^ishm \[\s*([\d.]+) s\] (.*)$", log, re.M)]
    return [next((t for t, text in stamps if marker in text), None) for _, marker in STAGES]


def _report(label, files, fs_hz, file_format, runs) -> None:
    """Print one campaign's figures."""
    size = sum(Path(f).stat().st_size for f in files) / 1e6
    walls, cpus = [r[0] for r in runs], [r[1] for r in runs]
    statuses = sorted({r[2] for r in runs})
    median_run = sorted(runs, key=lambda r: r[0])[len(runs) // 2]
    print(f"ishm identify on {label} ({len(files)} {file_format} files, {size:.0f} MB, {fs_hz:.0f} Hz, "
          f"bogie channels), {len(runs)} fresh processes (exit {', '.join(map(str, statuses))}):")
    print(f"  wall: median {statistics.median(walls):.2f} s, least {min(walls):.2f} s")
    print(f"  CPU (user + system): median {statistics.median(cpus):.2f} s, least {min(cpus):.2f} s")
    if any(status not in (0, 1) for status in statuses):
        print(f"  a run failed; its stderr:\n{median_run[3]}")
    ends = _stage_ends(median_run[3])
    print("  where the time goes (the median run's -v log):")
    start = 0.0
    for (stage, _), end in zip(STAGES, ends):
        print(f"    {stage:<48} " + (f"{end - start:5.2f} s" if end is not None else "    — (not in the log)"))
        start = end if end is not None else start
    print(f"    {'the rest: interpreter, ishm.cli imports, output':<48} {median_run[0] - start:5.2f} s")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=7, help="fresh processes per campaign (default 7)")
    p.add_argument("--against", metavar="REV", help="pair each run with one of this git revision's code")
    p.add_argument("--no-docs", action="store_true", help="do not write this run into docs/benchmarks.md")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as code:
        baseline = _baseline_code(args.against, code) if args.against else None
        for label, speeds, fs_hz, file_format in CAMPAIGNS:
            _campaign(label, speeds, fs_hz, file_format, args.repeats, baseline, args.against)


def _campaign(label, speeds, fs_hz, file_format, repeats: int, baseline: str | None, revision: str | None) -> None:
    """Simulate one campaign and time `ishm identify` on it (paired with ``baseline``'s code if given)."""
    st = SimulationSettings(fs_hz=fs_hz, channels=("bogies",), irregularity=Irregularity(seed=1),
                            noise_rms_m_s2=0.0049, direction="reverse")
    with tempfile.TemporaryDirectory() as tmp:
        simulate_to_folder(sim.bridge_preset("steel-33"), sim.train_preset("articulated-004"), speeds, tmp, st,
                           file_format=file_format)
        files = sorted(str(p) for p in Path(tmp).glob(f"crossing_*.{file_format}"))
        _fresh_run(files)                                   # the file cache warmed, not counted
        if baseline is not None:
            _fresh_run(files, baseline)                     # (its byte-compiled modules written, not counted)
        runs, baseline_runs = [], []
        for _ in range(repeats):
            runs.append(_fresh_run(files))
            if baseline is not None:
                baseline_runs.append(_fresh_run(files, baseline))
        _report(label, files, fs_hz, file_format, runs)
        if baseline is not None:
            _report_pairs(revision, runs, baseline_runs)


if __name__ == "__main__":
    from _docs import documented      # beside this script: its report goes into docs/benchmarks.md

    with documented(__file__):
        main()
