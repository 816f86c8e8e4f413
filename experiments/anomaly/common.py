"""Shared pieces of the anomaly experiments: run a grid of configurations through map_runs."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from marsbullet.runs import get_command
from marsbullet.sweep import RunSpec, map_runs


def run_groups(
    configs: Mapping[Any, Mapping[str, Any]],
    seeds: Sequence[int],
    workers: int = 2,
    desc: str = "anomaly",
) -> dict[Any, list[dict[str, Any]]]:
    """Run every config (key -> params) for every seed; returns key -> records (seed order).

    The devil stream depends only on the seed, so seed k places the same devil(s) in every
    configuration: comparisons between configurations are paired.
    """
    command = get_command("anomaly")
    for params in configs.values():
        command.params(dict(params))  # fail fast on a bad configuration, before any run
    keys = list(configs)
    specs = [RunSpec("anomaly", dict(configs[k]), s) for k in keys for s in seeds]
    records = map_runs(specs, workers=workers, desc=desc)
    out: dict[Any, list[dict[str, Any]]] = {k: [] for k in keys}
    for spec_index, record in enumerate(records):
        out[keys[spec_index // len(seeds)]].append(record)
    return out


def base_parser(description: str, default_out: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--out", type=Path, default=Path(default_out), help="output folder")
    p.add_argument("--runs", type=int, default=20, help="runs (seeds) per configuration")
    p.add_argument("--first-seed", type=int, default=0, help="seeds are first..first+runs-1")
    p.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=JSON",
        help="override a run parameter for every run, e.g. --set strength=25 (JSON value)",
    )
    return p


def overrides(pairs: Sequence[str]) -> dict[str, Any]:
    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep:
            raise SystemExit(f"--set expects KEY=JSON, got {pair!r}")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value  # a bare string such as --set field=physical
    return out


def write_json(obj: Any, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj, indent=1, sort_keys=True) + "\n")


def log(msg: str) -> None:
    sys.stderr.write(msg.rstrip() + "\n")
