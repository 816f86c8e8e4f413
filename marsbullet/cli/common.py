"""Helpers shared by run subcommands: JSON output and argument types."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from typing import Any

from marsbullet.core.config import validate
from marsbullet.core.errors import InputError


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags every run command takes (DESIGN.md: --seed and --json everywhere)."""
    parser.add_argument("--seed", type=int, default=0, help="run seed (default 0)")
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    add_video_arguments(parser)


def add_video_arguments(parser: argparse.ArgumentParser) -> None:
    """``--trace`` / ``--video``: run-level outputs, not Params (never in the record)."""
    parser.add_argument("--trace", metavar="PATH", help="write the run's trace (.npz) here")
    parser.add_argument(
        "--video", metavar="FILE.mp4", help="render the run to an MP4 (see `marsbullet render`)"
    )
    parser.add_argument(
        "--video-view", default="top", choices=("top", "3d", "both"), help="view for --video"
    )


def traced_run(run: Callable[..., dict[str, Any]], params: Any, seed: int, args) -> dict[str, Any]:
    """``run(params, seed)``, with a trace hook when ``--trace`` or ``--video`` asks for one;
    the video is rendered from the trace after the run (a temporary file without --trace)."""
    trace_path, video = getattr(args, "trace", None), getattr(args, "video", None)
    if not trace_path and not video:
        return run(params, seed)
    import tempfile
    from pathlib import Path

    from marsbullet.video.trace import TraceWriter

    with tempfile.TemporaryDirectory(prefix="marsbullet-trace-") as tmp:
        path = Path(trace_path) if trace_path else Path(tmp) / "trace.npz"
        writer = TraceWriter(path)
        record = run(params, seed, hooks=[writer])
        if video:
            from marsbullet.cli.render import default_size, render_from_args

            view = args.video_view
            opts = argparse.Namespace(
                view=view, video_size=default_size(view), fps=30.0, speed=None, camera="chase"
            )
            render_from_args(path, video, opts)
    return record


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
