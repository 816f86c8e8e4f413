"""What an anomaly and a drive trace hold, compared with the episode they were written from: the
field and its devils, where each devil is (or is not) at every sample, the drive's path, map
and rover size (fast enough for the mutation run, docs/testing.md)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from marsbullet.core.config import validate
from marsbullet.video.trace import TraceWriter, _rover_size

DEVIL = ("x", "y", "strength", "vx", "vy", "height", "t_start", "lifetime")


class Keeping(TraceWriter):
    """A trace writer that keeps the episode, and each sample's predictions."""

    def on_start(self, episode) -> None:
        self.episode = episode
        self.predictions: list = []
        world = getattr(episode, "world", None)
        if world is not None:  # the first rover's bounding box, while the world is open
            r = world.rovers[0]
            self.aabb = r.world.client.getAABB(r.body, -1)
        super().on_start(episode)

    def _sample(self, ep, tick: int) -> None:
        if self.header["mission"] == "anomaly":
            self.predictions.append(list(ep.predictions or []))
        super()._sample(ep, tick)


def _anomaly(params: dict, seed: int = 5) -> Keeping:
    from marsbullet.missions import anomaly

    writer = Keeping()
    anomaly.run(validate(anomaly.Params, params), seed, hooks=[writer])
    return writer


def test_an_anomaly_trace_holds_its_field_devils_and_predictions():
    # one devil for ever (an infinite lifetime: None in the header), one that starts late and
    # ends early (samples with it inactive on both sides)
    devils = [
        {"x": 12.0, "y": 15.0, "vx": 0.3},
        {"x": 20.0, "y": 8.0, "t_start": 5.0, "lifetime": 10.0},
    ]
    params = {"width": 30, "height": 30, "steps": 40, "devil_list": devils}
    w = _anomaly(params)
    body, header, a = w.episode.body, w.header, w.arrays()
    field = body.field
    assert header["field"]["kind"] == "paper" and header["field"]["cap"] == field.cap
    expected = [
        {k: (v if math.isfinite(v) else None) for k in DEVIL for v in [float(getattr(d, k))]}
        for d in field.devils
    ]
    assert header["field"]["devils"] == expected
    assert (header["units"], header["time_unit"]) == ("m", "s")
    assert header["sensor_height"] == body.sensor_height and header["body"] == "grid"
    assert "quat" not in a and (a["yaw"] == 0).all()  # the grid body has no headings
    assert None in header["field"]["devils"][0].values()
    active = [[d.active(float(t)) for d in field.devils] for t in a["time"]]
    assert not all(map(all, active)) and all(row[0] for row in active)
    for i, t in enumerate(a["time"]):
        for j, d in enumerate(field.devils):
            if active[i][j]:
                np.testing.assert_allclose(a["devil_pos"][i, j], d.position(float(t)), rtol=1e-6)
            else:
                assert np.isnan(a["devil_pos"][i, j]).all()
    located = 0
    for i, preds in enumerate(w.predictions):
        for k in range(header["n_robots"]):
            p = preds[k] if k < len(preds) else None
            if p is None or not p.located:
                assert np.isnan(a["pred"][i, k]).all()
                continue
            located += 1
            s = math.nan if p.strength is None else p.strength
            np.testing.assert_allclose(a["pred"][i, k], (p.x, p.y, s), rtol=1e-6)
    assert located  # the run made predictions to compare


def test_a_physical_field_trace_names_its_kind_and_breakdown():
    w = _anomaly({"width": 30, "height": 30, "steps": 3, "field": "physical"})
    field = w.episode.body.field
    assert w.header["field"]["kind"] == "physical"
    assert w.header["field"]["cap"] == field.breakdown


def test_a_drive_trace_holds_its_path_map_and_rover_size():
    from marsbullet.missions import drive

    params = {"map": "flat", "starts": [(50, 50)], "waypoints": [(52, 50)], "timeout": 4}
    writer = Keeping()
    drive.run(validate(drive.Params, params), 5, hooks=[writer])
    ep, header, a = writer.episode, writer.header, writer.arrays()
    world = ep.world
    assert header["path"] == [[float(x) for x in p] for p in ep.path]
    assert header["map"] == world.terrain.name and header["body"] == "physics"
    assert a["hazard"].dtype == np.uint8
    np.testing.assert_array_equal(a["hazard"], world.terrain.hazard)
    assert (header["units"], header["time_unit"]) == ("m", "s") and "quat" in a
    lo, hi = writer.aabb
    assert header["rover_size"] == [round(float(b - x), 3) for x, b in zip(lo, hi, strict=True)]
    assert all(0.05 < s < 5 for s in header["rover_size"])  # a rover, in metres


def test_a_world_without_rovers_gets_a_default_marker_size():
    assert _rover_size(SimpleNamespace(rovers=[])) == [0.5, 0.4, 0.3]
