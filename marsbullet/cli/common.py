"""Helpers shared by run subcommands: JSON output and argument types."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from marsbullet.core.config import validate
from marsbullet.core.errors import InputError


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


def as_flag(exc: InputError, flags: dict[str, str] | None = None) -> InputError:
    """The same error, naming the command-line flag (``--connection-time``) instead of the field."""
    root = exc.field.split(".")[0]
    if root.startswith("-"):
        return exc
    return InputError((flags or {}).get(root, "--" + root.replace("_", "-")), exc.message)


def params_from_args(model, values: dict[str, Any], flags: dict[str, str] | None = None):
    """Validate CLI values (None = use the default) into ``model``; errors name the flag."""
    try:
        return validate(model, {k: v for k, v in values.items() if v is not None})
    except InputError as exc:
        raise as_flag(exc, flags) from None
