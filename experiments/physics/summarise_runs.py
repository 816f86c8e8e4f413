"""One row per physics exploration run of one or more sweep stores: how it ended, its rovers.

    python experiments/physics/summarise_runs.py STORE [STORE ...] --out FILE.csv

For each run (finished or failed): its parameters (size, robots, strategy, line of sight,
seed), status, termination, stall reason, rovers tipped / fallen through the terrain /
stranded, every lost rover as cause@cell(hazard, manoeuvre), simulated time and CPU seconds.
Prints the totals. The committed summaries of the rover checks were written with it.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import Counter
from pathlib import Path

from marsbullet.sweep.store import ResultStore

COLUMNS = (
    "size", "robots", "strategy", "line_of_sight", "seed", "status", "termination",
    "stall_reason", "tipped", "fell_through_terrain", "stranded", "lost", "sim_time_s", "cpu_s",
)  # fmt: skip


def rows(store: Path) -> list[dict]:
    out = []
    for c in ResultStore(store).commits():
        p, r = c["params"], c.get("record") or {}
        lost = "; ".join(
            f"{x['cause']}@{x['cell'][0]},{x['cell'][1]}(L{x['hazard']}, {x['manoeuvre']})"
            for x in r.get("lost_rovers", [])
        )
        size = p.get("size") or [None, None]
        out.append(
            {
                "size": f"{size[0]}x{size[1]}" if p.get("map") == "random" else p.get("map"),
                "robots": p.get("robots"),
                "strategy": p.get("strategy"),
                "line_of_sight": p.get("line_of_sight"),
                "seed": c["seed"],
                "status": c["status"],
                "termination": r.get("termination", ""),
                "stall_reason": r.get("stall_reason") or "",
                "tipped": r.get("tipped", ""),
                "fell_through_terrain": r.get("fell_through_terrain", ""),
                "stranded": len(r.get("stranded_robots", [])) if r else "",
                "lost": lost,
                "sim_time_s": r.get("sim_time", ""),
                "cpu_s": round(float(c.get("cpu_s") or 0.0), 1),
            }
        )
    return sorted(out, key=lambda x: tuple(str(x[k]) for k in COLUMNS[:5]))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("stores", nargs="+", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    table = [row for s in args.stores for row in rows(s)]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with args.out.open("w", newline="") as fh:
        w = csv.DictWriter(fh, COLUMNS)
        w.writeheader()
        w.writerows(table)
    ok = [r for r in table if r["status"] == "ok"]
    causes = Counter(x.split("@")[0] for r in ok for x in r["lost"].split("; ") if x)
    print(
        f"{len(table)} runs ({dict(Counter(r['status'] for r in table))}); "
        f"ends {dict(Counter(r['termination'] for r in ok))}; "
        f"rovers {sum(r['robots'] for r in ok)}; "
        f"lost {dict(causes)} -> {args.out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
