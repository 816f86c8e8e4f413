"""Benchmark: the sweep runner against the same runs one after another in one process.

Measures, as medians over ``--repeats`` repetitions,

* **speed-up on 2 workers**: the paper's exploration sweep (``experiments/sweeps/exploration.toml``,
  restricted to ``--seeds`` seeds per configuration; 40 configurations) run sequentially in this
  process (``Params`` + ``run`` called directly, nothing stored) vs ``run_sweep(workers=2)``
  into a fresh store (spawn, pickling, Parquet + JSON commit with fsync, manifest, summary);
  target >= 1.8x;
* **control**: the same runs split in two halves over two bare spawned processes (no runner, no
  store) — the best speed-up a two-process split gets out of the machine;
* **runner overhead per run**: ``run_sweep`` of ``--noop`` runs of a command that does nothing,
  on 1 worker process, divided by the number of runs (everything the runner adds to a run:
  validation, key, dispatch, result transfer, atomic Parquet + JSON writes with fsync, the
  worker's start), without worker recycling and with the default recycling every 100 runs.

Usage::

    python benchmarks/bench_sweep.py --seeds 1 --repeats 3

The machine is shared (2 cores): the load average is printed next to the figures.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from marsbullet.core.config import StrictModel

REPO = Path(__file__).resolve().parents[1]


class Params(StrictModel):
    """The no-op command used to time the runner itself."""

    i: int = 0


def run(params: Params, seed: int) -> dict:
    return {"i": params.i, "seed": seed}


def _busy_fraction(interval: float = 1.0) -> float:
    """Fraction of all CPUs busy over ``interval`` seconds (from /proc/stat)."""

    def sample() -> tuple[int, int]:
        with open("/proc/stat") as fh:
            values = [int(v) for v in fh.readline().split()[1:]]
        return values[3] + values[4], sum(values)  # idle + iowait, total

    idle0, total0 = sample()
    time.sleep(interval)
    idle1, total1 = sample()
    return 1.0 - (idle1 - idle0) / max(1, total1 - total0)


def wait_idle(limit_s: float) -> float:
    """Wait (up to ``limit_s``) for a quiet machine: other users' load spoils a speed-up."""
    deadline = time.monotonic() + limit_s
    busy = _busy_fraction()
    while busy > 0.1 and time.monotonic() < deadline:
        busy = _busy_fraction()
    return busy


def _subset(seeds: int):
    from marsbullet.sweep import load_sweep

    sweep = load_sweep(REPO / "experiments" / "sweeps" / "exploration.toml")
    tasks = tuple(t for t in sweep.tasks if t.seed < seeds)
    return dataclasses.replace(sweep, tasks=tasks, seeds=tuple(range(seeds)))


def sequential(sweep) -> tuple[float, float]:
    """Wall and CPU seconds of the runs one after another in this process."""
    t0, c0 = time.perf_counter(), time.process_time()
    for task in sweep.tasks:
        module = importlib.import_module(task.module)
        module.run(module.Params(**task.params), task.seed)
    return time.perf_counter() - t0, time.process_time() - c0


def _run_half(tasks) -> None:
    for task in tasks:
        module = importlib.import_module(task.module)
        module.run(module.Params(**task.params), task.seed)


