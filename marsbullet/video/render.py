"""Render a trace to a browser-playable MP4 (H.264, yuv420p) through imageio-ffmpeg.

Video time maps to trace time linearly: frame ``i`` shows trace time
``t0 + i * speed / fps`` (clamped to the end, so the last frame is the run's end);
``speed`` is trace time units (ticks on the grid exploration body, seconds otherwise) per
second of video. By default the whole run lasts ``DEFAULT_DURATION`` seconds of video.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Literal

import numpy as np

from marsbullet.core.errors import InputError
from marsbullet.video.trace import Trace, load_trace

View = Literal["top", "3d", "both"]
VIEWS = ("top", "3d", "both")
DEFAULT_DURATION = 20.0  # [s] of video for a whole run when no speed is given
# x264 "superfast": ~2x the encoding speed of "veryfast" at ~2x the (small) size;
# faststart: the browser can start playing before the whole file has loaded.
X264_PARAMS = ["-preset", "superfast", "-crf", "23", "-movflags", "+faststart"]


#: Bounds that keep a video's memory and time in reason: frame side [px], frames per second, frames.
MAX_SIDE = 4096
MAX_FPS = 240.0
MAX_FRAMES = 200_000


def check_options(size: tuple[int, int] | None, fps: float, speed: float | None) -> None:
    """The video options alone (before a trace is read); InputError naming the flag."""
    if size is not None:
        even_size(size)
    if not (math.isfinite(fps) and 0 < fps <= MAX_FPS):
        raise InputError("--fps", f"must be a number in (0, {MAX_FPS:g}], got {fps}")
    if speed is not None and not (math.isfinite(speed) and speed > 0):
        raise InputError("--speed", f"must be a positive number, got {speed}")


def frame_times(trace: Trace, fps: float, speed: float | None = None) -> np.ndarray:
    """Trace times of every frame (the last one is the trace's last sample)."""
    t = trace["time"].astype(np.float64)
    t0, t1 = float(t[0]), float(t[-1])
    span = t1 - t0
    if speed is None:
        speed = span / DEFAULT_DURATION if span > 0 else 1.0
    if not (speed > 0 and math.isfinite(speed)):
        raise InputError("--speed", f"must be a positive number, got {speed}")
    frames = span * fps / speed
    if not frames < MAX_FRAMES:  # also inf from a tiny speed
        raise InputError(
            "--speed",
            f"{speed:g} per second of video makes {frames:.3g} frames (at most {MAX_FRAMES})",
        )
    n = math.ceil(frames - 1e-9) + 1
    return np.minimum(t0 + np.arange(n) * speed / fps, t1)


def even_size(size: tuple[int, int]) -> tuple[int, int]:
    """H.264 in yuv420p needs even dimensions: round each down to even (at least 16)."""
    w, h = size
    if w < 16 or h < 16:
        raise InputError("--size", f"must be at least 16x16, got {w}x{h}")
    if w > MAX_SIDE or h > MAX_SIDE:
        raise InputError("--size", f"must be at most {MAX_SIDE}x{MAX_SIDE}, got {w}x{h}")
    return (w - w % 2, h - h % 2)


def make_renderer(trace: Trace, view: View, size: tuple[int, int], **kw) -> Callable:
    """A function trace time -> RGB frame (H, W, 3) for ``view``."""
    w, h = size
    if view == "top":
        from marsbullet.video.top import TopView

        top = TopView(trace, size)
        top._ticks_per_frame = kw.get("ticks_per_frame", 1.0)
        return top.frame
    if view == "3d":
        from marsbullet.video.scene3d import ReplayScene

        scene = ReplayScene(trace, size, camera=kw.get("camera", "chase"))
        return scene.frame
    if view == "both":
        left = (w // 2) - (w // 2) % 2
        f_top = make_renderer(trace, "top", (left, h), **kw)
        f_3d = make_renderer(trace, "3d", (w - left, h), **kw)

        def both(t: float) -> np.ndarray:
            return np.concatenate([f_top(t), f_3d(t)], axis=1)

        return both
    raise InputError("--view", f"must be one of {', '.join(VIEWS)}, got {view!r}")


#: Containers that hold H.264 video, by file extension, as ffmpeg names them (``-f``): the format
#: is resolved from the name before any run, and given to ffmpeg explicitly, so the temporary
#: name the video is written under cannot change it.
CONTAINERS = {".mp4": "mp4", ".m4v": "mp4", ".mov": "mov", ".mkv": "matroska"}


def video_format(path: str | Path, flag: str = "--out") -> str:
    """The ffmpeg container for video file ``path`` (InputError naming ``flag`` if the name
    gives none ffmpeg can write H.264 to)."""
    suffix = Path(path).suffix.lower()
    if suffix not in CONTAINERS:
        known = ", ".join(CONTAINERS)
        raise InputError(flag, f"cannot tell a video format from {str(path)!r}: end it in {known}")
    return CONTAINERS[suffix]


def write_mp4(path: str | Path, frames: Iterator[np.ndarray], size: tuple[int, int], fps: float):
    """Encode RGB frames of ``size`` (W, H, both even) to H.264/yuv420p at ``path`` (its
    container from the extension, :func:`video_format`).

    The video is written under a temporary name and renamed only when ffmpeg has finished it: a
    run that fails or is interrupted leaves no truncated file under the final name.
    """
    import imageio_ffmpeg

    from marsbullet.core.paths import atomic_output

    path = Path(path)
    container = video_format(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(path) as tmp:
        # "file:" + an absolute path: ffmpeg never reads a name as a protocol or an option
        writer = imageio_ffmpeg.write_frames(
            "file:" + str(tmp.resolve()),
            size,
            fps=fps,
            codec="libx264",
            pix_fmt_in="rgb24",
            pix_fmt_out="yuv420p",
            macro_block_size=1,
            ffmpeg_log_level="error",
            output_params=[*X264_PARAMS, "-f", container],
        )
        writer.send(None)  # start ffmpeg
        n = 0
        try:
            for frame in frames:
                writer.send(np.ascontiguousarray(frame))
                n += 1
        finally:
            writer.close()
        check_complete(tmp, container, path)  # ffmpeg may stop early and still exit 0
    return n


def _mp4_boxes(path: Path) -> list[bytes]:
    """Top-level box types of an MP4/MOV file; ValueError if the sizes do not add up to the
    file (a file cut short by a full disk)."""
    size = path.stat().st_size
    types, offset = [], 0
    with open(path, "rb") as fh:
        while offset < size:
            fh.seek(offset)
            head = fh.read(16)
            if len(head) < 8:
                raise ValueError("a box header is cut short")
            box, kind = int.from_bytes(head[:4], "big"), head[4:8]
            if box == 1 and len(head) == 16:
                box = int.from_bytes(head[8:16], "big")
            elif box == 0:
                box = size - offset
            if box < 8 or offset + box > size:
                raise ValueError(f"box {kind!r} runs past the end of the file")
            types.append(kind)
            offset += box
    return types


def check_complete(tmp: Path, container: str, path: Path) -> None:
    """OSError unless ``tmp`` is a whole video: for MP4/MOV every top-level box is complete and
    both the media data and its index (``moov``) are there; other containers must decode."""
    if not tmp.is_file() or tmp.stat().st_size == 0:
        raise OSError(f"ffmpeg wrote nothing to {path}")
    if container in ("mp4", "mov"):
        try:
            boxes = _mp4_boxes(tmp)
        except ValueError as exc:
            raise OSError(f"ffmpeg left {path} incomplete ({exc})") from None
        if b"moov" not in boxes or b"mdat" not in boxes:
            raise OSError(
                f"ffmpeg left {path} incomplete (no {'moov' if b'moov' not in boxes else 'mdat'})"
            )
        return
    import imageio_ffmpeg

    try:
        frames, _ = imageio_ffmpeg.count_frames_and_secs(str(tmp))
    except (RuntimeError, OSError) as exc:
        raise OSError(f"ffmpeg left {path} unreadable ({exc})") from None
    if frames < 1:
        raise OSError(f"ffmpeg left {path} without frames")


def render_trace(
    trace: Trace | str | Path,
    out: str | Path,
    view: View = "top",
    size: tuple[int, int] = (640, 480),
    fps: float = 30.0,
    speed: float | None = None,
    camera: str = "chase",
    progress: bool = True,
    max_frames: int | None = None,
) -> int:
    """Render ``trace`` to ``out`` (MP4); returns the number of frames written."""
    from tqdm import tqdm

    if not isinstance(trace, Trace):
        trace = load_trace(trace)
    check_options(size, fps, speed)
    if view not in VIEWS:
        raise InputError("--view", f"must be one of {', '.join(VIEWS)}, got {view!r}")
    if view != "top" and trace.header["mission"] == "anomaly" and camera == "chase":
        camera = "overview"  # anomaly robots move one cell per step: the arena tells more
    size = even_size(size)
    times = frame_times(trace, fps, speed)
    if max_frames is not None:
        times = times[:max_frames]
    ticks = trace["tick"].astype(np.float64)
    tt = trace["time"].astype(np.float64)
    span_t = max(tt[-1] - tt[0], 1e-9)
    per_frame = (ticks[-1] - ticks[0]) / span_t * (times[1] - times[0] if times.size > 1 else 1)
    render = make_renderer(trace, view, size, ticks_per_frame=per_frame, camera=camera)
    bar = tqdm(times, desc=f"render {view}", unit="frame", file=sys.stderr, disable=not progress)
    return write_mp4(out, (render(float(t)) for t in bar), size, fps)
