"""The link model on the physics body: the same decisions as the grid body for the same cells and
seed, the URDFs' antenna heights, and the grid's ``ray`` against PyBullet's own ray."""

from __future__ import annotations

import numpy as np
import pytest

from marsbullet.bodies.grid.exploration import GridExplorationBody
from marsbullet.bodies.physics import PhysicsWorld
from marsbullet.bodies.physics.exploration import PhysicsExplorationBody
from marsbullet.brain.exploration.body import BASE
from marsbullet.core.seeding import Streams
from marsbullet.missions.exploration import Params, build_terrain, prepare
from marsbullet.terrain.heightfield import HeightfieldConfig
from marsbullet.terrain.link import (
    BASE_ANTENNA,
    LONG,
    ROVER_ANTENNA,
    SHORT,
    LinkModel,
    preset,
)
from marsbullet.terrain.maps import TerrainMap

SMALL = {"map": "random", "size": (24, 24), "robots": 3}


def _flat() -> TerrainMap:
    hazard = np.ones((20, 30), dtype=np.uint8)
    z = np.zeros(hazard.shape)
    return TerrainMap(hazard, z, z, name="flat", meta={"seed": 1})


def test_the_antenna_heights_are_the_urdfs():
    with PhysicsWorld(_flat(), heightfield=HeightfieldConfig(cell_size=2.0)) as world:
        rover = world.add_rover((10, 10))
        station = world.add_station((14, 10))
        world.settle(1.0)
        for node, height in ((rover, ROVER_ANTENNA), (station, BASE_ANTENNA)):
            x, y, z = node.antenna_position()
            assert z - float(world.ground_height((x, y))) == pytest.approx(height, abs=0.03)


@pytest.mark.parametrize("radio, power", [("wifi", 1e-7), ("uhf", None)])
def test_grid_and_physics_bodies_take_the_same_link_decisions(radio, power):
    params = {**SMALL, "radio": radio, "radio_power": power}
    seed = 11
    grid = prepare(Params(**params), seed)
    with prepare(Params(**params, body="physics"), seed) as physics:
        pbody, gbody = physics.episode.body, grid.episode.body
        assert isinstance(pbody, PhysicsExplorationBody)
        assert isinstance(gbody, GridExplorationBody)
        # built apart (the grid's heights from the map, the physics body's from its world)
        assert pbody.links is not gbody.links
        assert pbody.links.heightfield is not gbody.links.heightfield
        gbody.cells = list(pbody.cells)
        nodes = [*range(3), BASE]
        for a in nodes:
            for b in nodes:
                if a != b:
                    assert gbody.long_link(a, b) is pbody.long_link(a, b)
                    assert gbody.short_link(a, b) is pbody.short_link(a, b)
                    assert gbody.short_rate(a, b) == pbody.short_rate(a, b)  # timed exchanges
        # every cell pair, not only where the rovers stand: the same numbers, bit for bit
        rng = np.random.default_rng(0)
        cells = pbody.links.codes
        decided = []
        for ea, eb in rng.integers(0, cells, (300, 2)):
            ea, eb = int(ea), int(eb)
            for which in (SHORT, LONG):
                got = pbody.links.budget(which, ea, eb)
                assert gbody.links.budget(which, ea, eb) == got
                decided.append(got.up)
        if power is not None:
            assert 0 < sum(decided) < len(decided)  # some up, some down: the test can fail


def test_another_seed_shadows_differently_on_both_bodies():
    hf = HeightfieldConfig(cell_size=2.0)
    terrain = build_terrain(Params(**SMALL), Streams(0))
    with PhysicsWorld(terrain, heightfield=hf, seed=4) as world:
        a = LinkModel(world.heightfield, preset("wifi"), Streams(4))
        b = LinkModel(world.heightfield, preset("wifi"), Streams(5))
        assert a.budget(LONG, 0, 900).shadowing != b.budget(LONG, 0, 900).shadowing


def test_the_grid_ray_is_pybullets_ray_between_the_same_antennas():
    # the grid's "ray" samples the bilinear heights; PyBullet triangulates them: the two agree
    # except at grazing incidence
    terrain = build_terrain(Params(**SMALL), Streams(3))
    with PhysicsWorld(terrain, heightfield=HeightfieldConfig(cell_size=2.0)) as world:
        model = LinkModel(world.heightfield, preset("ray"), Streams(0))
        w = terrain.shape[1]
        rng = np.random.default_rng(2)
        agree, blocked = 0, 0
        pairs = rng.integers(0, terrain.hazard.size, (400, 2))
        for ca, cb in pairs:
            ends = []
            for c in (int(ca), int(cb)):
                x, y = (c % w + 0.5) * 2.0, (c // w + 0.5) * 2.0
                ends.append((x, y, float(world.ground_height((x, y))) + ROVER_ANTENNA))
            pybullet_clear = world._ray(ends[0], ends[1])[0] < 0
            ours = model.budget(LONG, 2 * int(ca), 2 * int(cb)).clear
            agree += ours == pybullet_clear
            blocked += not pybullet_clear
        assert 50 < blocked < 350  # rays both ways, or agreeing proves little
        assert agree >= 0.97 * len(pairs)


def test_a_timed_exchange_runs_on_the_physics_body():
    params = Params(**SMALL, body="physics", radio="wifi", exchange="timed", max_steps=60)
    with prepare(params, 2) as prepared:
        body = prepared.episode.body
        brain = prepared.episode.brain
        # the physics body's tick is the grid's at the same cell size: 2 m at 0.2 m/s
        assert brain.config.tick_seconds == pytest.approx(body.substeps_per_tick * 0.1)
        assert brain.config.tick_seconds == pytest.approx(10.0)
        assert brain.config.timed_exchanges and brain.config.unit_bytes == params.data_unit
