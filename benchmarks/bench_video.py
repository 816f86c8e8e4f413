"""Benchmark: rendering traces to H.264 MP4 (medians over ``--repeats``).

* ``top`` view at 640x480, encoding included: target >= 100 frames/s.
* ``3d`` view at 320x240 (replay scene, tiny renderer, no shadows): target >= 20 frames/s.
* a 60 s clip (30 fps, 1800 frames, top view) of a 100x100 physics exploration: <= 60 s.

The traces come from real runs: a 48x48 grid exploration, and a 100x100 physics exploration
(default map) cut at ``--physics-ticks`` brain ticks (a full physics run takes tens of minutes;
render cost depends on frames and frame size, not on the run's length). Each figure is given in
wall time and in CPU time of this process (the machine is shared: wall time includes other
load; ffmpeg encodes in its own process, so CPU time excludes encoding). The trace size of a
full run is estimated from bytes per tick.

Usage::

    python benchmarks/bench_video.py --repeats 3 [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from marsbullet.core.config import validate
from marsbullet.missions import exploration
from marsbullet.video.render import render_trace
from marsbullet.video.trace import TraceWriter, load_trace


def make_trace(path: Path, params: dict, seed: int = 0) -> Path:
    if not path.exists():
        exploration.run(validate(exploration.Params, params), seed, hooks=[TraceWriter(path)])
    return path


def timed(fn) -> tuple[float, float]:
    w, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w, time.process_time() - c


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--frames", type=int, default=300, help="frames per fps measurement")
    ap.add_argument("--physics-ticks", type=int, default=150)
    ap.add_argument("--cache", default=os.path.join(tempfile.gettempdir(), "marsbullet-bench"))
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    grid = make_trace(cache / "grid48.npz", {"map": "random", "size": (48, 48), "robots": 3})
    phys = make_trace(
        cache / f"physics100_{args.physics_ticks}.npz",
        {"body": "physics", "robots": 3, "max_steps": args.physics_ticks},
    )
    out = cache / "out.mp4"
    results: dict[str, dict] = {}

    def measure(name, trace, view, size, frames, speed=None):
        walls, cpus = [], []
        for _ in range(args.repeats):
            n = [0]

            def go(n=n):
                n[0] = render_trace(
                    trace, out, view, size, 30.0, speed, progress=False, max_frames=frames
                )

            w, c = timed(go)
            walls.append(w)
            cpus.append(c)
        w, c = statistics.median(walls), statistics.median(cpus)
        results[name] = {
            "frames": n[0],
            "wall_s": round(w, 3),
            "cpu_s": round(c, 3),
            "fps_wall": round(n[0] / w, 1),
            "fps_cpu": round(n[0] / c, 1),
        }
        print(name, results[name], file=sys.stderr)

    tg, tp = load_trace(grid), load_trace(phys)
    measure("top_640x480_grid48", tg, "top", (640, 480), args.frames)
    measure("top_640x480_physics100", tp, "top", (640, 480), args.frames)
    measure("3d_320x240_physics100", tp, "3d", (320, 240), args.frames)
    measure("3d_320x240_grid48", tg, "3d", (320, 240), args.frames)
    span = float(tp["time"][-1] - tp["time"][0])
    measure("clip60s_top_physics100", tp, "top", (640, 480), None, speed=span / 60.0)
    ticks = int(tp["tick"][-1])
    size = phys.stat().st_size
    results["trace_physics100"] = {
        "ticks": ticks,
        "bytes": size,
        "bytes_per_tick": round(size / max(ticks, 1), 1),
        # a full default 100x100 physics exploration runs on the order of 3000 brain ticks
        "estimated_full_run_mb_at_5000_ticks": round(size / max(ticks, 1) * 5000 / 1e6, 2),
    }
    if args.json:
        print(json.dumps(results, sort_keys=True))
    else:
        for k, v in results.items():
            print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
