"""The anomaly brain on PyBullet rovers: paired with the grid body, converging on a devil."""

import numpy as np
import pytest

from marsbullet.core.seeding import Streams
from marsbullet.missions.anomaly import Params, nearest_passable, run

pytest.importorskip("pybullet")


def _small(**kw):
    # a 30 x 30 m field keeps the drive short; devil in the middle, rovers 9 m away
    base = dict(robots=2, width=30, height=30, steps=25, record_tracks=True, devil_margin=5.0)
    return Params(**{**base, **kw})


def test_noise_free_mill_static_devil_ends_within_2_m(tmp_path):
    flat = tmp_path / "flat30.npy"
    np.save(flat, np.ones((30, 30), dtype=np.int64))
    p = _small(body="physics", map=str(flat), devil_list=[{"x": 15.0, "y": 16.0}], steps=40)
    rec = run(p, 0)
    assert rec["termination"] == "completed" and len(rec["distance_error"]) == 40
    assert rec["final_distance_error"] is not None and rec["final_distance_error"] < 2.0, rec[
        "distance_error"
    ]
    assert rec["sim_time"] > 40 * 4.0  # real drives: >= 1 m at 0.2 m/s per step
    assert rec["tipped"] == 0


def test_grid_and_physics_runs_of_one_seed_share_devils_starts_and_mill_offsets(tmp_path):
    flat = tmp_path / "flat30.npy"
    np.save(flat, np.ones((30, 30), dtype=np.int64))
    common = dict(map=str(flat), steps=3, mill_offset=30.0, mill_sigma=5.0)
    grid = run(_small(body="grid", **common), 4)
    phys = run(_small(body="physics", **common), 4)
    assert grid["devils"] == phys["devils"]
    assert grid["starts"] == phys["starts"]
    assert grid["tracks"][0][0] == phys["tracks"][0][0]
    for key in ("distance_error", "strength_error", "final_distance_error", "predictions"):
        assert key in phys
    assert phys["params"]["body"] == "physics" and phys["sim_time"] > 0
    # the mill offsets come from the same per-robot stream on both bodies
    from marsbullet.bodies.physics.sensors import MillSensor, MillSpec

    spec = MillSpec(offset_max=30.0)
    grid_off = Streams(4).rng("mill", 1).uniform(-30.0, 30.0)
    assert MillSensor(spec, Streams(4).rng("mill", 1)).offset == grid_off


def test_start_on_impassable_cell_moves_to_the_nearest_passable_one():
    passable = np.ones((5, 5), dtype=bool)
    passable[2, 2] = passable[2, 1] = False
    passable[1, 2] = False  # (x=2, y=1)
    # distance-1 candidates (3, 2) and (2, 3): the tie goes to the lower y
    assert nearest_passable([(2, 2), (0, 0)], passable) == [(3, 2), (0, 0)]


def test_rugged_map_moves_never_enter_impassable_cells_on_the_grid(tmp_path):
    hazard = np.ones((30, 30), dtype=np.int64)
    hazard[10:20, 14:16] = 5  # a wall across the middle
    hazard[24, 15] = 5  # robot 0's start cell (15, 24) is impassable
    path = tmp_path / "wall.npy"
    np.save(path, hazard)
    rec = run(_small(body="grid", map=str(path), steps=60), 1)
    assert rec["starts"][0] != [15, 24]
    for track in rec["tracks"]:
        for x, y in track:
            assert hazard[y, x] < 5


def test_world_mills_take_the_grid_offsets_and_noise_streams(tmp_path):
    from marsbullet.bodies.physics.sensors import MillSpec
    from marsbullet.bodies.physics.world import PhysicsWorld
    from marsbullet.fields import DustDevil, make_field
    from marsbullet.terrain.heightfield import HeightfieldConfig
    from marsbullet.terrain.maps import load_map

    flat = tmp_path / "flat10.npy"
    np.save(flat, np.ones((10, 10), dtype=np.int64))
    field = make_field("paper", [DustDevil(5.0, 5.0, 25_000.0)])
    spec = MillSpec(noise=5.0, offset_max=30.0)
    hf = HeightfieldConfig(cell_size=1.0)
    with PhysicsWorld(load_map(str(flat)), seed=9, heightfield=hf, field=field) as world:
        rovers = [world.add_rover(c, mill=spec) for c in ((2, 2), (7, 7))]
        for i, r in enumerate(rovers):
            assert r.mill.offset == Streams(9).rng("mill", i).uniform(-30.0, 30.0)
            expected = Streams(9).rng("sensor", i).normal(0.0, 5.0)
            assert r.mill.noise_rng.normal(0.0, 5.0) == expected


