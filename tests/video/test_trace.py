"""Traces: they do not change the run, and they hold what the renderer needs."""

from __future__ import annotations

import numpy as np
import pytest

from marsbullet.core.config import validate
from marsbullet.video.trace import TraceWriter, load_trace


def _same_record(module, params: dict, tmp_path, seed: int = 5) -> dict:
    p = validate(module.Params, params)
    plain = module.run(p, seed)
    traced = module.run(p, seed, hooks=[TraceWriter(tmp_path / "t.npz")])
    plain.pop("timing", None)
    traced.pop("timing", None)
    assert traced == plain
    return traced


def test_grid_exploration_record_unchanged(tmp_path):
    from marsbullet.missions import exploration

    params = {"map": "random", "size": (16, 16), "robots": 3, "strategy": "base"}
    record = _same_record(exploration, params, tmp_path)
    tr = load_trace(tmp_path / "t.npz")
    assert tr["tick"][-1] == record["steps"]
    assert "trace" not in str(record["params"])


def test_anomaly_record_unchanged(tmp_path):
    from marsbullet.missions import anomaly

    _same_record(anomaly, {"width": 30, "height": 30, "steps": 15, "moving": 0.5}, tmp_path)
    tr = load_trace(tmp_path / "t.npz")
    assert tr["devil_pos"].shape == (16, 1, 2)
    assert tr["pred"].shape == (16, 2, 3)
    assert tr.header["field"]["kind"] == "paper"


def test_drive_record_unchanged(tmp_path):
    from marsbullet.missions import drive

    params = {"map": "flat", "starts": [(50, 50)], "waypoints": [(52, 50)], "timeout": 8}
    _same_record(drive, params, tmp_path)
    tr = load_trace(tmp_path / "t.npz")
    assert tr["quat"].shape[1:] == (1, 4)
    assert tr["pos"][-1, 0, 0] > tr["pos"][0, 0, 0]  # drove east


def test_physics_exploration_record_unchanged(tmp_path):
    from marsbullet.missions import exploration

    params = {"map": "random", "size": (10, 10), "robots": 2, "body": "physics", "max_steps": 12}
    _same_record(exploration, params, tmp_path)
    tr = load_trace(tmp_path / "t.npz")
    assert tr.header["units"] == "m" and tr["heights"].shape == (10, 10)


