"""Link-model benchmarks. Not a test: run by hand and report the figures.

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
from marsbullet.missions.exploration import Params, prepare, run
from marsbullet.missions.prepared import run_prepared
from marsbullet.terrain import link
from marsbullet.terrain.heightfield import HeightfieldConfig
from marsbullet.terrain.maps import load_map


def _median_us(stmt, number: int, repeats: int) -> tuple[float, float]:
    # process time, not wall time: other jobs share the machine's two cores
    times = timeit.repeat(stmt, number=number, repeat=repeats, timer=time.process_time)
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
            t0 = time.process_time()
            for c in cells:
                model.up(link.LONG, 2 * start + 1, 2 * int(c))
            per.append(1e6 * (time.process_time() - t0) / len(cells))
        print(f"first check of a pair, {radio}: median {statistics.median(per):.0f} us")


def _timed_run(radio: str, seed: int, cold: bool) -> tuple[float, int]:
    """CPU seconds of one grid run (process time: the machine is shared) and the cell pairs
    its link model computed."""
    if cold:
        link._HEIGHTS.clear()
    t0 = time.process_time()
    prepared = prepare(Params(radio=radio), seed)
    run_prepared(prepared)
    dt = time.process_time() - t0
    model = prepared.episode.body.links
    return dt, 0 if model is None else len(model._cache)


def runs(seeds: int) -> None:
    run(Params(robots=1), 0)  # compile the numba kernels once
    variants = (("paper", False), ("uhf", False), ("uhf", True), ("wifi", False))
    times: dict = {v: [] for v in variants}
    pairs: dict = {v: [] for v in variants}
    ratios: dict = {v: [] for v in variants}
    _timed_run("uhf", 0, cold=False)  # the heights of the warm runs
    for seed in range(seeds):
        # the variants of one seed back to back, so the machine's load drifts little between
        # a run and the paper run it is compared with
        for v in variants:
            dt, n = _timed_run(v[0], seed, v[1])
            times[v].append(dt)
            pairs[v].append(n)
        for v in variants:
            ratios[v].append(times[v][-1] / times[("paper", False)][-1])
    for v in variants:
        label = f"{v[0]}{' (cold: builds the heights)' if v[1] else ''}"
        print(
            f"| {label} | {statistics.median(times[v]):.3f} | {min(times[v]):.3f} | "
            f"{statistics.median(ratios[v]):.2f}x | {statistics.median(pairs[v]):.0f} |"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    print(
        f"cached link check on the grid body, median over {args.repeats} x 100k calls [us of CPU]:"
    )
    print("| radio | short link (neighbour) | long link (across the map) |")
    print("|---|---|---|")
    link_checks(args.repeats)
    print(
        f"\ngrid run, rendezvous x3 on rugged, seeds 0-{args.seeds - 1}, CPU seconds; the ratio "
        "is the median over seeds of run / the same seed's paper run:"
    )
    print("| radio | median [s] | best [s] | / paper | cell pairs computed |")
    print("|---|---|---|---|---|")
    runs(args.seeds)


if __name__ == "__main__":
    main()
