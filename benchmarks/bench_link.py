"""Link-model benchmarks (issue 20). Not a test: run by hand and report the figures.

    python benchmarks/bench_link.py [--repeats 7] [--seeds 5]

Targets: a cached link check on the grid body <= 5 us median; a ``uhf`` grid run <= 1.5x a
``paper`` grid run (3-robot rendezvous, canonical rugged map). Runs are timed "warm" (the
radio's heightfield already built in this process, as in a sweep of many runs on one map) and
"cold" (every run builds it, as a single ``marsbullet explore`` does).
"""

from __future__ import annotations

import argparse
import statistics
import time
import timeit

import numpy as np

from marsbullet.bodies.grid.exploration import GridExplorationBody
from marsbullet.brain.exploration.body import BASE
from marsbullet.core.seeding import Streams
from marsbullet.missions.exploration import Params, run
from marsbullet.terrain import link
from marsbullet.terrain.heightfield import HeightfieldConfig
from marsbullet.terrain.maps import load_map


def _median_us(stmt, number: int, repeats: int) -> tuple[float, float]:
    times = timeit.repeat(stmt, number=number, repeat=repeats)
    per = [1e6 * t / number for t in times]
    return statistics.median(per), min(per)


def link_checks(repeats: int) -> None:
    terrain = load_map("rugged")
    heights = link.radio_heightfield(terrain, HeightfieldConfig(cell_size=2.0))
    h, w = terrain.shape
    start = (h // 2) * w + w // 2
    for radio in ("paper", "ray", "uhf", "wifi"):
        model = link.link_model(heights, radio, Streams(0))
        body = GridExplorationBody((h, w), 2, start, 3.0, 2.0, None, model)
        body.cells = [start + 1, start + 40 * w + 30]  # one neighbour, one across the map
        body.short_link(0, BASE), body.long_link(1, BASE)  # the pairs are now cached
        short, _ = _median_us(lambda b=body: b.short_link(0, BASE), 100_000, repeats)
        long_, best = _median_us(lambda b=body: b.long_link(1, BASE), 100_000, repeats)
        print(
            f"| {radio} | {short:.3f} | {long_:.3f} (best {best:.3f}) |",
        )
    # the first check of a pair: profile, diffraction, shadowing (what the cache saves)
    rng = np.random.default_rng(1)
    for radio in ("ray", "uhf", "wifi"):
        per = []
        for _ in range(repeats):
            model = link.link_model(heights, radio, Streams(0))
            cells = rng.integers(0, h * w, 300)
            t0 = time.perf_counter()
            for c in cells:
                model.up(link.LONG, 2 * start + 1, 2 * int(c))
            per.append(1e6 * (time.perf_counter() - t0) / len(cells))
        print(f"first check of a pair, {radio}: median {statistics.median(per):.0f} us")


def runs(seeds: int) -> None:
    run(Params(robots=1), 0)  # compile the numba kernels once
    out = {}
    for radio, cold in (("paper", False), ("uhf", False), ("uhf", True), ("wifi", False)):
        times, pairs = [], []
        for seed in range(seeds):
            if cold:
                link._HEIGHTS.clear()
            t0 = time.perf_counter()
            rec = run(Params(radio=radio), seed)
            times.append(time.perf_counter() - t0)
            pairs.append(rec["steps"])
        med = statistics.median(times)
        out[(radio, cold)] = med
        label = f"{radio}{' (cold)' if cold else ''}"
        ratio = med / out[("paper", False)]
        print(f"| {label} | {med:.3f} | {min(times):.3f} | {ratio:.2f}x |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    print(f"cached link check on the grid body, median over {args.repeats} x 100k calls [us]:")
    print("| radio | short link (neighbour) | long link (across the map) |")
    print("|---|---|---|")
    link_checks(args.repeats)
    print(f"\ngrid run, rendezvous x3 on rugged, median over seeds 0-{args.seeds - 1} [s]:")
    print("| radio | median | best | / paper |")
    print("|---|---|---|---|")
    link._HEIGHTS.clear()
    runs(args.seeds)


if __name__ == "__main__":
    main()
