"""Peak RSS of a full-scale physics exploration run, in fresh processes. Not a test.

    python benchmarks/bench_memory.py                  # 3 runs, median peak RSS  [target <= 300 MB]
    python benchmarks/bench_memory.py --kernels numba  # the same with the compiled planner kernels
    python benchmarks/bench_memory.py --stages         # RSS around the world build, one run

Each run is ``marsbullet explore --map rugged --strategy rendezvous --robots 3
--connection-time 400 --body physics --seed 0 --json --max-steps 50`` in a fresh interpreter:
the peak is reached while PyBullet builds the 160k-vertex heightfield, before the first step,
so 50 steps measure the same peak as the whole run. The peak is the child's own ``ru_maxrss``
(``os.wait4``), not the benchmark's.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

RUN = [
    "explore",
    "--map",
    "rugged",
    "--strategy",
    "rendezvous",
    "--robots",
    "3",
    "--connection-time",
    "400",
    "--body",
    "physics",
    "--seed",
    "0",
    "--json",
]

# The child: the CLI run, optionally on another kernel backend, optionally printing its RSS
# around the world build to stderr (wrapping PhysicsWorld; benchmark only).
CHILD = """
import json, sys
from marsbullet.missions import exploration
exploration.KERNELS["physics"] = {kernels!r}
if {stages!r}:
    from marsbullet.bodies.physics import world as W

    def rss():
        out = {{}}
        for line in open("/proc/self/status"):
            key, _, value = line.partition(":")
            if key in ("VmRSS", "VmHWM"):
                out[key] = round(int(value.split()[0]) / 1024)
        return out

    def wrap(fn, before, after):
        def wrapped(self, *a, **k):
            print(json.dumps([before, rss()]), file=sys.stderr)
            out = fn(self, *a, **k)
            print(json.dumps([after, rss()]), file=sys.stderr)
            return out
        return wrapped

    W.PhysicsWorld.__init__ = wrap(W.PhysicsWorld.__init__, "before the world", "world built")
    W.PhysicsWorld._make_terrain = wrap(
        W.PhysicsWorld._make_terrain, "before the terrain shape", "terrain body made"
    )
from marsbullet.cli.main import main
sys.argv = ["marsbullet", *{argv!r}]
main()
"""


def run_child(kernels: str, steps: int, stages: bool = False) -> tuple[float, list]:
    """One fresh run: (peak RSS [MB], stage rows if asked for)."""
    code = CHILD.format(kernels=kernels, stages=stages, argv=[*RUN, "--max-steps", str(steps)])
    proc = subprocess.Popen(
        [sys.executable, "-c", code],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode:
        raise SystemExit(f"child failed ({proc.returncode}):\n{err}")
    rows = [json.loads(line) for line in err.splitlines() if line.startswith('["')]
    return usage.ru_maxrss / 1024, rows  # Linux: ru_maxrss is in KB


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--steps", type=int, default=50, help="--max-steps of each run")
    p.add_argument("--kernels", choices=["numpy", "numba"], default="numpy")
    p.add_argument("--stages", action="store_true", help="RSS around the world build, one run")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)

    if args.stages:
        peak, rows = run_child(args.kernels, args.steps, stages=True)
        print("| stage | RSS MB | peak so far MB |\n|---|---|---|")
        for name, mem in rows:
            print(f"| {name} | {mem['VmRSS']} | {mem['VmHWM']} |")
        print(f"| whole run (ru_maxrss) | | {peak:.0f} |")
        return
    peaks = [run_child(args.kernels, args.steps)[0] for _ in range(args.repeats)]
    result = {
        "kernels": args.kernels,
        "runs": len(peaks),
        "median_mb": round(statistics.median(peaks), 1),
        "min_mb": round(min(peaks), 1),
        "max_mb": round(max(peaks), 1),
        "peaks_mb": [round(v, 1) for v in peaks],
    }
    if args.json:
        print(json.dumps(result))
        return
    print(
        f"peak RSS, 100x100 rugged physics run (kernels={args.kernels}): median "
        f"{result['median_mb']} MB over {len(peaks)} fresh runs "
        f"({result['min_mb']}-{result['max_mb']})  [target <= 300 MB]"
    )


if __name__ == "__main__":
    main()
