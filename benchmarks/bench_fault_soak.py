"""Soak: fault-heavy grid runs in one worker process, with its resident memory over time.

    python benchmarks/bench_fault_soak.py [--runs 200] [--every 20]

Each run loses one or two robots at random ticks, drops links in bursts and takes the base down
for a while (random 40 x 40 map, 2-5 robots, both strategies): every fault path of the brain and
the hooks, run after run in the same process as a sweep worker would. Prints the RSS curve (MB)
and its growth; memory must stay flat (no state leaking between runs).
"""

from __future__ import annotations

import argparse
import resource
import time
from pathlib import Path


def rss_mb() -> float:
    """Current resident set size [MB] (Linux /proc; peak RSS elsewhere)."""
    status = Path("/proc/self/status")
    if status.exists():
        for line in status.read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def params(i: int) -> dict:
    robots = 2 + i % 4
    faults = [
        f"lose:any@5-{60 + i % 50}",
        "burst:0.1,0.3",
        f"base-down:{20 + i % 30}-{90 + i % 40}",
    ]
    if robots > 2:
        faults.insert(1, "lose:any@30-150")
    return {
        "map": "random",
        "size": (40, 40),
        "robots": robots,
        "strategy": ("base", "rendezvous")[i % 2],
        "connection_time": 100.0,
        "faults": faults,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--every", type=int, default=20)
    args = ap.parse_args()

    from marsbullet.runs import run_by_name

    run_by_name("explore", params(0), 0)  # imports and JIT out of the curve
    start = rss_mb()
    curve = [(0, start)]
    t0 = time.perf_counter()
    completed = lost = 0
    for i in range(1, args.runs + 1):
        rec = run_by_name("explore", params(i), i)
        completed += rec["completed"]
        lost += len(rec["lost_robots"])
        if i % args.every == 0:
            curve.append((i, rss_mb()))
    wall = time.perf_counter() - t0
    print(f"{args.runs} fault-heavy runs in {wall:.1f} s ({wall / args.runs * 1000:.0f} ms/run)")
    print(f"completed {completed}/{args.runs}, robots lost {lost}")
    print("runs  RSS [MB]")
    for n, mb in curve:
        print(f"{n:4d}  {mb:8.1f}")
    print(f"growth after warm-up: {curve[-1][1] - start:+.1f} MB over {args.runs} runs")


if __name__ == "__main__":
    main()
