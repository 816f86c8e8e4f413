"""One row per physics exploration run of one or more sweep stores: how it ended, its rovers.

    python experiments/physics/summarise_runs.py STORE [STORE ...] --out FILE.csv
    python experiments/physics/summarise_runs.py --docs PAGE --block NAME FILE.csv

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


WHO = "python experiments/physics/summarise_runs.py --docs"


def docs_table(path: Path) -> str:
    """How the runs of a committed summary ended, and every run that did not complete."""
    with path.open(newline="") as fh:
        table = list(csv.DictReader(fh))
    ends = Counter(r["termination"] for r in table if r["status"] == "ok")
    cpu = sum(float(r["cpu_s"] or 0) for r in table)
    lost = Counter(x.split("@")[0] for r in table for x in r["lost"].split("; ") if x)
    head = (
        f"{len(table)} runs ({sum(int(r['robots']) for r in table)} rovers): "
        f"{', '.join(f'{n} {k}' for k, n in sorted(ends.items()))}; rovers tipped "
        f"{sum(int(r['tipped'] or 0) for r in table)}, fallen through "
        f"{sum(int(r['fell_through_terrain'] or 0) for r in table)}, lost by cause "
        f"{dict(lost) or 'none'}; {cpu:.0f} s of CPU in all.\n"
    )
    bad = [r for r in table if r["termination"] != "completed"]
    if not bad:
        return head
    rows = "\n".join(
        f"| {r['size']} | {r['robots']} | {r['strategy']} | {r['line_of_sight']} | {r['seed']} "
        f"| {r['termination']}: {r['stall_reason']} | {r['lost'] or '-'} |"
        for r in bad
    )
    return (
        head + "\n| map | rovers | strategy | line of sight | seed | end | lost |\n"
        "|---|---|---|---|---|---|---|\n" + rows + "\n"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("stores", nargs="+", type=Path)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--docs", type=Path, help="write FILE.csv's table into this page's block")
    ap.add_argument("--block", default="", help="--docs: the block's name")
    args = ap.parse_args(argv)
    if args.docs:
        from marsbullet.core.docblocks import write_block

        who = f"{WHO} {args.block}".strip()
        write_block(args.docs, who, docs_table(args.stores[0]))
        return 0
    if args.out is None:
        ap.error("--out is required (or --docs)")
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
