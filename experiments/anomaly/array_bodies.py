"""The array strategy on both bodies: one seed, a 5 m/s devil passing a parked 5-rover grid
formation (docs/anomaly.md, "The array on both bodies").

    python experiments/anomaly/array_bodies.py run      # both runs -> reference/array_bodies/
    python experiments/anomaly/array_bodies.py --docs   # the docs table from those records

The records kept are the run's scores of the devil (``pass_scores``), its simulated time and,
for the physics body, its cost account (``timing``: one run, on whatever load the machine had).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "experiments" / "anomaly" / "reference" / "array_bodies"
DOCS = ROOT / "docs" / "anomaly.md"
WHO = "python experiments/anomaly/array_bodies.py --docs"
PARAMS = {
    "strategy": "array",
    "estimator": "passes",
    "formation": "grid",
    "robots": 5,
    "field": "physical",
    "mill_sigma": 7.0,
    "mill_offset": 30.0,
    "map": "flat",
    "cell_size": 4.0,
    "start_radius": 0.05,
    "steps": 140,
    "devil_list": [{"x": 1.0, "y": 185.0, "vx": 5.0, "vy": 0.8, "t_start": 400.0}],
    "track_lifetimes": True,
}
KEEP = ("params", "seed", "sim_time", "pass_scores", "timing")


def run(seed: int = 0) -> None:
    import marsbullet.missions.anomaly as anomaly

    OUT.mkdir(parents=True, exist_ok=True)
    for body in ("grid", "physics"):
        record = anomaly.run(anomaly.Params(**PARAMS, body=body), seed)
        kept = {k: record[k] for k in KEEP if k in record}
        (OUT / f"{body}.json").write_text(json.dumps(kept, indent=1, sort_keys=True) + "\n")


def docs_table(folder: Path = OUT) -> str:
    rows = [
        "| body | simulated | track error at closest approach | speed error | heading error "
        "| charge error | false tracks | rover-periods frozen / kinematic / full physics |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for body in ("grid", "physics"):
        r = json.loads((folder / f"{body}.json").read_text())
        scores = r["pass_scores"]
        d = scores["devils"][0]
        states = ((r.get("timing") or {}).get("cost") or {}).get("rover_periods")
        if states:
            full = sum(n for k, n in states.items() if k.startswith("full:"))
            periods = f"{states['frozen']:,} / {states['kinematic']:,} / {full:,}"
        else:
            periods = "-"  # the grid body has no physics to account for
        rows.append(
            f"| {body} | {r['sim_time']:.0f} s | {d['track_error']:.2g} m "
            f"| {100 * d['speed_error']:.2g} % | {d['heading_error_deg']:.2g}° "
            f"| {100 * d['charge_error']:.2g} % | {len(scores['false_detections'])} "
            f"| {periods} |"
        )
    return "\n".join(rows) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", nargs="?", choices=["run"], help="run both bodies first")
    ap.add_argument("--docs", action="store_true", help=f"rewrite the block of {DOCS.name}")
    args = ap.parse_args(argv)
    if args.what == "run":
        run()
    if args.docs:
        from marsbullet.core.docblocks import write_block

        write_block(DOCS, WHO, docs_table())
    else:
        sys.stdout.write(docs_table())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
