"""Does a finding depend on the map? F1-F4 on the grid, the canonical map against 20 generated ones.

    python experiments/exploration/many_maps.py [--seeds 20] [--out DIR]
                                               [--docs docs/studies/exploration.md] [--docs-only]

Every study runs its seeds on the canonical rugged map, so each interval holds for that map
alone. This check runs the validation design's exploration sweep on the grid body twice: on the
canonical map (seeds 0..N-1) and on a generated 100 x 100 rugged map per seed (``map =
random``: seed s draws map s), connectionTime 400, 1-5 robots, both strategies. Per finding
component (the analysis plan's: F1 and F2 in path length per cell seen, F3 in steps, F4 in
time-mean unique data) the per-seed relative effect (> 0: the paper's direction) on each side,
its mean and 95 % t interval, and the difference of the two sides' means with its Welch
interval (the maps differ, so the sides are not paired). Writes ``many_maps.csv`` into
``--out``; ``--docs`` writes the table into the page's generated block, ``--docs-only`` from
the committed CSV without running (a test checks the committed page against the committed CSV).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from marsbullet.core.docblocks import read_page, write_block
from marsbullet.core.errors import InputError
from marsbullet.missions.exploration import Params, run
from marsbullet.report import inference

OUT = Path(__file__).parent / "many_maps"
DOCS_WHO = "python experiments/exploration/many_maps.py --docs"
ROBOTS = (1, 2, 3, 4, 5)
MAPS = ("canonical", "generated")
FIELDS = (
    "finding",
    "component",
    "map",
    "n",
    "relative",
    "rel_low",
    "rel_high",
    "difference",
    "diff_low",
    "diff_high",
)


def _params(side: str, strategy: str, n: int) -> Params:
    kw: dict[str, Any] = {"map": "rugged"} if side == "canonical" else {"map": "random"}
    if side == "generated":
        kw["size"] = (100, 100)
    return Params(strategy=strategy, robots=n, connection_time=400.0, **kw)


def measure(seeds: int) -> dict[tuple[str, str, int, int], dict[str, float]]:
    """(map side, strategy, robots, seed) -> the run's metrics."""
    out = {}
    for side in MAPS:
        for strategy in ("base", "rendezvous"):
            for n in ROBOTS:
                for seed in range(seeds):
                    rec = run(_params(side, strategy, n), seed)
                    assert rec["completed"], (side, strategy, n, seed)
                    out[(side, strategy, n, seed)] = {
                        "path_per_cell": rec["path_per_cell"],
                        "steps": float(rec["steps"]),
                        "mean_unique": float(np.mean(rec["mean_unique_data"])),
                    }
                print(side, strategy, n, file=sys.stderr)
    return out


def _welch(a: np.ndarray, b: np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    d = float(a.mean() - b.mean())
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    se = math.sqrt(va + vb)
    if se == 0:
        return d, d, d
    df = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    h = float(stats.t.ppf(0.5 + level / 2, df)) * se
    return d, d - h, d + h


def rows(runs: dict, seeds: int) -> list[dict[str, Any]]:
    """One row per finding component and map side (relative effects, the plan's signs)."""
    comps: list[tuple[str, str, str, tuple, tuple]] = []
    for n in ROBOTS:
        comps.append(("F1", f"robots={n}", "path_per_cell", ("base", n), ("rendezvous", n)))
        comps.append(("F3", f"robots={n}", "steps", ("base", n), ("rendezvous", n)))
        if n >= 2:
            comps.append(("F4", f"robots={n}", "mean_unique", ("base", n), ("rendezvous", n)))
    for s in ("base", "rendezvous"):
        comps.append(("F2", f"strategy={s}", "path_per_cell", (s, 1), (s, 5)))
    out = []
    order = {"F1": 0, "F2": 1, "F3": 2, "F4": 3}
    for finding, name, metric, first, second in sorted(comps, key=lambda c: (order[c[0]], c[1])):
        rel = {}
        for side in MAPS:
            b = np.array([runs[(side, *first, s)][metric] for s in range(seeds)])
            o = np.array([runs[(side, *second, s)][metric] for s in range(seeds)])
            rel[side] = (b - o) / b  # baseline: the first arm (base; fewest robots)
        d, dlo, dhi = _welch(rel["generated"], rel["canonical"])
        for side in MAPS:
            m, lo, hi = inference.t_interval(rel[side], 0.95)
            out.append(
                {
                    "finding": finding,
                    "component": name,
                    "map": side,
                    "n": seeds,
                    "relative": round(m, 4),
                    "rel_low": round(lo, 4),
                    "rel_high": round(hi, 4),
                    "difference": round(d, 4) if side == "generated" else "",
                    "diff_low": round(dlo, 4) if side == "generated" else "",
                    "diff_high": round(dhi, 4) if side == "generated" else "",
                }
            )
    return out


def read_rows(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def docs_table(table: list[dict[str, Any]]) -> str:
    """Per component: both maps' relative effects with intervals, the difference, and whether
    the two intervals of the effect each exclude 0 on the same side (the finding's direction
    settled on both)."""
    n = int(table[0]["n"])
    lines = [
        "| finding | component | canonical map, relative effect [95 % CI] "
        f"| {n} generated maps [95 % CI] | generated − canonical [95 % CI] | direction on both |",
        "|---|---|---|---|---|---|",
    ]
    by = {(r["finding"], r["component"], r["map"]): r for r in table}
    keys = list(dict.fromkeys((r["finding"], r["component"]) for r in table))

    def ci(r: dict, a: str, lo: str, hi: str) -> str:
        return f"{float(r[a]):+.3f} [{float(r[lo]):+.3f}, {float(r[hi]):+.3f}]"

    for f, c in keys:
        can, gen = by[(f, c, "canonical")], by[(f, c, "generated")]
        signs = []
        for r in (can, gen):
            lo, hi = float(r["rel_low"]), float(r["rel_high"])
            signs.append("+" if lo > 0 else "−" if hi < 0 else "0")
        both = {"++": "yes", "−−": "both reversed"}.get("".join(signs), "no")
        lines.append(
            f"| {f} | {c} | {ci(can, 'relative', 'rel_low', 'rel_high')} "
            f"| {ci(gen, 'relative', 'rel_low', 'rel_high')} "
            f"| {ci(gen, 'difference', 'diff_low', 'diff_high')} | {both} |"
        )
    lines.append("")
    lines.append(
        f"Grid body, connectionTime 400, seeds 0-{n - 1} on each side "
        "(`experiments/exploration/many_maps/many_maps.csv`); relative effects as the analysis "
        "plan's (> 0: the paper's direction); t intervals per side, Welch for the difference; "
        "no multiplicity correction (a check of the map's influence, not a verdict)."
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--docs", type=Path, default=None, help="page with the table's block")
    ap.add_argument("--docs-only", action="store_true", help="table from --out, no runs")
    args = ap.parse_args(argv)
    try:
        if args.seeds < 2:
            raise InputError("--seeds", "must be at least 2 (an interval needs two)")
        if args.docs is not None:
            read_page(args.docs, DOCS_WHO)  # fail before the runs
        if args.docs_only:
            if args.docs is None:
                raise InputError("--docs-only", "needs --docs PAGE")
            write_block(args.docs, DOCS_WHO, docs_table(read_rows(args.out / "many_maps.csv")))
            return 0
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    table = rows(measure(args.seeds), args.seeds)
    args.out.mkdir(parents=True, exist_ok=True)
    with (args.out / "many_maps.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows(table)
    text = docs_table(read_rows(args.out / "many_maps.csv"))
    if args.docs is not None:
        write_block(args.docs, DOCS_WHO, text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