def test_a_stuck_anomaly_rover_backs_out_along_its_track_before_the_next_move():
    # The anomaly body had no recovery: a stuck rover re-drove from the same pose. Now it
    # reverses along its own track, as on the exploration body.
    import math

    from marsbullet.bodies.physics.anomaly import PhysicsAnomalyBody
    from marsbullet.bodies.physics.control import RECOVER_DISTANCE
    from marsbullet.bodies.physics.sensors import MillSpec
    from marsbullet.bodies.physics.world import PhysicsWorld
    from marsbullet.terrain.maps import generate_flat

    class Calm:  # no devil: the mills read zero
        def value(self, points, t):
            return np.zeros(len(points))

    world = PhysicsWorld(generate_flat(12, 12), field=Calm())
    with world:
        body = PhysicsAnomalyBody(world, [(2, 6)], np.ones((12, 12), bool), MillSpec())
        body.start()
        body.command(0, (1, 0))
        body.advance()  # one cell east: the rover now has a track
        body.command(0, (1, 0))
        body.advance()
        rover = body.rovers[0]
        crumbs = list(rover.track)
        start = rover.pose.xy
        rover.status, rover.fault = "stuck", "no progress"  # as the watchdog would
        body._back_out([rover])
        assert body.failed_moves["recovered"] == 1
        backed = math.dist(start, rover.pose.xy)
        assert 0.6 * RECOVER_DISTANCE < backed < 1.2 * RECOVER_DISTANCE
        assert rover.pose.x < start[0]  # back west, the way it came
        assert min(math.dist(rover.pose.xy, p) for p in crumbs) < 0.15


def _array(tmp_path, **kw):
    flat = tmp_path / "flat60.npy"
    np.save(flat, np.ones((60, 60), dtype=np.int64))
    base = dict(
        strategy="array", estimator="passes", formation="grid", robots=5, formation_spacing=10.0,
        field="physical", mill_sigma=7.0, mill_offset=30.0, map=str(flat), cell_size=2.0,
        start_radius=0.1, record_tracks=False, track_lifetimes=True,
    )  # fmt: skip
    return Params(**{**base, **kw})


def test_a_parked_array_advances_time_and_listens_at_the_mill_rate(tmp_path):
    """With every rover parked a step still lasts step_seconds, the parked rovers stay frozen
    (no physics steps) and hand the brain every mill sample (20 Hz), not one per step."""
    from marsbullet.bodies.physics.anomaly import PhysicsAnomalyBody
    from marsbullet.missions.anomaly import prepare

    prep = prepare(_array(tmp_path, steps=1, body="physics"), 0)
    body = prep.episode.body
    assert isinstance(body, PhysicsAnomalyBody) and body.listen_seconds == 5.0
    try:
        body.start()
        t_start = body.sim_time
        for k in range(body.n_robots):
            body.readings(k)
            body.command(k, (0, 0))
        t = body.advance()  # the rovers come to rest and freeze
        assert t == pytest.approx(t_start + 5.0, abs=0.11)
        for k in range(body.n_robots):
            body.readings(k)
            body.command(k, (0, 0))
        periods = body.world.cost.physics_periods
        assert body.advance() == pytest.approx(t + 5.0, abs=0.11)
        assert body.world.cost.physics_periods == periods  # frozen: nothing to simulate
        assert all(r.frozen for r in body.rovers)
        for k in range(body.n_robots):
            got = body.readings(k)
            assert len(got) >= 95  # 5 s at 20 Hz
            times = np.array([r.t for r in got])
            assert np.allclose(np.diff(times), 0.05, atol=1e-6)
    finally:
        prep.resources.close()


@pytest.mark.slow
def test_a_physics_array_tracks_a_devil_passing_overhead(tmp_path):
    """Rovers drive to a grid formation, park and listen; a 5 m/s devil born 60 m off passes
    over the array: one track, within 0.5 m at closest approach (the fit models the mills'
    lag; without it the lag at the devil's birth reads as extra devils)."""
    devil = [{"x": 1.0, "y": 50.0, "vx": 5.0, "vy": 0.8, "t_start": 180.0}]
    rec = run(_array(tmp_path, steps=50, body="physics", devil_list=devil), 0)
    scores = rec["pass_scores"]
    assert scores["false_detections"] == [] and scores["devils"][0]["found"]
    assert scores["devils"][0]["track_error"] < 0.5
    assert scores["devils"][0]["speed_error"] < 0.02
    assert rec["sim_time"] > 250.0


@pytest.mark.slow
def test_a_physics_array_re_forms_downwind_after_the_pass(tmp_path):
    """With reform_downwind the parked rovers, once the pass is fitted, drive 10 m along its
    heading and park again on the moved posts."""
    devil = [{"x": 1.0, "y": 50.0, "vx": 5.0, "vy": 0.8, "t_start": 180.0}]
    p = _array(
        tmp_path, steps=100, body="physics", devil_list=devil, record_tracks=True,
        reform_downwind=10.0,
    )  # fmt: skip
    rec = run(p, 0)
    (move,) = rec["reforms"]
    assert move["heading_deg"] == pytest.approx(9.09, abs=0.5)  # the devil's, atan(0.8 / 5)
    first = np.array(rec["posts"])
    shift = np.array(move["centre"]) - first.mean(0)
    assert np.hypot(*shift) == pytest.approx(10.0)
    tracks = np.array(rec["tracks"])  # robot, step, cell (2 m cells)
    np.testing.assert_array_equal(tracks[:, -1], np.floor((first + shift) / 2.0).astype(int))
    assert rec["pass_scores"]["devils"][0]["found"]