def two_plain_processes(sweep) -> float:
    """Control: the runs split in two halves (alternating) in two bare spawned processes, no
    runner at all — the best a 2-process split gets out of this machine."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    halves = [sweep.tasks[0::2], sweep.tasks[1::2]]
    t0 = time.perf_counter()
    procs = [ctx.Process(target=_run_half, args=(h,)) for h in halves]
    for p in procs:
        p.start()
    for p in procs:
        p.join()
    return time.perf_counter() - t0


def through_runner(sweep, workers: int, max_tasks_per_child: int = 100) -> tuple[float, float]:
    """Wall seconds of ``run_sweep`` and the CPU seconds its runs got (sum over workers)."""
    from marsbullet.sweep import load_summary, run_sweep

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = run_sweep(
            sweep,
            Path(tmp) / "out",
            workers=workers,
            progress=False,
            max_tasks_per_child=max_tasks_per_child,
        )
        wall = time.perf_counter() - t0
        cpu = float(load_summary(Path(tmp) / "out")["cpu_s"].sum())
    assert res.statuses.get("ok") == len(sweep.tasks), res.statuses
    return wall, cpu


def noop_sweep(n: int):
    from marsbullet.sweep import parse_sweep

    os.environ["MARSBULLET_RUN_COMMANDS"] = "noop=bench_sweep"
    return parse_sweep(f'name = "noop"\ncommand = "noop"\nseeds = {n}\n')


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=1, help="seeds per configuration (paper: 20)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--noop", type=int, default=200, help="no-op runs for the overhead figure")
    ap.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    ap.add_argument(
        "--wait-idle",
        type=float,
        default=0.0,
        metavar="S",
        help="before each timing wait up to S seconds for the CPUs to be >= 90%% idle",
    )
    args = ap.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parent))  # spawned workers import bench_sweep

    sweep = _subset(args.seeds)
    n = len(sweep.tasks)
    seq, par, cores, plain = [], [], [], []
    for r in range(args.repeats):
        busy = [wait_idle(args.wait_idle)] if args.wait_idle else []
        wall, _ = sequential(sweep)
        seq.append(wall)
        busy += [wait_idle(args.wait_idle)] if args.wait_idle else []
        plain.append(two_plain_processes(sweep))
        busy += [wait_idle(args.wait_idle)] if args.wait_idle else []
        wall, cpu = through_runner(sweep, 2)
        par.append(wall)
        # CPU the runs got per second of wall time: 2.0 on two idle cores. Linux shares CPU
        # between sessions (autogroups), so on a busy shared machine a sweep gets less than two
        # cores however many processes it starts; then no runner can reach 2x.
        cores.append(cpu / wall)
        print(
            f"repeat {r + 1}: sequential {seq[-1]:.1f} s, runner 2 workers {par[-1]:.1f} s "
            f"(x{seq[-1] / par[-1]:.2f}; runs got {cores[-1]:.2f} cores), "
            f"two plain processes {plain[-1]:.1f} s (x{seq[-1] / plain[-1]:.2f}), "
            f"load {os.getloadavg()[0]:.2f}"
            + (f", CPUs busy before: {', '.join(f'{b:.0%}' for b in busy)}" if busy else ""),
            file=sys.stderr,
        )
    noop = noop_sweep(args.noop)
    # Per run, without worker recycling; then with the default recycling (every 100 runs),
    # whose cost is one worker start (interpreter + imports) per 100 runs.
    over = [through_runner(noop, 1, 10**6)[0] / args.noop for _ in range(args.repeats)]
    recycled = [through_runner(noop, 1, 100)[0] / args.noop for _ in range(args.repeats)]
    figures = {
        "runs": n,
        "seeds_per_config": args.seeds,
        "sequential_s": statistics.median(seq),
        "runner_2_workers_s": statistics.median(par),
        "speedup_2_workers": statistics.median(s / p for s, p in zip(seq, par, strict=True)),
        "cores_obtained": statistics.median(cores),
        "two_plain_processes_s": statistics.median(plain),
        "speedup_two_plain_processes": statistics.median(
            s / p for s, p in zip(seq, plain, strict=True)
        ),
        "overhead_per_run_ms": 1e3 * statistics.median(over),
        "overhead_per_run_recycled_ms": 1e3 * statistics.median(recycled),
        "repeats": args.repeats,
        "loadavg_1min": os.getloadavg()[0],
    }
    if args.json:
        print(json.dumps(figures))
    else:
        print(
            f"exploration sweep subset: {n} runs ({args.seeds} seed(s) x 40 configurations)\n"
            f"  sequential, one process : {figures['sequential_s']:.1f} s (median)\n"
            f"  runner, 2 workers       : {figures['runner_2_workers_s']:.1f} s (median)\n"
            f"  speed-up                : x{figures['speedup_2_workers']:.2f} (target >= 1.8)\n"
            f"  CPU the runs obtained   : {figures['cores_obtained']:.2f} cores (2.0 = idle box)\n"
            f"  control: 2 bare processes, no runner: x{figures['speedup_two_plain_processes']:.2f}"
            f" ({figures['two_plain_processes_s']:.1f} s)\n"
            f"runner overhead per run   : {figures['overhead_per_run_ms']:.1f} ms "
            f"(median of {args.repeats} x {args.noop} no-op runs on 1 worker, no recycling)\n"
            f"  with recycling every 100: {figures['overhead_per_run_recycled_ms']:.1f} ms"
        )


if __name__ == "__main__":
    main()
