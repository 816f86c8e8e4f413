"""Do rovers really get stuck in squeezed cells? Drive through some, and through open ones.

    python experiments/physics/squeezed_cells.py [--per-pool 20] [--seed 1] [--out FILE.json]
                                                [--docs docs/physics.md] [--docs-only]

On the canonical rugged map at the exploration heightfield (2 m cells), with the lateral-room
check switched off, picks, per level 3 and 4, cells that the check would keep out ("squeezed":
keep-out ground inside the cell on both sides of its centre) and open cells (neither axis
squeezed), each with both neighbours along the free axis drivable, and drives one rover from
one neighbour's centre through the cell to the other's (physics defaults, one world per drive).
Writes per drive the cells, level, status and peak tilt, and per pool the failures: the
evidence behind ``terrain.traversability.LATERAL_ROOM`` (docs/physics.md). ``--docs`` writes
the table of the result into the page's generated block; ``--docs-only`` from the JSON at
``--out`` without driving (a test checks the committed page against the committed JSON).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from marsbullet.bodies.physics.checks import default_urdf
from marsbullet.bodies.physics.config import PhysicsConfig
from marsbullet.bodies.physics.urdf import read_rover_urdf
from marsbullet.bodies.physics.world import PhysicsWorld
from marsbullet.terrain.heightfield import HeightfieldConfig, build_heightfield
from marsbullet.terrain.maps import load_map
from marsbullet.terrain.traversability import (
    LATERAL_ROOM,
    RoverLimits,
    TraversabilityMap,
    squeeze_by_axis,
)

OUT = Path(__file__).parent / "reference" / "squeezed_cells.json"
DOCS_WHO = "python experiments/physics/squeezed_cells.py --docs"


def docs_table(result: dict) -> str:
    """The page's table: per level, stuck drives and the median peak tilt, squeezed vs open."""
    from scipy.stats import fisher_exact

    rows = [
        "| cells driven through | level 3: stuck, median peak tilt "
        "| level 4: stuck, median peak tilt |",
        "|---|---|---|",
    ]
    stuck = {"squeezed": [0, 0], "open": [0, 0]}
    for kind in ("squeezed", "open"):
        cells = []
        for level in (3, 4):
            pool = result[f"{kind} L{level}"]
            stuck[kind][0] += pool["failed"]
            stuck[kind][1] += pool["driven"]
            every = " (every such cell)" if pool["driven"] == pool["cells_in_pool"] else ""
            cells.append(
                f"{pool['failed']} of {pool['driven']}{every}, {pool['median_peak_tilt_deg']:.1f}°"
            )
        rows.append(f"| {kind} | " + " | ".join(cells) + " |")
    (a, n), (b, m) = stuck["squeezed"], stuck["open"]
    p = fisher_exact([[a, n - a], [b, m - b]]).pvalue
    rows.append(
        f"\nTogether {a} of {n} against {b} of {m} (Fisher's exact test, two-sided p = {p:.2f});"
        f" {result['wall_s']:.0f} s wall (`{result['command'].strip()}`)."
    )
    return "\n".join(rows)


def candidates(
    m: TraversabilityMap, hazard: np.ndarray, axis_mask: np.ndarray, axis: str, level: int
):
    """(from, through, to) cells: ``through`` in the mask and of ``level``, both neighbours
    along ``axis`` drivable."""
    h, w = hazard.shape
    out = []
    for y in range(1, h - 1):
        for x in range(1, w - 1):
            if not axis_mask[y, x] or m.keep_out[y, x] or hazard[y, x] != level:
                continue
            a, b = ((x - 1, y), (x + 1, y)) if axis == "x" else ((x, y - 1), (x, y + 1))
            if not (m.keep_out[a[1], a[0]] or m.keep_out[b[1], b[0]]):
                out.append((a, (x, y), b))
    return out


def drive(terrain, hf: HeightfieldConfig, a, through, b) -> dict:
    with PhysicsWorld(terrain, PhysicsConfig(), seed=0, heightfield=hf) as world:
        rover = world.add_rover(a, yaw=math.atan2(b[1] - a[1], b[0] - a[0]))
        world.settle(1.0)
        rover.follow(world.cells_to_world([through, b]))
        peak = 0.0
        for _ in range(1200):  # 60 s: a 4 m drive takes ~20 s
            world.step()
            peak = max(peak, math.degrees(rover.pose.tilt))
            if rover.status != "driving":
                break
        return {
            "from": a,
            "through": through,
            "to": b,
            "level": int(terrain.hazard[through[1], through[0]]),
            "status": str(rover.status),
            "fault": rover.fault,
            "peak_tilt_deg": round(peak, 1),
        }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-pool", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--docs", type=Path, default=None, help="page with the table's block")
    ap.add_argument("--docs-only", action="store_true", help="table from --out, no driving")
    args = ap.parse_args(argv)
    from marsbullet.core.docblocks import read_page, write_block
    from marsbullet.core.errors import InputError

    try:
        if args.docs is not None:
            read_page(args.docs, DOCS_WHO)  # fail before the drives
        if args.docs_only:
            if args.docs is None:
                raise InputError("--docs-only", "needs --docs PAGE")
            write_block(args.docs, DOCS_WHO, docs_table(json.loads(args.out.read_text())))
            return 0
    except (InputError, OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    terrain = load_map("rugged")
    hf = HeightfieldConfig.exploration()
    built = build_heightfield(terrain, hf)
    limits = RoverLimits.from_model(read_rover_urdf(default_urdf()), built.spacing)
    # the map without the check: which cells it would add
    m = TraversabilityMap.from_heights(
        built.heights, built.frame, built.spacing, limits, terrain.hazard, lateral_room=0.0
    )
    k = round(built.frame.cell_size / built.spacing)
    room = math.ceil(LATERAL_ROOM / built.spacing - 1e-9)
    across_y, across_x = squeeze_by_axis(m.vertex_keep_out, k, m.patch, room)
    pools = {}
    for level in (3, 4):  # the same levels on both sides: squeezed cells are mostly level 4
        # walls south and north: driven along x; walls west and east: along y
        pools[f"squeezed L{level}"] = candidates(
            m, terrain.hazard, across_y & ~across_x, "x", level
        ) + candidates(m, terrain.hazard, across_x & ~across_y, "y", level)
        pools[f"open L{level}"] = candidates(m, terrain.hazard, ~across_y & ~across_x, "x", level)
    rng = np.random.default_rng(args.seed)
    out: dict = {"per_pool": args.per_pool, "seed": args.seed, "lateral_room_m": LATERAL_ROOM}
    for name, pool in pools.items():
        pick = rng.choice(len(pool), size=min(args.per_pool, len(pool)), replace=False)
        runs = []
        for i in pick:
            runs.append(drive(terrain, hf, *pool[int(i)]))
            r = runs[-1]
            print(f"{name:12s} {r['through']} L{r['level']} {r['status']} {r['peak_tilt_deg']}")
        failed = sum(r["status"] != "arrived" for r in runs)
        out[name] = {
            "cells_in_pool": len(pool),
            "driven": len(runs),
            "failed": failed,
            "median_peak_tilt_deg": float(np.median([r["peak_tilt_deg"] for r in runs])),
            "drives": runs,
        }
        print(f"== {name}: {failed} of {len(runs)} failed (pool {len(pool)})")
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    out["command"] = "python experiments/physics/squeezed_cells.py " + " ".join(argv or [])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.out} ({out['wall_s']} s)")
    if args.docs is not None:
        write_block(args.docs, DOCS_WHO, docs_table(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
