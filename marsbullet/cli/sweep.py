"""``marsbullet sweep FILE --out DIR``: run (or resume) a sweep into a results store."""

from __future__ import annotations

import argparse
import sys

from marsbullet.core.errors import EXIT_PARTIAL


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "sweep",
        help="run a sweep file (parameters × seeds) into a resumable results store",
        description="Run every run of a sweep file that the store in --out does not hold yet. "
        "Finished runs are skipped, half-written or corrupt ones redone; failing and timed-out "
        "runs are recorded and the sweep goes on. See docs/sweeps.md.",
    )
    p.add_argument("file", help="sweep file (TOML), e.g. experiments/sweeps/smoke.toml")
    p.add_argument(
        "--out", required=True, metavar="DIR", help="results directory (created or resumed)"
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="worker processes (default: CPUs available; 0 = run in this process, local only)",
    )
    p.add_argument(
        "--backend",
        choices=("local", "dask"),
        default="local",
        help="local spawned processes (default) or a Dask cluster",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="Dask scheduler, e.g. tcp://10.0.0.5:8786 (default: a LocalCluster of --workers)",
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=None,
        metavar="S",
        help="seconds per run (default: the sweep file's)",
    )
    p.add_argument(
        "--retry-failed", action="store_true", help="re-run runs recorded as failed or timed out"
    )
    p.add_argument(
        "--max-tasks-per-child",
        type=int,
        default=100,
        metavar="K",
        help="recycle a local worker process after this many runs (default 100)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument(
        "--keep-traces",
        action="store_true",
        help="write each run's trace to DIR/traces/<key>.npz (videos in `report --html`)",
    )
    p.set_defaults(handler=_handle)


def _handle(args: argparse.Namespace) -> int:
    from marsbullet.sweep import load_sweep, run_sweep

    sweep = load_sweep(args.file)
    result = run_sweep(
        sweep,
        args.out,
        backend=args.backend,
        workers=args.workers,
        scheduler=args.scheduler,
        timeout=args.timeout,
        retry_failed=args.retry_failed,
        progress=not args.no_progress,
        max_tasks_per_child=args.max_tasks_per_child,
        keep_traces=args.keep_traces,
    )
    sys.stderr.write(result.line() + "\n")
    if result.partial:  # every run is committed; say once which output is missing
        first, n = result.output_errors[0], len(result.output_errors)
        more = f" (and {n - 1} more)" if n > 1 else ""
        sys.stderr.write(f"marsbullet sweep: error: --keep-traces: {first}{more}\n")
        return EXIT_PARTIAL
    return 0
