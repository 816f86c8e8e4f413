"""``marsbullet drive``: rovers on a heightfield driving waypoints (flags from ``Params``)."""

from __future__ import annotations

import argparse
from typing import Any

from marsbullet.cli.runcommand import Alias, RunCLI, parse_value


def _start(text: Any) -> Any:
    return parse_value(tuple[int, int], text)


CLI = RunCLI(
    "drive",
    help="drive rover(s) along waypoints on a PyBullet heightfield (physics body)",
    description="Spawn rovers on a map's heightfield (Mars gravity, DIRECT mode), drive them "
    "through waypoints given in cells, and report final pose, arrived/stuck/tipped, time and "
    "distance. Headless unless --gui; --json for one JSON object. See docs/physics.md.",
    aliases=(
        Alias(
            "--start",
            "starts",
            help="start cell of one rover (repeatable; short for --starts X,Y;X,Y)",
            metavar="X,Y",
            item=_start,
        ),
    ),
    internal={"vertex_spacing": "cell_size"},
)


def register(sub: argparse._SubParsersAction, full: bool = True) -> None:
    CLI.register(sub, full)
