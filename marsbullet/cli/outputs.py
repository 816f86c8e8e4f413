"""Run-level outputs every run command offers: ``--trace`` and ``--video``.

They are not ``Params``: a trace or video never changes a run, and never appears in its record.

Nothing computed is lost to them: both are checked before the run (:func:`check_outputs`: the
folder, special files, free space, the video container from the name), and if one still fails
after the run (a disk that filled up, a folder made read-only meanwhile), the run's record is
kept and printed anyway; the failure is one line on stderr and the exit status is
:data:`~marsbullet.core.errors.EXIT_PARTIAL`.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass, field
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


def check_outputs(args, inputs: list[tuple[str, str | None]] = ()) -> None:  # type: ignore[assignment]
    """``--trace`` and ``--video`` can be written (InputError naming the flag), before the run,
    and neither names the other's file or one of the run's ``inputs`` (flag, path)."""
    from marsbullet.core.paths import distinct_files, writable_file

    trace_path, video = getattr(args, "trace", None), getattr(args, "video", None)
    distinct_files([("--trace", trace_path), ("--video", video)], list(inputs))
    if trace_path is not None:
        writable_file(trace_path, "--trace")
    if video is not None:
        from marsbullet.video.render import video_format

        video_format(video, "--video")
        writable_file(video, "--video")


@dataclass
class TracedRun:
    """A finished run's record, and the outputs that could not be written (one line each,
    naming the flag)."""

    record: dict[str, Any]
    failures: list[str] = field(default_factory=list)


def output_failure(flag: str, path: str, exc: BaseException) -> str:
    """One line saying why output ``path`` of ``flag`` was not written."""
    lines = [line.strip() for line in str(exc).splitlines()]
    if "FFMPEG STDERR OUTPUT:" in lines:  # imageio-ffmpeg: the encoder's own words, if any
        said = [x for x in lines[lines.index("FFMPEG STDERR OUTPUT:") + 1 :] if x]
        first = getattr(exc, "strerror", None) or lines[0]
        reason = f"ffmpeg: {said[-1]}" if said else f"ffmpeg stopped ({first})"
    else:
        reason = getattr(exc, "strerror", None) or next((x for x in lines if x), "")
    return f"{flag}: cannot write {path}: {reason or type(exc).__name__}"


def traced_run(run: Callable[..., dict[str, Any]], params: Any, seed: int, args) -> TracedRun:
    """``run(params, seed)``, with a trace hook when ``--trace`` or ``--video`` asks for one.

    The trace is saved and the video rendered only after the run has returned its record (the
    video straight from the trace in memory: no temporary trace file); a failure of either is
    reported in :attr:`TracedRun.failures`, never raised, so the record survives it.
    """
    trace_path, video = getattr(args, "trace", None), getattr(args, "video", None)
    if not trace_path and not video:
        return TracedRun(run(params, seed))
    from marsbullet.video.trace import Trace, TraceWriter

    writer = TraceWriter()
    result = TracedRun(run(params, seed, hooks=[writer]))
    if trace_path:
        try:
            writer.save(trace_path)
        except Exception as exc:  # the run is done: keep its record whatever the disk says
            result.failures.append(output_failure("--trace", trace_path, exc))
    if video:
        from marsbullet.cli.render import default_size, render_from_args

        view = args.video_view
        opts = argparse.Namespace(
            view=view, video_size=default_size(view), fps=30.0, speed=None, camera="chase"
        )
        try:
            render_from_args(Trace(writer.header, writer.arrays()), video, opts)
        except Exception as exc:
            result.failures.append(output_failure("--video", video, exc))
    return result
