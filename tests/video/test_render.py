"""Rendered MP4s: H.264/yuv420p, the expected frames, and content where the trace says."""

from __future__ import annotations

import numpy as np
import pytest

from marsbullet.video.render import frame_times, render_trace
from marsbullet.video.top import TopView, robot_rgb
from tests.video.conftest import decode


def _check_mp4(path, n_frames: int, size: tuple[int, int]) -> list[np.ndarray]:
    meta, frames = decode(path)
    assert meta["codec"].startswith("h264")
    assert meta["pix_fmt"].startswith("yuv420p")
    assert tuple(meta["size"]) == size
    assert len(frames) == n_frames
    return frames


def _marker_colour(frame: np.ndarray, uv) -> np.ndarray:
    u, v = int(uv[0]), int(uv[1])
    return frame[v - 1 : v + 2, u - 1 : u + 2].reshape(-1, 3).mean(axis=0)


def test_top_view_markers_where_the_trace_says(grid_trace, tmp_path):
    _, tr = grid_trace
    out = tmp_path / "top.mp4"
    n = render_trace(tr, out, "top", (320, 240), fps=10, speed=None, progress=False)
    assert n == frame_times(tr, 10).size
    frames = _check_mp4(out, n, (320, 240))
    view = TopView(tr, (320, 240))
    for frame, i in ((frames[0], 0), (frames[-1], -1)):
        k = tr.n_robots - 1  # drawn last: on top where robots share a cell
        uv = view.px(tr["pos"][i, k, :2].astype(float))
        colour = _marker_colour(frame, uv)
        assert np.abs(colour - robot_rgb(k)).max() < 40, (i, colour)


def test_speed_sets_frame_count(grid_trace, tmp_path):
    _, tr = grid_trace
    span = float(tr["time"][-1] - tr["time"][0])
    n = render_trace(
        tr, tmp_path / "s.mp4", "top", (160, 120), fps=5, speed=span / 2, progress=False
    )
    assert n == 11  # 2 s of video at 5 fps, plus the last frame
    _check_mp4(tmp_path / "s.mp4", 11, (160, 120))


def test_odd_size_rounded_to_even(grid_trace, tmp_path):
    _, tr = grid_trace
    n = render_trace(tr, tmp_path / "o.mp4", "top", (161, 121), fps=4, progress=False, max_frames=3)
    _check_mp4(tmp_path / "o.mp4", n, (160, 120))


def test_3d_frames_change_as_the_rover_drives(drive_trace, tmp_path):
    _, tr = drive_trace
    out = tmp_path / "3d.mp4"
    n = render_trace(tr, out, "3d", (160, 120), fps=4, speed=5.0, progress=False)
    frames = _check_mp4(out, n, (160, 120))
    first, last = frames[0].astype(int), frames[-1].astype(int)
    assert np.abs(first - last).mean() > 2.0
    # the rover (robot 0's colour) is in view in the chase camera
    diff = np.abs(first - np.array(robot_rgb(0))).sum(axis=-1)
    assert (diff < 90).sum() > 10


def test_both_views_side_by_side(drive_trace, tmp_path):
    _, tr = drive_trace
    n = render_trace(tr, tmp_path / "b.mp4", "both", (320, 120), fps=2, progress=False)
    _check_mp4(tmp_path / "b.mp4", n, (320, 120))


def test_anomaly_top_and_3d(tmp_path):
    from marsbullet.missions import anomaly
    from tests.video.conftest import run_traced

    _, tr = run_traced(anomaly, {"width": 24, "height": 24, "steps": 8}, tmp_path / "a.npz")
    n = render_trace(tr, tmp_path / "a.mp4", "both", (320, 120), fps=2, progress=False)
    _check_mp4(tmp_path / "a.mp4", n, (320, 120))


def test_cli_render_and_video_shortcut(tmp_path, capsys):
    from marsbullet.cli.main import main

    trace = tmp_path / "cli.npz"
    out = tmp_path / "cli.mp4"
    args = ["explore", "--map", "random", "--size", "10x10", "--robots", "2", "--json"]
    assert main([*args, "--trace", str(trace), "--video", str(out)]) == 0
    import json

    record = json.loads(capsys.readouterr().out)
    assert "trace" not in json.dumps(record["params"]) and "video" not in json.dumps(record)
    meta, frames = decode(out)
    assert meta["codec"].startswith("h264") and frames
    assert main(["render", str(trace), "--out", str(tmp_path / "r.mp4"), "--size", "160x120"]) == 0
    assert main(["render", str(tmp_path / "missing.npz"), "--out", str(out)]) == 2


@pytest.mark.parametrize("bad", [["--fps", "0"], ["--speed", "-1"], ["--size", "8x8"]])
def test_cli_render_bad_input(grid_trace, tmp_path, bad):
    from marsbullet.cli.main import main

    path = tmp_path / "g.npz"
    _save(grid_trace[1], path)
    assert main(["render", str(path), "--out", str(tmp_path / "x.mp4"), *bad]) == 2


def _save(tr, path):
    from marsbullet.video.trace import save_trace

    save_trace(path, tr.header, tr.arrays)
    return path


def _chase(tr):
    from marsbullet.video.scene3d import ReplayScene

    return ReplayScene(tr, (64, 48), camera="chase")


def test_chase_camera_leaves_a_lost_rover(tmp_path):
    """Robot 0 is lost (a fault) early: from then on the camera is behind a rover still in the
    mission, looking at where that rover is."""
    from marsbullet.missions import exploration
    from tests.video.conftest import run_traced

    params = {"map": "random", "size": (12, 12), "robots": 3, "connection_time": 40}
    record, tr = run_traced(exploration, {**params, "faults": ["lose:0@6"]}, tmp_path / "l.npz")
    assert record["lost_robots"] == [0]
    lost_tick = min(e.tick for e in tr.events() if e.kind.value == "lost")
    scene = _chase(tr)
    after = 0
    for i in range(tr["tick"].size):
        scene.frame(float(tr["time"][i]))
        if tr["tick"][i] < lost_tick:
            assert scene.followed == 0
            continue
        after += 1
        k = scene.followed
        assert k in (1, 2), (i, k)
        assert np.allclose(scene.target[:2], tr["pos"][i, k, :2]), i  # grid: 1 m per cell
    assert after > 3
    scene.close()


def test_chase_camera_switches_in_order_then_holds_when_all_are_lost(grid_trace):
    """Robot 0 lost at sample 3, robot 1 at sample 6 (of a 2-robot trace): the camera follows
    0, then 1, then keeps its last view once no rover is left."""
    from marsbullet.video.trace import MODES, Trace

    _, tr = grid_trace
    mode = tr["mode"].copy()
    lost = MODES.index("lost")
    mode[3:, 0] = lost
    mode[6:, 1] = lost
    scene = _chase(Trace(tr.header, {**tr.arrays, "mode": mode}))
    followed, views = [], []
    for i in range(10):
        scene.frame(float(tr["time"][i]))
        followed.append(scene.followed)
        views.append(scene._view_matrix)
    assert followed == [0, 0, 0, 1, 1, 1, None, None, None, None]
    assert np.allclose(scene.target[:2], tr["pos"][5, 1, :2])  # the last rover's last place
    assert all(v == views[5] for v in views[6:])  # held, not chasing a lost rover
    scene.close()
