"""Radios where the link decides: the paper's 10 km site (100 m cells) on the grid.

    python experiments/radio/link_budget.py [--seeds 5] [--out DIR]
                                           [--docs docs/studies/radio.md] [--docs-only]

On the 200 m site (2 m cells) the UHF link model decides nothing: every grid run is the
``paper`` run. The paper sets its site at 10 km x 10 km "to have a realistic limitation of
communication range"; at that scale (``cell_size = 100``) this runs the grid body on the
canonical rugged map, connectionTime 400, 2-5 robots, both strategies, under the range-only
``paper`` radio (the reference), ``uhf`` (5 W), ``wifi`` (0.1 W) and a UHF power sweep (0.05,
0.5, 50 W); timed exchanges are not among them (their base-station runs at this scale take
minutes each). Per arm and robot count: the means of the runs, and F4
(base - rendezvous time-mean unique data, over base) on the arm against the reference, paired by
seed, by the analysis plan's rule (paired t, Holm over this report's components, the rank test
beside it). Writes ``runs.csv``, ``means.csv`` and ``verdicts.csv`` into ``--out``; ``--docs``
writes the tables into the page's generated block, ``--docs-only`` from the committed CSVs.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path
from typing import Any

import numpy as np

from marsbullet.core.docblocks import read_page, write_block
from marsbullet.core.errors import InputError
from marsbullet.missions.exploration import Params, run
from marsbullet.report.verdicts import adjust, component
from marsbullet.studies import plan

OUT = Path(__file__).parent / "link_budget"
DOCS_WHO = "python experiments/radio/link_budget.py --docs"
CELL = 100.0  # [m] the paper's scale: 100 x 100 cells, 10 km a side
ROBOTS = (2, 3, 4, 5)
#: arm label -> the run parameters it adds (the reference first)
ARMS: dict[str, dict[str, Any]] = {
    "paper (range only)": {"radio": "paper"},
    "uhf 5 W": {"radio": "uhf"},
    "wifi 0.1 W": {"radio": "wifi"},
    "uhf 0.05 W": {"radio": "uhf", "radio_power": 0.05},
    "uhf 0.5 W": {"radio": "uhf", "radio_power": 0.5},
    "uhf 50 W": {"radio": "uhf", "radio_power": 50.0},
}
REFERENCE = "paper (range only)"
METRICS = ("steps", "moves_per_cell", "mean_unique", "requests", "exchanges")


def measure(seeds: int) -> list[dict[str, Any]]:
    out = []
    for arm, extra in ARMS.items():
        for strategy in ("base", "rendezvous"):
            for n in ROBOTS:
                for seed in range(seeds):
                    params = Params(
                        map="rugged",
                        strategy=strategy,
                        robots=n,
                        connection_time=400.0,
                        cell_size=CELL,
                        **extra,
                    )
                    rec = run(params, seed)
                    out.append(
                        {
                            "arm": arm,
                            "strategy": strategy,
                            "robots": n,
                            "seed": seed,
                            "completed": bool(rec["completed"]),
                            "steps": rec["steps"],
                            "moves_per_cell": round(rec["movement_per_cell"], 6),
                            "mean_unique": round(float(np.mean(rec["mean_unique_data"])), 4),
                            "requests": rec["requests"],
                            "exchanges": rec["exchanges"],
                        }
                    )
                print(arm, strategy, n, file=sys.stderr)
    return out


def read_rows(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def means(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    groups: dict[tuple, list[dict]] = {}
    for r in runs:
        groups.setdefault((r["arm"], r["strategy"], int(r["robots"])), []).append(r)
    out = []
    for arm in ARMS:
        for strategy in ("base", "rendezvous"):
            for n in ROBOTS:
                rs = groups[(arm, strategy, n)]
                done = [r for r in rs if str(r["completed"]) == "True"]
                row: dict[str, Any] = {"arm": arm, "strategy": strategy, "robots": n}
                row["completed"] = f"{len(done)}/{len(rs)}"
                for m in METRICS:
                    row[m] = round(float(np.mean([float(r[m]) for r in done])), 3)
                out.append(row)
    return out


def verdicts(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """F4 per arm and robot count against the reference, by the plan's rule."""
    idx = {(r["arm"], r["strategy"], int(r["robots"]), int(r["seed"])): r for r in runs}
    seeds = sorted({int(r["seed"]) for r in runs})
    comps = []
    for arm in list(ARMS)[1:]:
        for n in ROBOTS:
            sides = []
            for a in (REFERENCE, arm):
                base = np.array([float(idx[(a, "base", n, s)]["mean_unique"]) for s in seeds])
                rdv = np.array([float(idx[(a, "rendezvous", n, s)]["mean_unique"]) for s in seeds])
                sides.append((base - rdv, base))
            f = plan.finding("F4")
            comps.append(
                component(
                    f"F4 [{arm}]",
                    f"robots={n}",
                    sides[0],
                    sides[1],
                    margin=f.margin,
                    level=plan.LEVEL,
                    labels=(REFERENCE, arm),
                )
            )
    out = []
    for c in adjust(comps, plan.ALPHA):
        out.append(
            {
                "arm": c.labels[1],
                "robots": int(c.component.split("=")[1]),
                "n": c.n,
                "reference_relative": round(c.grid.relative, 4),
                "arm_relative": round(c.physics.relative, 4),
                "arm_low": round(c.physics.rel_low, 4),
                "arm_high": round(c.physics.rel_high, 4),
                "verdict": c.verdict,
                "reference_verdict": c.grid_verdict,
                "rank_disagrees": c.rank_disagrees,
            }
        )
    return out


