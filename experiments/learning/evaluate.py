"""Evaluate the trained policy against the brain's base station and rendezvous, and against
the random policy, on both bodies, through the sweep runner.

    python experiments/learning/evaluate.py [--workers 2] [--runs TASK:BODY,...] [--arms ...]

Arms: the brain's base station and rendezvous, the policy of each training seed ("trained s1",
"trained s2", ...), the random policy.

Writes output/results.csv (one row per run: task, body, arm, seed, metrics; rows of other runs
from earlier calls are kept, so ``--runs 12x12:physics --arms random`` can run apart). Task
"20x20": the training map size on the grid, EVAL_SEEDS (maps the policy never trained on). Task
"12x12": smaller maps on both bodies with the same PAIRED_SEEDS, so every physics run has its
grid pair. Then report.py makes the table and the figure.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import settings

from marsbullet.runs import EXTRA_COMMANDS_ENV
from marsbullet.sweep import map_runs
from marsbullet.sweep.spec import RunSpec

# label -> (run command, extra params); one trained arm per CMA-ES seed ("trained s1", ...)
ARMS = {
    "base station": ("explore", {"strategy": "base"}),
    "rendezvous": ("explore", {"strategy": "rendezvous"}),
    **{
        f"trained s{n}": ("explore-policy", {"policy": str(settings.policy_file(n))})
        for n in settings.TRAINING_SEEDS
    },
    "random": ("explore-policy", {"policy": "random"}),
}
FIELDS = (
    "task",
    "body",
    "arm",
    "seed",
    "completed",
    "steps",
    "moves",
    "movement_per_cell",
    "data_at_risk",
    "exchanges",
)


# task -> (env settings, seeds, bodies): the training-size maps on the grid, and smaller maps
# run on both bodies with the same seeds (paired)
TASKS = {
    "20x20": (settings.ENV, settings.EVAL_SEEDS, ("grid",)),
    "12x12": (settings.PAIRED_ENV, settings.PAIRED_SEEDS, ("grid", "physics")),
}


def specs(task: str, body: str) -> list[tuple[str, RunSpec]]:
    env_settings, seeds, _ = TASKS[task]
    env = {k: list(v) if isinstance(v, tuple) else v for k, v in env_settings.items()}
    out = []
    for arm, (command, extra) in ARMS.items():
        for seed in seeds:
            params = {**env, **extra, "body": body}
            out.append((arm, RunSpec(command, params, seed)))
    return out


def row(task: str, body: str, arm: str, rec: dict) -> dict:
    return {
        "task": task,
        "body": body,
        "arm": arm,
        "seed": rec["seed"],
        "completed": rec["completed"],
        "steps": rec["steps"],
        "moves": rec["moves"],
        "movement_per_cell": round(rec["movement_per_cell"], 6),
        # the paper's risk figure: unique data (held by one robot only), time mean
        "data_at_risk": round(float(np.mean(rec["mean_unique_data"])), 6),
        "exchanges": rec["exchanges"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--runs", default="20x20:grid,12x12:grid,12x12:physics")
    parser.add_argument("--arms", default=",".join(ARMS), help="comma-separated labels")
    args = parser.parse_args()
    arms = args.arms.split(",")
    for arm in arms:
        if arm not in ARMS:
            raise SystemExit(f"--arms: unknown arm {arm!r} (known: {', '.join(ARMS)})")
        policy = ARMS[arm][1].get("policy", "random")
        if policy != "random" and not Path(policy).exists():
            raise SystemExit(f"{policy} is missing: run train.py --seed {arm[9:]} first")
    # the policy run command, for this process and the sweep's workers
    os.environ[EXTRA_COMMANDS_ENV] = "explore-policy=marsbullet.envs.policies"
    # rows of earlier calls (other bodies or arms) are kept: the physics arms can run apart
    results = settings.OUT / "results.csv"
    old = list(csv.DictReader(results.open())) if results.exists() else []
    runs = [tuple(item.split(":")) for item in args.runs.split(",")]
    rows = [
        r
        for r in old
        if r["arm"] in ARMS and not ((r["task"], r["body"]) in runs and r["arm"] in arms)
    ]  # a row of an arm no longer run (a renamed label) is dropped
    for task, body in runs:
        t0 = time.perf_counter()
        labelled = [(a, s) for a, s in specs(task, body) if a in arms]
        records = map_runs([s for _, s in labelled], workers=args.workers, desc=body)
        rows += [row(task, body, arm, rec) for (arm, _), rec in zip(labelled, records, strict=True)]
        took = time.perf_counter() - t0
        print(f"{task} {body}: {len(records)} runs in {took:.0f} s", file=sys.stderr)
    order = {a: i for i, a in enumerate(ARMS)}
    rows.sort(key=lambda r: (r["task"], r["body"], order[r["arm"]], int(r["seed"])))
    with open(results, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows(rows)


if __name__ == "__main__":
    main()
