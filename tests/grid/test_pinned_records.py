"""Whole grid runs pinned to their committed records: the grid body reproduces the paper, so a
change to any of its records must be deliberate.

Each case is a small run of one protocol path (each strategy, both frontier policies and
re-plan rules, timed exchanges over a radio, link meetings, a robot lost); its whole record is
compared with ``pinned_records.json``. A change that is meant re-pins them with
``python tests/grid/test_pinned_records.py --write`` (and says why in its commit).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from marsbullet.missions.exploration import Params, run

PINNED = Path(__file__).with_name("pinned_records.json")
SMALL = {"map": "random", "size": (16, 16), "robots": 3, "connection_time": 40}
CASES = {
    "base": {"strategy": "base"},
    "rendezvous": {"strategy": "rendezvous"},
    "rendezvous-uniform-trip": {"strategy": "rendezvous", "frontier": "uniform", "replan": "trip"},
    "relay": {"strategy": "relay"},
    "none": {"strategy": "none", "robots": 2},
    "timed-uhf": {"strategy": "rendezvous", "radio": "uhf", "exchange": "timed"},
    "link-meetings": {"strategy": "rendezvous", "radio": "uhf", "meeting": "link"},
    "robot-lost": {"strategy": "rendezvous", "faults": ["lose:1@20"]},
}
SEED = 2


def record(case: str) -> dict:
    rec = run(Params(**{**SMALL, **CASES[case]}), SEED)
    return json.loads(json.dumps(rec))  # as stored: tuples as lists, keys as strings


@pytest.mark.parametrize("case", CASES)
def test_a_grid_run_gives_its_pinned_record(case):
    pinned = json.loads(PINNED.read_text(encoding="utf-8"))[case]
    got = record(case)
    changed = sorted(k for k in pinned.keys() | got.keys() if pinned.get(k) != got.get(k))
    assert not changed, f"{case}: the record changed in {changed}"


if __name__ == "__main__" and sys.argv[1:] == ["--write"]:
    PINNED.write_text(json.dumps({c: record(c) for c in CASES}, indent=1, sort_keys=True) + "\n")
    print(f"wrote {PINNED}")
