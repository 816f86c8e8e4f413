"""``marsbullet calibrate``: re-measure the hazard levels and write the physics body's cost table.

Runs ``trials.hazard_trials`` for levels 1-5 on the current default physics (a progress line a
level on stderr), prints the table and writes the JSON the planner's costs are read from
(``marsbullet/bodies/physics/traversability.py``). The default output is
``results/calibrate/hazard_costs.json`` under the working folder: the packaged table is read-only
data, and no output may lie inside the installed package (refused before any trial). A table
that cannot price every level (a level never crossed) is printed but not written, exit status 3.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

#: Where the table goes without ``--out``: a user folder, never the installed package.
DEFAULT_OUT = Path("results") / "calibrate" / "hazard_costs.json"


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
        help=f"where to write the table (default: {DEFAULT_OUT}; never inside the installed "
        "package, whose table is read-only)",
    )  # fmt: skip
    p.add_argument(
        "--docs", default=None, metavar="FILE.md",
        help="also rewrite the generated hazard-level table in this file (docs/physics.md)",
    )  # fmt: skip
    p.set_defaults(handler=_handle)


def _handle(args: argparse.Namespace) -> int:
    from marsbullet.bodies.physics.traversability import (
        calibrate,
        check_docs,
        check_lanes,
        crossing_terms_of,
        format_table,
        write_docs,
        write_table,
    )
    from marsbullet.core.errors import EXIT_PARTIAL, InputError
    from marsbullet.core.paths import writable_file

    check_lanes(args.lanes)
    if args.docs is not None:
        check_docs(args.docs)
        writable_file(args.docs, "--docs", min_free=0)
    out = args.out if args.out is not None else DEFAULT_OUT
    writable_file(out, "--out", min_free=0)

    def progress(line: str) -> None:
        sys.stderr.write(line + "\n")
        sys.stderr.flush()

    table = calibrate(args.lanes, progress=progress)
    sys.stdout.write(format_table(table) + "\n")
    sys.stdout.flush()
    # The trials are done and printed: from here a failure is partial (3), never 2.
    try:
        crossing_terms_of(table)  # every level 1-4 priced, or the table is not written
    except InputError as exc:
        sys.stderr.write(
            f"marsbullet calibrate: --out: {out} not written: {exc.message}; "
            "re-measure with more --lanes\n"
        )
        return EXIT_PARTIAL
    failures = []
    try:
        write_table(table, out)
        sys.stderr.write(f"{out}: written\n")
    except OSError as exc:
        failures.append(f"--out: cannot write {out}: {exc.strerror or exc}")
    if args.docs is not None:
        try:
            write_docs(table, args.docs)
            sys.stderr.write(f"{args.docs}: table rewritten\n")
        except (OSError, InputError) as exc:
            failures.append(
                f"--docs: cannot rewrite {args.docs}: {getattr(exc, 'strerror', None) or exc}"
            )
    for line in failures:
        sys.stderr.write(f"marsbullet calibrate: {line}\n")
    return EXIT_PARTIAL if failures else 0
