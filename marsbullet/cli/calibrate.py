"""``marsbullet calibrate``: re-measure the hazard levels and write the physics body's cost table.

Runs ``trials.hazard_trials`` for levels 1-5 on the current default physics (a progress line a
level on stderr), prints the table and writes the JSON the planner's costs are read from
(``marsbullet/bodies/physics/traversability.py``; default: the packaged table).
"""

from __future__ import annotations

import argparse
import sys


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "calibrate",
        help="re-run the hazard-level trials and write the physics body's cost table",
        description="Cross a 12 m band of each hazard level 1-5 in LANES lanes (worlds of 8 "
        "lanes, seeds 0, 1, ...) on the default physics, print success, speed and cost per "
        "level, and write the JSON cost table. See docs/physics.md.",
    )
    p.add_argument(
        "--lanes", type=int, default=16, help="lanes (rovers) per level (default 16: 2 x 8)"
    )
    p.add_argument(
        "--out", default=None, metavar="FILE.json",
        help="where to write the table (default: the packaged assets/terrain/hazard_costs.json)",
    )  # fmt: skip
    p.add_argument(
        "--docs", default=None, metavar="FILE.md",
        help="also rewrite the generated hazard-level table in this file (docs/physics.md)",
    )  # fmt: skip
    p.set_defaults(handler=_handle)


def _handle(args: argparse.Namespace) -> int:
    from marsbullet.bodies.physics.traversability import (
        TABLE,
        calibrate,
        check_docs,
        check_lanes,
        format_table,
        write_docs,
        write_table,
    )
    from marsbullet.core.assets import assets_root
    from marsbullet.core.paths import writable_file

    check_lanes(args.lanes)
    if args.docs is not None:
        check_docs(args.docs)
    out = args.out if args.out is not None else assets_root() / "terrain" / TABLE
    writable_file(out, "--out", min_free=0)

    def progress(line: str) -> None:
        sys.stderr.write(line + "\n")
        sys.stderr.flush()

    table = calibrate(args.lanes, progress=progress)
    sys.stdout.write(format_table(table) + "\n")
    write_table(table, out)
    sys.stderr.write(f"{out}: written\n")
    if args.docs is not None:
        write_docs(table, args.docs)
        sys.stderr.write(f"{args.docs}: table rewritten\n")
    return 0
