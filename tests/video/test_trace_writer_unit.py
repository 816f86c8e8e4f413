"""What a trace keeps, field by field, where the whole-run tests do not look: the map of an
episode handed no terrain, the dtypes a renderer relies on, events read back exactly, and an
array team's tracks as they are replaced."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from marsbullet.brain.events import BASE, Event, EventKind
from marsbullet.brain.exploration.mission import ExplorationBrain, ExplorationConfig
from marsbullet.episode import run_episode
from marsbullet.episode.exploration import ExplorationEpisode
from marsbullet.video.trace import MODES, TraceWriter, load_trace, save_trace
from tests.episode.fake_body import FakeExplorationBody

W = H = 7
START = 3 * W + 3


def test_an_episode_with_no_terrain_traces_its_walls_from_the_brain(tmp_path):
    passable = np.ones((H, W), bool)
    passable[0, :3] = False  # three walls along the top row
    brain = ExplorationBrain(
        passable, np.ones(W * H), 2, START, ExplorationConfig(strategy="none"),
        np.ones(W * H, dtype=np.int64), [np.random.default_rng(k) for k in range(2)],
        kernels="numpy",
    )  # fmt: skip
    body = FakeExplorationBody((H, W), 2, START, walls=[0, 1, 2])
    path = tmp_path / "t.npz"
    run_episode(ExplorationEpisode(brain, body), [TraceWriter(path)], max_ticks=5)
    trace = load_trace(path)
    hazard = trace["hazard"]
    assert hazard.dtype == np.uint8 and hazard.shape == (H, W)
    assert hazard.tolist() == np.where(passable, 1, 5).tolist()
    assert trace.header["body"] == "grid" and trace.header["units"] == "cell"
    assert trace.header["map"] is None and "heights" not in trace
    assert trace.header["base"] == [START % W, START // W]


def test_a_grid_traces_map_is_its_terrains_levels(tmp_path):
    from marsbullet.missions import exploration
    from tests.video.conftest import run_traced

    hazard = np.ones((10, 10), np.int64)
    hazard[0] = [1, 2, 3, 4, 5, 5, 4, 3, 2, 1]
    np.save(tmp_path / "levels.npy", hazard)
    params = {"map": str(tmp_path / "levels.npy"), "robots": 1, "connection_time": 20,
              "max_steps": 5}  # fmt: skip
    _, trace = run_traced(exploration, params, tmp_path / "g.npz")
    assert trace["hazard"].dtype == np.uint8
    assert trace["hazard"].tolist() == hazard.tolist()  # levels, not passable / impassable


def test_a_physics_trace_keeps_poses_in_metres_and_uint8_levels(tmp_path):
    from marsbullet.missions import exploration
    from tests.video.conftest import run_traced

    params = {"map": "random", "size": (8, 8), "robots": 1, "body": "physics",
              "connection_time": 20, "max_steps": 3}  # fmt: skip
    _, trace = run_traced(exploration, params, tmp_path / "p.npz")
    assert trace.header["body"] == "physics" and trace.header["units"] == "m"
    assert trace["hazard"].dtype == np.uint8 and trace["heights"].dtype == np.float16
    assert trace["quat"].shape == (trace["tick"].size, 1, 4)
    assert trace["time"][-1] > trace["tick"][-1]  # seconds, ~10 control periods a cell


def test_a_drive_trace_keeps_uint8_levels(drive_trace):
    _, trace = drive_trace
    assert trace["hazard"].dtype == np.uint8
    assert trace["hazard"][:, 9:].min() == 4


def test_events_are_read_back_as_they_were_written(tmp_path):
    events = [
        Event(0, EventKind.EXCHANGE, 0, BASE, 0, None),  # cell 0 is a cell, not "none"
        Event(3, EventKind.PARTIAL_EXCHANGE, 1, 0, None, 2.5),
        Event(4, EventKind.LOST, 1, None, 7, 0.0),
    ]
    kinds = [k.value for k in EventKind if k is not EventKind.PREDICTION]
    arrays = {
        "tick": np.array([0], np.int32), "time": np.zeros(1, np.float32),
        "pos": np.zeros((1, 2, 3), np.float32), "yaw": np.zeros((1, 2), np.float16),
        "hazard": np.ones((2, 4), np.uint8), "heights": np.zeros((2, 4), np.float16),
        "ev_tick": np.array([e.tick for e in events], np.int32),
        "ev_kind": np.array([kinds.index(e.kind.value) for e in events], np.int8),
        "ev_robot": np.array([e.robot for e in events], np.int8),
        "ev_partner": np.array([-2 if e.partner is None else e.partner for e in events], np.int16),
        "ev_cell": np.array([-1 if e.cell is None else e.cell for e in events], np.int32),
        "ev_value": np.array([math.nan if e.value is None else e.value for e in events],
                             np.float32),
    }  # fmt: skip
    header = {"format": "marsbullet-trace", "version": 1, "mission": "drive", "body": "physics",
              "n_robots": 2, "shape": [2, 4], "units": "m", "cell_size": 1.0,
              "event_kinds": kinds, "modes": list(MODES)}  # fmt: skip
    save_trace(tmp_path / "e.npz", header, arrays)
    assert load_trace(tmp_path / "e.npz").events() == events


class Team:
    """An array team as the trace reads it: a list of tracks and where its posts first were."""

    def __init__(self) -> None:
        self.tracks: list = []
        self.first_posts = np.array([[1.0, 2.0], [3.0, 4.0]])


def track(x: float) -> SimpleNamespace:
    return SimpleNamespace(x=x, y=0.0, vx=0.0, vy=0.0, t_ref=0.0, t_on=0.0, t_off=1.0,
                           strength=1.0)  # fmt: skip


def test_an_array_teams_tracks_are_kept_with_the_ticks_each_was_held():
    writer = TraceWriter()
    team = writer._team = Team()
    a, b, c = track(1.0), track(2.0), track(3.0)
    team.tracks = [a]
    writer._sample_tracks(2)
    team.tracks = [a, b]
    writer._sample_tracks(5)
    writer._sample_tracks(6)  # unchanged: nothing new
    team.tracks = [c, b]  # a replaced (joined into c)
    writer._sample_tracks(9)
    team.tracks = []
    writer._sample_tracks(12)
    assert [row[0] for row in writer._track_rows] == [1.0, 2.0, 3.0]
    assert writer._track_ticks == [[2, 9], [5, 12], [9, 12]]
    assert writer._held == {}
