"""``marsbullet explore``: one communication-constrained exploration run (flags from ``Params``)."""

from __future__ import annotations

import argparse

from marsbullet.cli.runcommand import Alias, RunCLI

CLI = RunCLI(
    "explore",
    help="one exploration run (base station or pairwise rendezvous) on the grid or physics body",
    description="Greedy frontier exploration with a fixed base station or pairwise intermittent "
    "rendezvous (paper Section III-A). Cells and ticks; --body physics runs the same brain on "
    "PyBullet rovers. Headless; --json for one JSON object. See docs/exploration.md.",
    aliases=(
        Alias(
            "--fault",
            "faults",
            help="one fault to inject (repeatable): lose:ROBOT@TICK, dropout:P, "
            "burst:P_BAD,P_GOOD, base-down:T0-T1, stall:ROBOT@TICK+TICKS (physics); "
            "docs/faults.md",
            metavar="SPEC",
        ),
    ),
    internal={"vertex_spacing": "cell_size"},
)


def register(sub: argparse._SubParsersAction, full: bool = True) -> None:
    CLI.register(sub, full)
