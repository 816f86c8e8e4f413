"""``marsbullet anomaly``: one dust-devil characterisation run (flags from ``Params``)."""

from __future__ import annotations

import argparse

from marsbullet.cli.runcommand import Alias, RunCLI


def _devil_at(values: list[str]) -> dict[str, float]:
    x, y = (float(v) for v in values)
    return {"x": x, "y": y}


CLI = RunCLI(
    "anomaly",
    help="locate a dust devil and estimate its strength (paper Section III-B)",
    description="Robots follow the field gradient and predict the devil's position and "
    "strength every step. Lengths in m, times in s, fields in V/m; see docs/anomaly.md.",
    aliases=(
        Alias(
            "--devil-at",
            "devil_list",
            help="place a devil at X Y metres (repeatable; short for --devil-list x=X,y=Y;...)",
            metavar=("X", "Y"),
            nargs=2,
            item=_devil_at,
        ),
    ),
)


def register(sub: argparse._SubParsersAction, full: bool = True) -> None:
    CLI.register(sub, full)
