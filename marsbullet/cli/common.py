"""Helpers shared by run subcommands: JSON output and argument types."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags every run command takes (DESIGN.md: --seed and --json everywhere)."""
    parser.add_argument("--seed", type=int, default=0, help="run seed (default 0)")
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def emit(record: dict[str, Any], as_json: bool, summary: str) -> None:
    """Print the run record as one JSON line (``--json``) or a human summary."""
    if as_json:
        sys.stdout.write(json.dumps(record, sort_keys=True, separators=(",", ":")) + "\n")
    else:
        sys.stdout.write(summary.rstrip() + "\n")
