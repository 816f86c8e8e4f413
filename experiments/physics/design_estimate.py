"""How long the full validation design takes on the physics body, from one seed of every
distinct physics configuration run through the sweep runner.

    python experiments/physics/design_estimate.py STORE [STORE ...] --csv FILE
    python experiments/physics/design_estimate.py FILE.csv        # the estimate again

The one-seed sweeps are the design's own sweep files (``reproduce validation``'s exploration,
terrain and anomaly parts) with ``seeds = 1`` and the physics body only; the terrain part shares
the exploration part's store, so its line-of-sight runs (the exploration runs' very run keys)
run once. Estimate: the design's seeds x the summed CPU of the one-seed runs, spread over the
workers (2), assuming the seeds cost what seed 0 cost.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from marsbullet.sweep.store import ResultStore

COLUMNS = (
    "command",
    "config",
    "seed",
    "status",
    "cpu_s",
    "sim_time_s",
    "peak_rss_mb",
    "peak_rss_of",
)
SEEDS, WORKERS = 20, 2


def config_name(params: dict) -> str:
    if params.get("steps") is not None and "share" in params:  # an anomaly run
        share = "shared" if params["share"] else "not shared"
        return f"anomaly {params.get('map')} {params['robots']} rovers {share}"
    los = params.get("radio_line_of_sight")
    return f"explore {params['strategy']} {params['robots']} rovers, radio sight {los}"


def store_rows(store: Path) -> list[dict]:
    rows = []
    for c in ResultStore(store).commits():
        p, r = c["params"], c.get("record") or {}
        if p.get("body") != "physics":
            continue
        rows.append(
            {
                "command": c["command"],
                "config": config_name(p),
                "seed": c["seed"],
                "status": c["status"],
                "cpu_s": round(float(c.get("cpu_s") or 0.0), 1),
                "sim_time_s": r.get("sim_time"),
                "peak_rss_mb": (r.get("timing") or {}).get("peak_rss_mb"),
                # records before the per-run window hold the worker process's peak so far
                "peak_rss_of": (r.get("timing") or {}).get("peak_rss_of", "process"),
            }
        )
    return sorted(rows, key=lambda x: (x["command"], x["config"]))


def estimate(rows: list[dict]) -> str:
    cpu = sum(float(r["cpu_s"]) for r in rows)
    rss = [float(r["peak_rss_mb"]) for r in rows if r["peak_rss_mb"] not in ("", None)]
    hours = SEEDS * cpu / WORKERS / 3600
    own = all(r.get("peak_rss_of") == "run" for r in rows if r["peak_rss_mb"] not in ("", None))
    peak = f"{max(rss) if rss else float('nan'):.0f} MB"
    return (
        f"{len(rows)} distinct physics configurations, one seed each: {cpu:.0f} s of CPU "
        f"({sum(r['status'] == 'ok' for r in rows)} ok); the design's {SEEDS} seeds on "
        f"{WORKERS} workers: {hours:.2f} h of wall; "
        + (
            f"peak RSS of a run {peak}"
            if own
            else f"peak RSS {peak} (a sweep worker's over the runs it made, not one run's own)"
        )
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sources", nargs="+", type=Path, help="sweep stores, or the CSV")
    ap.add_argument("--csv", type=Path)
    args = ap.parse_args(argv)
    if len(args.sources) == 1 and args.sources[0].suffix == ".csv":
        with args.sources[0].open(newline="") as fh:
            rows = list(csv.DictReader(fh))
    else:
        rows = [r for s in args.sources for r in store_rows(s)]
    if args.csv:
        with args.csv.open("w", newline="") as fh:
            w = csv.DictWriter(fh, COLUMNS)
            w.writeheader()
            w.writerows(rows)
    print(estimate(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
