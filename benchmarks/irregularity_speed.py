"""Benchmark: generating and evaluating a track irregularity profile (target: well under 0.1 s each).

    python benchmarks/irregularity_speed.py

Times, best of 5 in this process, the generation of a 2 km German low-interference profile at
5 cm (40 001 samples) and 100 000 evaluations of it at random positions.
"""

import argparse
import time

import numpy as np

from sim.irregularity import generate_profile

REPEATS = 5


def best_of(fn, repeats: int = REPEATS) -> float:
    """The shortest of ``repeats`` wall times of ``fn()``, s."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--no-docs", action="store_true", help="do not write this run into docs/benchmarks.md")
    p.parse_args()
    t_gen = best_of(lambda: generate_profile("german-low", 2000.0, dx_m=0.05, seed=1))
    profile = generate_profile("german-low", 2000.0, dx_m=0.05, seed=1)
    xq = np.random.default_rng(1).uniform(0.0, 2000.0, 100_000)
    t_eval = best_of(lambda: profile.evaluate(xq))
    print(f"generate a 2 km profile at 5 cm (40 001 samples): {1e3 * t_gen:.1f} ms (best of {REPEATS})")
    print(f"evaluate it at 100 000 positions:                {1e3 * t_eval:.1f} ms (best of {REPEATS})")


if __name__ == "__main__":
    from _docs import documented      # beside this script: its report goes into docs/benchmarks.md

    with documented(__file__):
        main()
