"""``marsbullet render TRACE --out FILE.mp4``: off-screen video of a run from its trace."""

from __future__ import annotations

import argparse
import sys


def size_arg(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH, e.g. 640x480, got {text!r}") from None
    return (w, h)


def add_render_arguments(p: argparse.ArgumentParser) -> None:
    """Video options shared by ``render`` and the run commands' ``--video``."""
    p.add_argument("--view", default="top", choices=("top", "3d", "both"), help="default top")
    p.add_argument(
        "--size", dest="video_size", type=size_arg, default=None, metavar="WxH",
        help="frame size in pixels, rounded down to even (default 640x480; 3d 320x240)",
    )  # fmt: skip
    p.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    p.add_argument(
        "--speed", type=float, default=None, metavar="X",
        help="trace time (ticks on the grid exploration body, else seconds) per second of "
        "video (default: the whole run in 20 s)",
    )  # fmt: skip
    p.add_argument(
        "--camera", default="chase", choices=("chase", "overview"),
        help="3d view: behind robot 0 (default) or the whole map",
    )  # fmt: skip


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "render",
        help="render a run's trace to an H.264 MP4 (top map view, 3-D replay, or both)",
        description="Headless video of a run recorded with --trace (or --video) on explore, "
        "anomaly or drive. See docs/video.md.",
    )
    p.add_argument("trace", help="trace file (.npz) written by --trace")
    p.add_argument("--out", required=True, metavar="FILE.mp4", help="output video")
    add_render_arguments(p)
    p.set_defaults(handler=handle)


def default_size(view: str) -> tuple[int, int]:
    return {"top": (640, 480), "3d": (320, 240), "both": (960, 360)}[view]


def render_from_args(trace, out: str, args: argparse.Namespace) -> int:
    from marsbullet.video.render import render_trace

    n = render_trace(
        trace,
        out,
        view=args.view,
        size=args.video_size or default_size(args.view),
        fps=args.fps,
        speed=args.speed,
        camera=args.camera,
    )
    sys.stderr.write(f"{out}: {n} frames ({args.view})\n")
    return n


def check_args(out: str, args: argparse.Namespace, flag: str = "--out") -> None:
    """Every option of a render, and that ``out`` can be written, before any work."""
    from marsbullet.core.paths import writable_file
    from marsbullet.video.render import check_options, video_format

    check_options(args.video_size, args.fps, args.speed)
    video_format(out, flag)  # the container ffmpeg will write, from the name
    writable_file(out, flag)


def handle(args: argparse.Namespace) -> int:
    from marsbullet.core.errors import InputError
    from marsbullet.core.paths import distinct_files
    from marsbullet.video.trace import load_trace

    distinct_files([("--out", args.out)], [("trace", args.trace)])  # never over its own input
    check_args(args.out, args)
    trace = load_trace(args.trace)  # bounded and validated against the trace schema
    try:
        render_from_args(trace, args.out, args)
    except (KeyError, IndexError, TypeError) as exc:
        # what the schema does not pin down (a header value of the wrong kind): still the
        # file's fault, said in one line
        raise InputError("trace", f"{args.trace} cannot be rendered: {exc!r}") from None
    return 0
