"""``marsbullet reproduce``: regenerate the paper's Table I and Figs 6-7 (the main job)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from marsbullet.core.errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        help="regenerate Table I and Figs 6-7 (exploration study) as PNG + CSV",
        description="Runs the paper's exploration study on the grid body (both maps x both "
        "strategies x 1-5 robots x min/max connectionTime x 20 seeds) over local worker "
        "processes and writes Table I (side by side with the paper) and Figs 6-7.",
    )
    p.add_argument("--out", type=Path, default=Path("results/exploration"))
    p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    p.add_argument("--seeds", type=int, default=20, help="runs per configuration (default 20)")
    p.add_argument("--quick", action="store_true", help="3 seeds per configuration")
    p.set_defaults(handler=handle)


def handle(args: argparse.Namespace) -> int:
    from marsbullet.report import exploration as report
    from marsbullet.studies.exploration import study_specs
    from marsbullet.sweep import map_runs

    seeds = 3 if args.quick else args.seeds
    if seeds < 1:
        raise InputError("--seeds", "must be at least 1")
    if args.workers < 1:
        raise InputError("--workers", "must be at least 1")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError("--out", f"cannot create {args.out}: {exc.strerror}") from None
    specs = study_specs(seeds=seeds)
    records = map_runs(specs, workers=args.workers, desc="exploration study")
    with (args.out / "runs.jsonl").open("w") as fh:
        for rec in records:
            fh.write(json.dumps(rec, sort_keys=True) + "\n")
    rows = report.summary_rows(records)
    report.write_csv(rows, args.out / "table_i.csv")
    table = report.table_i_markdown(rows)
    (args.out / "table_i.md").write_text(table)
    report.table_i_figure(rows, args.out / "table_i.png")
    report.unique_data_figure(records, "flat", args.out / "fig6_unique_data_flat.png")
    report.unique_data_figure(records, "rugged", args.out / "fig7_unique_data_rugged.png")
    sys.stdout.write(table)
    sys.stdout.write(
        f"\nwrote {args.out}/: table_i.{{md,csv,png}}, fig6/fig7 PNG + CSV, runs.jsonl\n"
    )
    return 0
