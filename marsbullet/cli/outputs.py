"""Run-level outputs every run command offers: ``--trace`` and ``--video``.

They are not ``Params``: a trace or video never changes a run, and never appears in its record.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any


def add_video_arguments(parser: argparse.ArgumentParser) -> None:
    """``--trace`` / ``--video``: run-level outputs, not Params (never in the record)."""
    parser.add_argument("--trace", metavar="PATH", help="write the run's trace (.npz) here")
    parser.add_argument(
        "--video", metavar="FILE.mp4", help="render the run to an MP4 (see `marsbullet render`)"
    )
    parser.add_argument(
        "--video-view", default="top", choices=("top", "3d", "both"), help="view for --video"
    )


def check_outputs(args) -> None:
    """``--trace`` and ``--video`` can be written (InputError naming the flag), before the run."""
    from marsbullet.core.paths import writable_file

    trace_path, video = getattr(args, "trace", None), getattr(args, "video", None)
    if trace_path is not None:
        writable_file(trace_path, "--trace")
    if video is not None:
        writable_file(video, "--video")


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