def _write(rows: list[dict[str, Any]], path: Path) -> None:
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def docs_table(mean_rows: list[dict[str, Any]], verdict_rows: list[dict[str, Any]]) -> str:
    by = {(r["arm"], r["strategy"], int(r["robots"])): r for r in mean_rows}
    lines = [
        "**Rendezvous runs** per arm (means over seeds; base-station runs below):",
        "",
        "| arm | robots | completed | steps | requests | exchanges | unique data at risk "
        "| F4 relative effect [95 % CI] | F4 verdict against range only | rank test |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    ver = {(r["arm"], int(r["robots"])): r for r in verdict_rows}
    for arm in ARMS:
        for n in ROBOTS:
            r = by[(arm, "rendezvous", n)]
            v = ver.get((arm, n))
            if v is None:  # the reference: its own F4
                ref = next(x for x in verdict_rows if int(x["robots"]) == n)
                f4 = f"{float(ref['reference_relative']):+.2f}"
                verdict, rank = f"(reference: {ref['reference_verdict']})", ""
            else:
                f4 = (
                    f"{float(v['arm_relative']):+.2f} "
                    f"[{float(v['arm_low']):+.2f}, {float(v['arm_high']):+.2f}]"
                )
                verdict = f"**{v['verdict']}**"
                rank = f"differs: {v['rank_disagrees']}" if v["rank_disagrees"] else "agrees"
            lines.append(
                f"| {arm} | {n} | {r['completed']} | {float(r['steps']):.0f} "
                f"| {float(r['requests']):.1f} | {float(r['exchanges']):.1f} "
                f"| {float(r['mean_unique']):.1f} | {f4} | {verdict} | {rank} |"
            )
    lines += [
        "",
        "**Base-station runs** per arm (their exchanges are within the 200 m short range of the "
        "base; requests: none):",
        "",
        "| arm | robots | steps | exchanges | unique data at risk |",
        "|---|---|---|---|---|",
    ]
    for arm in ARMS:
        for n in ROBOTS:
            r = by[(arm, "base", n)]
            lines.append(
                f"| {arm} | {n} | {float(r['steps']):.0f} | {float(r['exchanges']):.1f} "
                f"| {float(r['mean_unique']):.1f} |"
            )
    n_seeds = verdict_rows[0]["n"]
    lines += [
        "",
        f"Grid body, canonical rugged map at 100 m cells (10 km a side), connectionTime 400, "
        f"seeds 0-{int(n_seeds) - 1} (`experiments/radio/link_budget/`). Verdicts by the "
        f"analysis plan's rule, Holm over these {len(verdict_rows)} components; relative effect "
        "> 0 is the paper's direction.",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--docs", type=Path, default=None, help="page with the tables' block")
    ap.add_argument("--docs-only", action="store_true", help="tables from --out, no runs")
    args = ap.parse_args(argv)
    try:
        if args.seeds < 2:
            raise InputError("--seeds", "must be at least 2 (a paired test needs two)")
        if args.docs is not None:
            read_page(args.docs, DOCS_WHO)
        if args.docs_only:
            if args.docs is None:
                raise InputError("--docs-only", "needs --docs PAGE")
            text = docs_table(
                read_rows(args.out / "means.csv"), read_rows(args.out / "verdicts.csv")
            )
            write_block(args.docs, DOCS_WHO, text)
            return 0
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    runs = measure(args.seeds)
    args.out.mkdir(parents=True, exist_ok=True)
    _write(runs, args.out / "runs.csv")
    _write(means(runs), args.out / "means.csv")
    _write(verdicts(runs), args.out / "verdicts.csv")
    text = docs_table(read_rows(args.out / "means.csv"), read_rows(args.out / "verdicts.csv"))
    if args.docs is not None:
        write_block(args.docs, DOCS_WHO, text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
