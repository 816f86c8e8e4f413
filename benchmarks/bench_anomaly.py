"""Benchmark: the paper's Figs 4–5 anomaly sweep (80 runs) on 2 workers; target <= 60 s.

80 runs = 20 seeds × {2, 5} robots × {shared, not shared}, 100 steps each, ``extended_gradients``
on the paper field, through ``marsbullet.sweep.map_runs`` (spawned workers, so the figure
includes worker start-up and imports). Reports the median over ``--repeats`` repetitions of the
wall time, with the CPU seconds the runs obtained (children's user + system time) and the CPU
share of 2 cores they got — the machine is shared, so a low share means other load, not a slow
sweep. Also reports the sequential in-process CPU time per run.

Usage::

    python benchmarks/bench_anomaly.py --repeats 3 [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import time

from marsbullet.runs import get_command
from marsbullet.sweep import RunSpec, map_runs


def specs(seeds: int) -> list[RunSpec]:
    return [
        RunSpec("anomaly", {"robots": n, "share": share, "record_tracks": False}, seed)
        for n in (2, 5)
        for share in (True, False)
        for seed in range(seeds)
    ]


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def sweep_once(seeds: int, workers: int) -> tuple[float, float]:
    c0, t0 = _children_cpu(), time.perf_counter()
    records = map_runs(specs(seeds), workers=workers, progress=False)
    wall = time.perf_counter() - t0
    assert len(records) == 4 * seeds and all(r["distance_error"] for r in records)
    return wall, _children_cpu() - c0


def sequential_per_run(n: int = 8) -> float:
    cmd = get_command("anomaly")
    cmd.run({"robots": 2, "steps": 3}, 0)  # imports and first-call costs out of the figure
    c0 = time.process_time()
    for k in range(n):
        cmd.run({"robots": (2, 5)[k % 2], "share": k % 4 < 2, "record_tracks": False}, k)
    return (time.process_time() - c0) / n


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=20, help="seeds per configuration (paper: 20)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    walls, cpus, loads = [], [], []
    for k in range(args.repeats):
        loads.append(os.getloadavg()[0])
        wall, cpu = sweep_once(args.seeds, args.workers)
        walls.append(wall)
        cpus.append(cpu)
        sys.stderr.write(f"repeat {k + 1}: {wall:.1f} s wall, {cpu:.1f} s CPU\n")
    wall, cpu = statistics.median(walls), statistics.median(cpus)
    result = {
        "runs": 4 * args.seeds,
        "workers": args.workers,
        "repeats": args.repeats,
        "wall_s_median": round(wall, 2),
        "wall_s_all": [round(w, 2) for w in walls],
        "cpu_s_median": round(cpu, 2),
        "cpu_share_of_workers": round(cpu / (wall * args.workers), 2),
        "load_avg_1min_at_start": [round(v, 2) for v in loads],
        "sequential_cpu_s_per_run": round(sequential_per_run(), 3),
        "target_wall_s": 60.0,
        "meets_target": wall <= 60.0,
    }
    if args.json:
        sys.stdout.write(json.dumps(result, sort_keys=True) + "\n")
    else:
        for key, value in result.items():
            sys.stdout.write(f"{key}: {value}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
