"""Small traces shared by the video tests (module-scoped: each run once)."""

from __future__ import annotations

import imageio_ffmpeg
import numpy as np
import pytest

from marsbullet.core.config import validate
from marsbullet.video.trace import TraceWriter, load_trace


def run_traced(module, params: dict, path, seed: int = 3):
    p = validate(module.Params, params)
    writer = TraceWriter(path)
    record = module.run(p, seed, hooks=[writer])
    return record, load_trace(path)


@pytest.fixture(scope="session")
def grid_trace(tmp_path_factory):
    from marsbullet.missions import exploration

    path = tmp_path_factory.mktemp("tr") / "grid.npz"
    params = {"map": "random", "size": (12, 12), "robots": 2, "connection_time": 40}
    return run_traced(exploration, params, path)


@pytest.fixture(scope="session")
def drive_trace(tmp_path_factory):
    from marsbullet.missions import drive

    folder = tmp_path_factory.mktemp("tr")
    # a small striped map: the chase camera sees the ground change as the rover drives
    hazard = np.ones((12, 12), np.int64)
    hazard[:, ::2] = 2
    hazard[:, 9:] = 4
    np.save(folder / "stripes.npy", hazard)
    path = folder / "drive.npz"
    params = {
        "map": str(folder / "stripes.npy"),
        "starts": [(3, 6)],
        "waypoints": [(8, 6)],
        "timeout": 30,
    }
    return run_traced(drive, params, path)


def decode(path) -> tuple[dict, list[np.ndarray]]:
    """(ffmpeg's metadata, RGB frames) of an MP4."""
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    frames = [np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in gen]
    return meta, frames
