"""Grid-body benchmarks. Not a test: run by hand and report the figures.

    python benchmarks/bench_grid.py            # single run, scaling, and the full paper sweep
    python benchmarks/bench_grid.py --no-sweep # skip the ~3-5 minute sweep

Targets: one 5-robot rendezvous run on the 100x100 rugged map <= 0.5 s; the full paper
exploration sweep (800 runs) <= 5 min with 2 worker processes on a 2-core machine.
"""

from __future__ import annotations

import argparse
import statistics
import time

from marsbullet.missions.exploration import Params, run
from marsbullet.studies.exploration import study_specs
from marsbullet.sweep import map_runs


def timed(params: Params, seed: int) -> tuple[float, dict]:
    t0 = time.perf_counter()
    rec = run(params, seed)
    return time.perf_counter() - t0, rec


def median_run(params: Params, repeats: int) -> tuple[float, float, dict]:
    times, rec = [], {}
    for seed in range(repeats):
        dt, rec = timed(params, seed)
        times.append(dt)
    return statistics.median(times), min(times), rec


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-sweep", action="store_true")
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()

    timed(Params(map="rugged", robots=1), 0)  # compile the numba kernels (cached afterwards)

    med, best, _ = median_run(Params(map="rugged", strategy="rendezvous", robots=5), args.repeats)
    print(
        f"single run, 5-robot rendezvous, rugged 100x100: median {med:.3f} s "
        f"(best {best:.3f} s) over {args.repeats} seeds  [target <= 0.5 s]"
    )
    med, best, _ = median_run(Params(map="rugged", strategy="base", robots=5), args.repeats)
    print(f"single run, 5-robot base station, rugged 100x100: median {med:.3f} s")

    print("\nscaling with map size (random rugged map, rendezvous, 3 robots):")
    print("| map | median s/run | steps | moves | s per 1k moves |")
    print("|---|---|---|---|---|")
    for side in (100, 200, 400):
        reps = 3 if side < 400 else 1
        med, _, rec = median_run(
            Params(map="random", size=(side, side), robots=3, max_steps=200_000), reps
        )
        print(
            f"| {side}x{side} | {med:.2f} | {rec['steps']} | {rec['moves']} | "
            f"{1000 * med / rec['moves']:.3f} |"
        )

    print("\nscaling with robot count (rugged 100x100, rendezvous):")
    print("| robots | median s/run | steps | moves | s per 1k moves |")
    print("|---|---|---|---|---|")
    for n in (1, 2, 5, 10):
        med, _, rec = median_run(Params(map="rugged", robots=n), 3)
        print(
            f"| {n} | {med:.3f} | {rec['steps']} | {rec['moves']} | "
            f"{1000 * med / rec['moves']:.3f} |"
        )

    if not args.no_sweep:
        specs = study_specs()
        t0 = time.perf_counter()
        map_runs(specs, workers=2, desc="paper sweep")
        dt = time.perf_counter() - t0
        print(
            f"\nfull paper exploration sweep: {len(specs)} runs in {dt:.0f} s on 2 workers "
            f"({dt / len(specs):.3f} s/run)  [target <= 300 s]"
        )


if __name__ == "__main__":
    main()
