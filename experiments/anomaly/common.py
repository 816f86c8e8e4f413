"""Shared pieces of the anomaly experiments: run a grid of configurations through map_runs."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from marsbullet.studies.anomaly import run_groups, write_json

__all__ = ["base_parser", "log", "overrides", "run_groups", "write_json"]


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


def log(msg: str) -> None:
    sys.stderr.write(msg.rstrip() + "\n")
