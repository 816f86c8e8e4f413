"""Records of a fixed set of exploration runs, for checking a change to the brain's
communication strategies leaves every record (and run key) byte for byte as it was.

    python benchmarks/strategy_records.py dump OUT.json [--set grid|radio|physics|all]
    python benchmarks/strategy_records.py compare BEFORE.json AFTER.json

Sets: ``grid`` - Table I style runs (both maps, base / rendezvous / none, 1-5 robots, both
connection times, seeds 0-1) and runs through the protocol's other paths (faults, a finite
long range, timed exchanges); ``radio`` - the radio study's grid runs (paper, ray and uhf radios,
paper and link meetings) on the rugged map; ``physics`` - short physics runs on a generated
16 x 16 map (2-3 rovers, both strategies). Wall-clock figures (``timing``) are left out.
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import sys
import time
from typing import Any

from marsbullet.missions.exploration import Params, run
from marsbullet.sweep.spec import canonical_json, run_key


def grid_cases() -> list[tuple[dict[str, Any], int]]:
    cases = []
    for map_name, strategy, n, t, seed in itertools.product(
        ("flat", "rugged"), ("base", "rendezvous", "none"), range(1, 6), (100.0, 400.0), (0, 1)
    ):
        params = {"map": map_name, "strategy": strategy, "robots": n, "connection_time": t}
        cases.append((params, seed))
    # the protocol's other paths: lost robots, dropped links, a base outage, requests that do
    # not always arrive, timed exchanges cut short, a uniform frontier, per-trip planning
    extra = [
        {"faults": ["lose:1@300"]},
        {"faults": ["dropout:0.3"]},
        {"faults": ["burst:0.05,0.2"]},
        {"faults": ["base-down:100-900"]},
        {"long_range": 12.0},
        {"frontier": "uniform", "replan": "trip"},
    ]
    for more, strategy, seed in itertools.product(extra, ("base", "rendezvous"), (0, 3)):
        params = {"map": "rugged", "strategy": strategy, "robots": 4, "connection_time": 100.0}
        cases.append(({**params, **more}, seed))
    # timed exchanges (cut short when the link drops) on a small generated map: quick
    timed = [{"radio": "uhf", "exchange": "timed"}, {"radio": "wifi", "exchange": "timed"}]
    timed.append({"radio": "wifi", "exchange": "timed", "data_unit": 3e6})
    timed.append({"radio": "wifi", "exchange": "timed", "data_unit": 3e6, "faults": ["lose:1@60"]})
    # (rendezvous only: before the transfer ledger, two timed exchanges with the base at once
    # could hang the brain, so base runs have no record to compare with)
    for more, seed in itertools.product(timed, (0, 3)):
        params = {"map": "random", "size": (32, 32), "strategy": "rendezvous", "robots": 3}
        cases.append(({**params, "connection_time": 40.0, **more}, seed))
    return cases


def radio_cases() -> list[tuple[dict[str, Any], int]]:
    radios = [{"radio": "paper", "radio_line_of_sight": False}, {"radio": "ray"}, {"radio": "uhf"}]
    arms = [{"strategy": "base"}, {"strategy": "rendezvous"}]
    arms.append({"strategy": "rendezvous", "meeting": "link"})
    cases = []
    for radio, arm, n, seed in itertools.product(radios, arms, (2, 4), (0, 1)):
        cases.append(({"map": "rugged", "robots": n, **radio, **arm}, seed))
    return cases


def physics_cases() -> list[tuple[dict[str, Any], int]]:
    base = {"body": "physics", "map": "random", "size": (16, 16), "connection_time": 40.0}
    cases = []
    for strategy, n in itertools.product(("base", "rendezvous"), (2, 3)):
        cases.append(({**base, "strategy": strategy, "robots": n}, 1))
    cases.append(({**base, "strategy": "rendezvous", "robots": 3, "meeting": "link"}, 2))
    return cases


SETS = {"grid": grid_cases, "radio": radio_cases, "physics": physics_cases}


def dump(which: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name in which:
        for params, seed in SETS[name]():
            model = Params(**params)
            dumped = model.model_dump(mode="json")
            key = run_key("explore", dumped, seed)
            t0 = time.perf_counter()
            record = run(model, seed)
            record.pop("timing", None)  # wall clock: never the same twice
            text = canonical_json(record)
            label = f"{name}:{canonical_json(params)}:seed={seed}"
            out[label] = {
                "key": key,
                "sha256": hashlib.sha256(text.encode()).hexdigest(),
                "record": record,
            }
            print(f"{time.perf_counter() - t0:7.2f} s  {label}", file=sys.stderr, flush=True)
    return out


def compare(before: dict[str, Any], after: dict[str, Any]) -> int:
    bad = 0
    for label in sorted(set(before) | set(after)):
        a, b = before.get(label), after.get(label)
        if a is None or b is None:
            print(f"only in one file: {label}")
            bad += 1
            continue
        if a["key"] != b["key"]:
            print(f"key differs: {label}")
            bad += 1
        if a["sha256"] != b["sha256"]:
            keys = sorted(
                k
                for k in set(a["record"]) | set(b["record"])
                if a["record"].get(k) != b["record"].get(k)
            )
            print(f"record differs: {label}: {keys[:8]}")
            bad += 1
    print(f"{len(before)} runs before, {len(after)} after, {bad} differences")
    return 1 if bad else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("dump")
    d.add_argument("out")
    d.add_argument("--set", choices=[*SETS, "all"], default="all")
    c = sub.add_parser("compare")
    c.add_argument("before")
    c.add_argument("after")
    args = parser.parse_args()
    if args.cmd == "compare":
        with open(args.before) as fa, open(args.after) as fb:
            return compare(json.load(fa), json.load(fb))
    which = list(SETS) if args.set == "all" else [args.set]
    with open(args.out, "w") as f:
        json.dump(dump(which), f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
