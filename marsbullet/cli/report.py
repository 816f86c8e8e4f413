"""``marsbullet report DIR``: tables (CSV, Markdown) and figures (PNG) of any sweep's results."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "report",
        help="aggregate a sweep's results store into tables and figures",
        description="Mean/std/median per parameter combination of every scalar metric "
        "(CSV and Markdown), metric-vs-parameter figures and time-series medians with IQR "
        "bands (PNG). See docs/sweeps.md.",
    )
    p.add_argument("dir", help="results directory written by `marsbullet sweep`")
    p.add_argument(
        "--out", default=None, metavar="DIR", help="where to write the report (default DIR/report)"
    )
    p.add_argument(
        "--x", default=None, metavar="PARAM", help="swept parameter on the x axis of metric figures"
    )
    p.add_argument(
        "--hue", default=None, metavar="PARAM", help="swept parameter drawn as separate lines"
    )
    p.add_argument(
        "--pad",
        choices=("last", "nan"),
        default="last",
        help="series of runs that ended early: hold the last value (default) or leave gaps",
    )
    p.add_argument("--no-figures", action="store_true", help="tables only")
    p.add_argument(
        "--html",
        action="store_true",
        help="also write index.html: the study's figures first, what never changed as one "
        "table, the other tables, videos of kept traces",
    )
    p.set_defaults(handler=_handle)


def _check_traces(root: Path) -> None:
    """Before any work: every kept trace a run's ``--html`` would show is readable (InputError
    naming it); traces of no run of the store are said once each and left out."""
    from marsbullet.report.html import _run_params, run_traces
    from marsbullet.video.trace import load_trace

    params = _run_params(root)
    shown, orphans = run_traces(root, set(params) if params else None)
    for trace in orphans:
        sys.stderr.write(f"marsbullet report: {trace}: no run of the store has this key; "
                         "not shown\n")  # fmt: skip
    for trace in shown:
        load_trace(trace)  # bounded and validated; the page would fail on it after the report


def _handle(args: argparse.Namespace) -> int:
    from marsbullet.core.errors import EXIT_PARTIAL, InputError
    from marsbullet.report.sweep import build_report

    if args.html:
        _check_traces(Path(args.dir))
    report = build_report(
        args.dir, args.out, x=args.x, hue=args.hue, pad=args.pad, figures=not args.no_figures
    )
    sys.stderr.write(
        f"{report.out}: {report.runs} runs of {', '.join(report.commands)}; "
        f"{len(report.files)} files (index.md)\n"
    )
    if args.html:
        from marsbullet.report.html import build_html

        try:
            page = build_html(args.dir, report=report)
        except (OSError, InputError) as exc:  # the Markdown report is written: partial
            reason = getattr(exc, "strerror", None) or exc
            sys.stderr.write(f"marsbullet report: error: --html: {reason} (the tables and "
                             "figures are written)\n")  # fmt: skip
            return EXIT_PARTIAL
        sys.stderr.write(f"{page}\n")
    return 0
