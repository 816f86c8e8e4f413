"""The runs of the validation design that stranded a rover before the make-room rule, re-run.

    python experiments/validation/make_room/rerun.py run DIR     # ~10 min on 2 cores
    python experiments/validation/make_room/rerun.py table DIR [--csv CSV]

Before the supervisor's make-room rule (docs/physics.md, "Stuck with a rover right behind: it
makes room"), the first three seeds of the validation design (126 runs) stranded 8 rovers, all
in rendezvous runs on the rugged map at connectionTime 400, each a rover stopped in a pocket of
a level-4 cell with another rover queued behind it. ``STRANDED_BEFORE`` lists those runs (robots,
seed, radio line of sight) and the rover each lost (from that stage's ``lost_rovers.csv``, in
the repository's history). ``run`` makes each one with the current code, exactly as
``marsbullet explore ... --json`` (one JSON record per run in DIR, kept if there); ``table``
writes what each run lost now. The committed table: ``rerun.csv`` beside this file.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

# (robots, seed, radio_line_of_sight, the rover stranded before, its cell)
STRANDED_BEFORE = [
    (2, 2, "true", 1, "40,32"),
    (4, 1, "true", 2, "92,12"),
    (5, 0, "true", 4, "92,12"),
    (5, 1, "true", 3, "92,12"),
    (5, 0, "false", 3, "92,12"),
    (5, 2, "false", 2, "40,32"),
    (5, 0, "data", 3, "92,12"),
    (5, 2, "data", 2, "40,32"),
]
RADIOS = {"true": "line of sight", "false": "range only", "data": "line of sight, data link only"}
FIELDS = [
    "robots", "seed", "radios", "stranded_before", "cell_before", "completed", "steps",
    "lost_now", "causes_now",
]  # fmt: skip


def _name(robots: int, seed: int, sight: str) -> str:
    return f"r{robots}_s{seed}_{sight}.json"


def _argv(robots: int, seed: int, sight: str) -> list[str]:
    return [
        "marsbullet", "explore", "--body", "physics", "--map", "rugged",
        "--robots", str(robots), "--strategy", "rendezvous", "--connection-time", "400",
        "--radio-line-of-sight", sight, "--seed", str(seed), "--json",
    ]  # fmt: skip


def run(out: Path, workers: int = 2) -> None:
    out.mkdir(parents=True, exist_ok=True)

    def one(cfg: tuple) -> None:
        robots, seed, sight = cfg[:3]
        path = out / _name(robots, seed, sight)
        if path.is_file() and path.stat().st_size:
            return
        done = subprocess.run(_argv(robots, seed, sight), capture_output=True, text=True)
        if done.returncode != 0:
            sys.exit(f"{' '.join(_argv(robots, seed, sight))} failed: {done.stderr[-500:]}")
        tmp = path.with_suffix(".part")
        tmp.write_text(done.stdout)
        tmp.replace(path)

    with ThreadPoolExecutor(workers) as pool:
        list(pool.map(one, STRANDED_BEFORE))


def table(out: Path) -> list[dict]:
    rows = []
    for robots, seed, sight, rover, cell in STRANDED_BEFORE:
        path = out / _name(robots, seed, sight)
        if not path.is_file():
            sys.exit(f"{path}: not run yet (python {Path(__file__).name} run {out})")
        rec = json.loads(path.read_text())
        losses = rec["lost_rovers"]  # the record's every lost rover, with its cause
        rows.append(
            {
                "robots": robots,
                "seed": seed,
                "radios": RADIOS[sight],
                "stranded_before": rover,
                "cell_before": cell,
                "completed": rec["completed"],
                "steps": rec["steps"],
                "lost_now": len(losses),
                "causes_now": ";".join(
                    f"{x['robot']}:{x['cause']}@{x['cell'][0]},{x['cell'][1]}({x['manoeuvre']})"
                    for x in losses
                ),
            }
        )
    return rows


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("run", "table"))
    ap.add_argument("dir", type=Path)
    ap.add_argument("--csv", type=Path, help="write the table here (table)")
    args = ap.parse_args(argv)
    if args.what == "run":
        run(args.dir)
        return
    rows = table(args.dir)
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            writer = csv.DictWriter(fh, FIELDS)
            writer.writeheader()
            writer.writerows(rows)
    for r in rows:
        print(", ".join(f"{k}={r[k]}" for k in FIELDS))


if __name__ == "__main__":
    main()
