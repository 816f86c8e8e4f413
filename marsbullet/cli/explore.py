"""``marsbullet explore``: one communication-constrained exploration run (flags from ``Params``)."""

from __future__ import annotations

import argparse

from marsbullet.cli.runcommand import RunCLI

CLI = RunCLI(
    "explore",
    help="one exploration run (base station or pairwise rendezvous) on the grid or physics body",
    description="Greedy frontier exploration with a fixed base station or pairwise intermittent "
    "rendezvous (paper Section III-A). Cells and ticks; --body physics runs the same brain on "
    "PyBullet rovers. Headless; --json for one JSON object. See docs/exploration.md.",
    internal={"vertex_spacing": "cell_size"},
)


def register(sub: argparse._SubParsersAction, full: bool = True) -> None:
    CLI.register(sub, full)
