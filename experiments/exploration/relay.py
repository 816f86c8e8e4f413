"""The relay strategy beside the paper's two, through the paper's exploration sweep (grid body).

    python experiments/exploration/relay.py [--seeds 20] [--workers 2] [--out DIR]
                                            [--docs docs/strategies.md] [--docs-only]

Both maps x base / rendezvous / relay (one relay, its default options) x 2-5 robots x
connectionTime 100 and 400 x seeds 0..N-1, the paper's settings otherwise (the base and
rendezvous runs are the reproduction's own). Writes into ``--out``: ``relay.csv`` (one row per
map, connectionTime, robots, strategy: Table I's moves per cell seen, steps to completion and
the time-mean unique data at risk per robot, each a mean with its 95 % interval over seeds;
and the paired per-seed difference relay - base and relay - rendezvous, with its 95 %
interval), ``relay_unique_data_{flat,rugged}.png`` (Figs 6-7 style: mean unique data per robot
over time, one column per strategy). ``--docs`` writes the Table I style table into the page's
generated block; ``--docs-only`` from the committed CSV without running (a test checks the
committed block against the committed CSV).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from marsbullet.core.docblocks import read_page, write_block
from marsbullet.core.errors import InputError
from marsbullet.report.exploration import write_csv

OUT = Path(__file__).parent / "relay"
DOCS_WHO = "python experiments/exploration/relay.py --docs"
MAPS = ("flat", "rugged")
STRATEGIES = ("base", "rendezvous", "relay")
ROBOTS = (2, 3, 4, 5)
CONNECTION = {100.0: "min", 400.0: "max"}
METRICS = ("movement_per_cell", "steps", "unique_time_mean")


def specs(seeds: int) -> list[Any]:
    from marsbullet.sweep import RunSpec

    out = []
    for m, s, n, t in itertools.product(MAPS, STRATEGIES, ROBOTS, CONNECTION):
        params = {"map": m, "strategy": s, "robots": n, "connection_time": t}
        out.extend(RunSpec("explore", params, seed) for seed in range(seeds))
    return out


def _t95(n: int) -> float:
    from scipy.stats import t

    return float(t.ppf(0.975, n - 1)) if n > 1 else math.nan


def interval(values: list[float]) -> tuple[float, float]:
    """(mean, half width of its 95 % t interval)."""
    a = np.asarray(values, dtype=float)
    if a.size < 2:
        return float(a.mean()), math.nan
    return float(a.mean()), _t95(a.size) * float(a.std(ddof=1)) / math.sqrt(a.size)


def metrics(rec: dict[str, Any]) -> dict[str, float]:
    return {
        "movement_per_cell": float(rec["movement_per_cell"]),
        "steps": float(rec["steps"]),
        "unique_time_mean": float(np.mean(rec["mean_unique_data"])),
    }


def rows_of(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    by: dict[tuple, dict[int, dict[str, float]]] = {}
    done: dict[tuple, int] = {}
    for rec in records:
        p = rec["params"]
        key = (p["map"], CONNECTION[p["connection_time"]], p["robots"], p["strategy"])
        by.setdefault(key, {})[rec["seed"]] = metrics(rec)
        done[key] = done.get(key, 0) + int(rec["completed"])
    rows = []
    for (m, c, n, s), runs in sorted(by.items()):
        row: dict[str, Any] = {"map": m, "connection_time": c, "robots": n, "strategy": s}
        row["runs"], row["completed"] = len(runs), done[(m, c, n, s)]
        for k in METRICS:
            mean, half = interval([v[k] for v in runs.values()])
            row[f"{k}_mean"], row[f"{k}_ci95"] = round(mean, 4), round(half, 4)
        for other in ("base", "rendezvous"):
            ref = by.get((m, c, n, other), {})
            seeds = sorted(set(runs) & set(ref))
            for k in METRICS:
                diff = [runs[x][k] - ref[x][k] for x in seeds] if s == "relay" else []
                mean, half = interval(diff) if diff else (math.nan, math.nan)
                row[f"{k}_minus_{other}"] = "" if not diff else round(mean, 4)
                row[f"{k}_minus_{other}_ci95"] = "" if not diff else round(half, 4)
        rows.append(row)
    return rows


def read_rows(path: Path) -> list[dict[str, Any]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def _cell(mean: Any, half: Any, digits: int) -> str:
    return f"{float(mean):.{digits}f} ± {float(half):.{digits}f}"


def _verdict(mean: Any, half: Any) -> str:
    """Lower is better for every metric here: relay wins when the interval is below 0."""
    m, h = float(mean), float(half)
    if m + h < 0:
        return "wins"
    if m - h > 0:
        return "loses"
    return "tie"


def docs_table(rows: list[dict[str, Any]]) -> str:
    """Table I style (moves per cell seen, mean ± 95 % interval over seeds) and the paired
    relay differences, per map and connectionTime."""
    out = [
        "Moves per cell seen (Table I's metric, per robot; relays' moves count), mean ± 95 % "
        "interval over seeds; relay - base and relay - rendezvous: the paired per-seed "
        "difference with its 95 % interval (negative: relay lower), for moves per cell, steps "
        "to completion and the time-mean unique data at risk per robot (Figs 6-7); wins / "
        "loses: the interval excludes 0 (lower is better for all three; not adjusted for "
        "the 16 settings compared).",
        "",
        "| map | connectionTime | robots | base | rendezvous | relay | relay - base "
        "| relay - rendezvous | steps: relay - base | steps: relay - rendezvous "
        "| unique at risk: relay - base | unique at risk: relay - rendezvous |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    index = {(r["map"], r["connection_time"], int(r["robots"]), r["strategy"]): r for r in rows}
    for m, c, n in itertools.product(MAPS, ("max", "min"), ROBOTS):
        got = [index.get((m, c, n, s)) for s in STRATEGIES]
        if any(g is None for g in got):
            continue
        cells = [_cell(g["movement_per_cell_mean"], g["movement_per_cell_ci95"], 3) for g in got]
        relay = got[2]
        diffs = []
        for k, digits in (("movement_per_cell", 3), ("steps", 0), ("unique_time_mean", 1)):
            for other in ("base", "rendezvous"):
                mean, half = relay[f"{k}_minus_{other}"], relay[f"{k}_minus_{other}_ci95"]
                diffs.append(f"{float(mean):+.{digits}f} ± {float(half):.{digits}f} "
                             f"({_verdict(mean, half)})")  # fmt: skip
        out.append(f"| {m} | {c} | {n} | " + " | ".join(cells + diffs) + " |")
    runs = sum(int(r["runs"]) for r in rows)
    out.append("")
    out.append(f"{runs} grid runs (`experiments/exploration/relay/relay.csv`).")
    return "\n".join(out) + "\n"


def figure(records: list[dict[str, Any]], map_name: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(15, 7), sharex=True, sharey="row", squeeze=False)
    for i, c in enumerate((100.0, 400.0)):
        for j, s in enumerate(STRATEGIES):
            ax = axes[i][j]
            for n in ROBOTS:
                recs = [
                    r
                    for r in records
                    if r["params"]["map"] == map_name
                    and r["params"]["strategy"] == s
                    and r["params"]["robots"] == n
                    and r["params"]["connection_time"] == c
                ]
                if not recs:
                    continue
                series = [r["mean_unique_data"] for r in recs]
                length = max(len(x) for x in series)
                arr = np.array([x + [x[-1]] * (length - len(x)) for x in series], dtype=float)
                mean = arr.mean(axis=0)
                every = recs[0]["record_every"]
                win = max(1, min(mean.size, 200 // every))
                smooth = np.convolve(mean, np.ones(win) / win, mode="same")
                ax.plot(np.arange(mean.size) * every, smooth, label=f"{n} robots")
            ax.set_title(f"{s}, connectionTime {CONNECTION[c]}")
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_ylabel("mean unique data per robot")
            if i == 1:
                ax.set_xlabel("step")
            ax.legend(fontsize=8)
    fig.suptitle(f"Average unique data over time, base / rendezvous / relay - {map_name} map")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument("--docs", type=Path, default=None)
    parser.add_argument("--docs-only", action="store_true")
    args = parser.parse_args(argv)
    try:
        if args.docs is not None:
            read_page(args.docs, DOCS_WHO)
        if args.docs_only:
            if args.docs is None:
                raise InputError("--docs-only", "needs --docs PAGE")
            write_block(args.docs, DOCS_WHO, docs_table(read_rows(args.out / "relay.csv")))
            return 0
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    from marsbullet.sweep import map_runs

    records = map_runs(specs(args.seeds), workers=args.workers, desc="relay study")
    args.out.mkdir(parents=True, exist_ok=True)
    rows = rows_of(records)
    write_csv(rows, args.out / "relay.csv")
    for m in MAPS:
        figure(records, m, args.out / f"relay_unique_data_{m}.png")
    table = docs_table(rows)
    print(table)
    if args.docs is not None:
        write_block(args.docs, DOCS_WHO, table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
