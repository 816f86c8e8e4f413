"""The same fault schedules on the physics body (tiny map: PyBullet runs are slow)."""

from __future__ import annotations

import pytest

from marsbullet.core.seeding import Streams
from marsbullet.missions.exploration import Params, run
from marsbullet.terrain.maps import generate_rugged, save_npz


@pytest.fixture(scope="module")
def small_map(tmp_path_factory):
    path = tmp_path_factory.mktemp("maps") / "small.npz"
    save_npz(generate_rugged(Streams(3), 12, 12), path)
    return str(path)


@pytest.mark.slow
def test_physics_body_takes_the_same_faults(small_map):
    params = dict(map=small_map, strategy="base", robots=2, connection_time=30, body="physics")
    faults = ["stall:0@5+15", "lose:1@40", "dropout:0.2"]
    rec = run(Params(**params, faults=faults), 0)
    assert rec["faults"] == faults and rec["lost_robots"] == [1]
    assert rec["completed"] or rec["stall_reason"], rec  # it finishes, or says why not
    assert rec["lost_unique_data"] >= 0 and rec["dropped_links"] >= 0
    again = run(Params(**params, faults=faults), 0)
    strip = lambda r: {k: v for k, v in r.items() if k != "timing"}  # noqa: E731
    assert strip(again) == strip(rec)
