"""The outcome guard of the physics levers: the default physics against fidelity full on whole
runs, from a store of ``experiments/physics/outcome_guard.toml``.

    python experiments/physics/outcome_guard.py STORE --csv FILE     # one row per run
    python experiments/physics/outcome_guard.py FILE.csv --docs docs/physics.md

Per strategy, for each outcome - completed, rovers lost, moves per cell seen, time to finish
(brain ticks) - the mean over the default's seeds must lie inside the 95 % t-interval of the
fidelity-full runs' mean (completed and lost: equal counts also pass when the full runs do not
vary). Writes one row per run (``--csv``) and the verdict table into the page's generated block
(``--docs``); exits 1 if a row fails.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from marsbullet.core.docblocks import write_block
from marsbullet.report.inference import t_interval
from marsbullet.sweep.store import ResultStore

WHO = "python experiments/physics/outcome_guard.py --docs"
OUTCOMES = ("completed", "lost", "moves_per_cell", "steps")
COLUMNS = ("strategy", "fidelity", "seed", "status", *OUTCOMES, "sim_time_s", "cpu_s")


def run_rows(store: Path) -> list[dict]:
    rows = []
    for c in ResultStore(store).commits():
        p, r = c["params"], c.get("record") or {}
        rows.append(
            {
                "strategy": p["strategy"],
                "fidelity": p["fidelity"],
                "seed": c["seed"],
                "status": c["status"],
                "completed": int(bool(r.get("completed"))),
                "lost": len(r.get("lost_rovers", [])),
                "moves_per_cell": r.get("movement_per_cell"),
                "steps": r.get("steps"),
                "sim_time_s": r.get("sim_time"),
                "cpu_s": round(float(c.get("cpu_s") or 0.0), 1),
            }
        )
    return sorted(rows, key=lambda x: (x["strategy"], x["fidelity"], x["seed"]))


def csv_rows(path: Path) -> list[dict]:
    """The rows :func:`run_rows` wrote, read back (the committed output the docs come from)."""
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        r["seed"] = int(r["seed"])
        for k in (*OUTCOMES, "sim_time_s", "cpu_s"):
            r[k] = float(r[k]) if r[k] not in ("", "None") else float("nan")
    return rows


def verdicts(rows: list[dict]) -> list[dict]:
    groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for r in rows:
        if r["status"] == "ok":
            groups[(r["strategy"], r["fidelity"])].append(r)
    out = []
    for strategy in sorted({s for s, _ in groups}):
        full, default = groups.get((strategy, "full"), []), groups.get((strategy, "adaptive"), [])
        for name in OUTCOMES:
            f = np.array([r[name] for r in full], dtype=float)
            d = np.array([r[name] for r in default], dtype=float)
            if len(f) < 2 or len(d) == 0:
                out.append({"strategy": strategy, "outcome": name, "passes": False,
                            "why": "too few runs"})  # fmt: skip
                continue
            mean, lo, hi = t_interval(f, 0.95)
            dm = float(d.mean())
            ok = lo - 1e-9 <= dm <= hi + 1e-9 or (np.ptp(f) == 0 and dm == mean)
            out.append(
                {
                    "strategy": strategy,
                    "outcome": name,
                    "full_mean": round(float(mean), 4),
                    "full_lo": round(float(lo), 4),
                    "full_hi": round(float(hi), 4),
                    "default_mean": round(dm, 4),
                    "n_full": len(f),
                    "n_default": len(d),
                    "passes": bool(ok),
                }
            )
    return out


def markdown(rows: list[dict], table: list[dict]) -> str:
    cpu = defaultdict(float)
    for r in rows:
        cpu[r["fidelity"]] += r["cpu_s"]
    head = (
        "| strategy | outcome | fidelity full: mean [95 % interval] | default: mean | runs "
        "(full / default) | guard |\n|---|---|---|---|---|---|\n"
    )
    lines = []
    for v in table:
        if "full_mean" not in v:
            lines.append(f"| {v['strategy']} | {v['outcome']} | - | - | - | fail: {v['why']} |")
            continue
        lines.append(
            f"| {v['strategy']} | {v['outcome']} | {v['full_mean']:g} "
            f"[{v['full_lo']:g}, {v['full_hi']:g}] | {v['default_mean']:g} "
            f"| {v['n_full']} / {v['n_default']} | {'pass' if v['passes'] else 'FAIL'} |"
        )
    ratio = cpu["full"] / cpu["adaptive"] if cpu["adaptive"] else float("nan")
    tail = (
        f"\nCPU of the runs (the sweep store's per-run figures): fidelity full "
        f"{cpu['full']:.0f} s, default {cpu['adaptive']:.0f} s ({ratio:.1f}x less).\n"
    )
    return head + "\n".join(lines) + "\n" + tail


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("source", type=Path, help="a sweep store, or the CSV written from one")
    ap.add_argument("--csv", type=Path, help="one row per run")
    ap.add_argument("--docs", type=Path, help="write the verdict table into this page's block")
    args = ap.parse_args(argv)
    src = args.source
    rows = csv_rows(src) if src.suffix == ".csv" else run_rows(src)
    table = verdicts(rows)
    if args.csv:
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        with args.csv.open("w", newline="") as fh:
            w = csv.DictWriter(fh, COLUMNS)
            w.writeheader()
            w.writerows(rows)
    text = markdown(rows, table)
    if args.docs:
        write_block(args.docs, WHO, text)
    sys.stdout.write(text)
    return 0 if all(v["passes"] for v in table) else 1


if __name__ == "__main__":
    sys.exit(main())