def test_grid_trace_contents(grid_trace):
    record, tr = grid_trace
    h, w = tr.shape
    assert tr["hazard"].shape == (h, w) and tr["hazard"].dtype == np.uint8
    # robots start at the base (map centre) in cell units
    bx, by = tr.header["base"]
    np.testing.assert_allclose(tr["pos"][0, :, :2], [[bx + 0.5, by + 0.5]] * tr.n_robots)
    # the sparse first-seen ticks rebuild every sampled known-cell count
    for i in (0, len(tr["tick"]) // 2, len(tr["tick"]) - 1):
        for k in range(tr.n_robots):
            sel = (tr["seen_robot"] == k) & (tr["seen_tick"] <= tr["tick"][i])
            assert sel.sum() == tr["known"][i, k]
    kinds = {e.kind.value for e in tr.events()}
    assert "exchange" in kinds
    assert len(tr.events()) == len(record["events"])


def test_not_a_trace(tmp_path):
    from marsbullet.core.errors import InputError

    np.savez(tmp_path / "x.npz", a=np.zeros(3))
    with pytest.raises(InputError):
        load_trace(tmp_path / "x.npz")


def _as_record_events(tr) -> list[dict]:
    out = []
    for e in tr.events():
        d = {"tick": e.tick, "kind": e.kind.value, "robot": e.robot}
        for name in ("partner", "cell", "value"):
            if getattr(e, name) is not None:
                d[name] = getattr(e, name)
        out.append(d)
    return out


@pytest.mark.parametrize("strategy", ["base", "rendezvous"])
def test_trace_events_are_the_records_events_field_by_field(strategy, tmp_path):
    # partners included: the base's exchanges (partner BASE) and the pairs' (a robot id)
    from marsbullet.missions import exploration

    params = {"map": "random", "size": (12, 12), "robots": 2, "strategy": strategy}
    record = _same_record(exploration, {**params, "connection_time": 40}, tmp_path)
    events = _as_record_events(load_trace(tmp_path / "t.npz"))
    for e in events:  # values are stored as float32
        if "value" in e:
            e["value"] = pytest.approx(e["value"], rel=1e-6)
    assert events == record["events"]
    assert any("partner" in e for e in record["events"])


def test_every_robot_mode_of_the_brain_can_be_traced():
    from marsbullet.brain.exploration.mission import Mode
    from marsbullet.video.trace import MODES

    assert {m.value for m in Mode} <= set(MODES)
    assert MODES[:5] == ("explore", "to_base", "to_meeting", "lost", "stranded")  # old traces


def test_a_traced_run_with_timed_exchanges_renders(tmp_path):
    from marsbullet.cli.main import main

    trace, video = tmp_path / "t.npz", tmp_path / "t.mp4"
    argv = "explore --map random --size 12x12 --robots 2 --exchange timed --radio uhf"
    argv = [*argv.split(), "--connection-time", "40", "--trace", str(trace)]
    assert main(argv) == 0
    tr = load_trace(trace)
    assert "exchanging" in tr.header["modes"]
    exchanging = tr.header["modes"].index("exchanging")
    assert (tr["mode"] == exchanging).any()  # the run did spend samples exchanging
    assert main(["render", str(trace), "--out", str(video), "--size", "160x120"]) == 0
    assert video.stat().st_size > 0


def test_physics_anomaly_trace_names_its_body(tmp_path):
    """A physics anomaly run's trace says physics (the video's panel prints it), carries the
    rovers' headings and the map's heights; the grid run's still says grid."""
    pytest.importorskip("pybullet")
    from marsbullet.missions import anomaly

    flat = tmp_path / "flat20.npy"
    np.save(flat, np.ones((20, 20), dtype=np.int64))
    params = {"steps": 3, "map": str(flat), "body": "physics", "devil_margin": 5.0}
    _same_record(anomaly, params, tmp_path)
    tr = load_trace(tmp_path / "t.npz")
    assert tr.header["body"] == "physics" and tr.header["map"] == "flat20.npy"
    assert tr["heights"].shape == (20, 20) and "rover_size" in tr.header
    assert np.any(tr["yaw"][-1] != 0.0)  # real headings, not the grid's 0
    _same_record(anomaly, {"width": 20, "height": 20, "steps": 3, "devil_margin": 5.0}, tmp_path)
    assert load_trace(tmp_path / "t.npz").header["body"] == "grid"


def test_an_array_trace_holds_its_fitted_tracks_from_the_tick_they_were_fitted(tmp_path):
    """The listening array: the trace keeps the team's posts and every fitted track with the
    tick its event was fitted (the record's pass, where the video draws it), and the record is
    the untraced run's; a frame after the fit draws the track."""
    from marsbullet.missions import anomaly
    from marsbullet.video.top import TopView

    params = {"strategy": "array", "estimator": "passes", "formation": "grid", "robots": 5,
              "field": "physical", "mill_sigma": 7.0, "mill_offset": 30.0, "map": "flat",
              "cell_size": 4.0, "start_radius": 0.05, "steps": 140, "track_lifetimes": True,
              "devil_list": [{"x": 1.0, "y": 185.0, "vx": 5.0, "vy": 0.8,
                              "t_start": 400.0}]}  # fmt: skip
    record = _same_record(anomaly, params, tmp_path, seed=0)
    tr = load_trace(tmp_path / "t.npz")
    (fit,) = record["pass_fits"]
    (track,) = tr["track"]
    x, y, vx, vy, t_ref = (record["passes"][0][k] for k in ("x", "y", "vx", "vy", "t_ref"))
    np.testing.assert_allclose(track[:5], [x, y, vx, vy, t_ref], rtol=1e-6)
    first, until = tr["track_ticks"][0]
    assert until == -1 and tr["time"][tr["tick"] == first][0] >= fit["t1"]  # known once fitted
    assert tr["time"][tr["tick"] == first - 1][0] < fit["t1"]
    np.testing.assert_allclose(tr["posts"], record["posts"], atol=1e-3)
    view = TopView(tr, (320, 240))
    before = view.frame(float(fit["t1"]) - 50.0)
    after = view.frame(float(tr["time"][tr["tick"] == first][0]))
    x0, y0, w, h = view.map_x0, view.map_y0, view.map_w, view.map_h

    def track_pixels(img):  # the map area only: the panel names the count in the same colour
        return int((img[y0 : y0 + h, x0 : x0 + w] == [120, 230, 255]).all(axis=-1).sum())

    assert track_pixels(before) == 0 and track_pixels(after) > 50
    from marsbullet.core.errors import InputError
    from marsbullet.video.trace import validate_trace

    for name, damage in (("track", np.nan), ("track", 1e9)):
        arrays = {k: v.copy() for k, v in tr.arrays.items()}
        arrays[name][0, 0] = damage
        with pytest.raises(InputError, match="'track' holds"):
            validate_trace(tmp_path / "t.npz", tr.header, arrays)
    arrays = {k: v for k, v in tr.arrays.items() if k != "posts"}
    with pytest.raises(InputError, match="no 'posts' array"):
        validate_trace(tmp_path / "t.npz", tr.header, arrays)
