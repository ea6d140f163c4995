"""Benchmark: the full speed sweep of Reiterer et al. (2023) and the stiff-solver reference.

    python benchmarks/sweep.py [--workers N] [--skip-reference]

Prints wall times for the 361-speed sweep (60-420 km/h in 1 km/h steps, 33.3 m
steel bridge, articulated train, 5 modes, 1 kHz output) with and without CSV
writing, and the per-speed time and peak differences against
scipy.integrate.solve_ivp (Radau and LSODA, rtol 1e-8) for one speed.
"""

import argparse
import tempfile
import time

import numpy as np

import sim
from sim.reference import reference_crossing
from sim.simulate import SimulationSettings, parse_speeds, simulate, simulate_to_folder


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    p.add_argument("--skip-reference", action="store_true", help="skip the slow solve_ivp comparison")
    p.add_argument("--no-docs", action="store_true", help="do not write this run into docs/benchmarks.md")
    args = p.parse_args()
    bridge = sim.bridge_preset("steel-33")
    train = sim.train_preset("articulated-004")
    speeds = parse_speeds("60:420:1")

    st = SimulationSettings(fs_hz=1000.0, channels=("default",))
    t0 = time.perf_counter()
    crossings = simulate(bridge, train, speeds, st, workers=args.workers)
    t_sweep = time.perf_counter() - t0
    n_ch = len(crossings[0].channels)
    samples = sum(c.n_samples for c in crossings)
    peaks = np.array([np.abs(c.samples("bridge_mid")).max() for c in crossings])
    print(f"sweep without CSV: {len(speeds)} speeds, {n_ch} channels, {samples} samples per channel: "
          f"{t_sweep:.1f} s ({1e3 * t_sweep / len(speeds):.1f} ms per speed)")
    top = np.argsort(peaks)[::-1]
    print("largest midspan accelerations: " + ", ".join(f"{speeds[i]:.0f} km/h {peaks[i]:.2f} m/s²" for i in top[:4]))
    del crossings

    csv_channels = ("b2_front", "b2_rear", "b6_front", "b6_rear", "b11_front", "b11_rear",
                    "c1_front", "c2_rear", "bridge_mid", "bridge_mid_disp")
    st_csv = SimulationSettings(fs_hz=1000.0, channels=csv_channels)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        simulate_to_folder(bridge, train, speeds, tmp, st_csv, workers=args.workers)
        t_csv = time.perf_counter() - t0
    print(f"sweep with CSV writing ({len(csv_channels)} channels, 10 digits): {t_csv:.1f} s")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        simulate_to_folder(bridge, train, speeds, tmp, st, workers=args.workers, file_format="npz")
        t_npz = time.perf_counter() - t0
    print(f"sweep with binary .npz writing ({n_ch} channels): {t_npz:.1f} s")

    if args.skip_reference:
        return
    speed = 135.0
    st1 = SimulationSettings(fs_hz=1000.0, channels=("b2_front", "b2_rear", "c1_front", "bridge_mid"),
                             anti_alias=False)
    t0 = time.perf_counter()
    fast = simulate(bridge, train, [speed], st1)[0]
    t_fast = time.perf_counter() - t0
    print(f"one speed ({speed:g} km/h) alone with the Newmark solver: {t_fast:.2f} s")
    tight = None
    for method, rtol in (("Radau", 1e-8), ("LSODA", 1e-8), ("Radau", 1e-5), ("LSODA", 1e-5)):
        t0 = time.perf_counter()
        _, ref, names = reference_crossing(bridge, train, speed, st1, method=method, rtol=rtol)
        t_ref = time.perf_counter() - t0
        if tight is None:
            tight = ref
        diff = np.abs(fast.data).max(0) / np.abs(ref).max(0) - 1
        own = np.abs(ref).max(0) / np.abs(tight).max(0) - 1
        print(f"solve_ivp {method} (rtol {rtol:g}): {t_ref:.1f} s = {t_ref / t_fast:.0f}x one Newmark run, "
              f"{t_ref / (t_sweep / len(speeds)):.0f}x the per-speed sweep time; Newmark peaks vs it "
              + ", ".join(f"{n} {100 * d:+.3f} %" for n, d in zip(names, diff))
              + "; its own peak error vs Radau 1e-8: " + ", ".join(f"{100 * d:+.3f} %" for d in own))


if __name__ == "__main__":
    from _docs import documented      # beside this script: its report goes into docs/benchmarks.md

    with documented(__file__):
        main()
