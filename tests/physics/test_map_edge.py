"""The terrain's apron: ground beyond the map's edge, so a rover pushed over it does not fall
off the end of the heightfield (five rovers of the stall check did, and tipped)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from marsbullet.terrain.maps import load_map
from tests.physics.physics_maps import hand_map

pytest.importorskip("pybullet")


def test_the_apron_carries_the_edge_heights_on_and_leaves_the_map_in_place():
    from marsbullet.bodies.physics.world import APRON, PhysicsWorld
    from marsbullet.terrain.heightfield import HeightfieldConfig

    rugged = load_map("rugged")
    part = hand_map(rugged.hazard[40:52, 30:46], rugged.elevation[40:52, 30:46])
    with PhysicsWorld(part, heightfield=HeightfieldConfig(cell_size=2.0)) as world:
        hf = world.heightfield
        d, z = hf.spacing, hf.heights
        ny, nx = z.shape
        rng = np.random.default_rng(0)
        for i, j in zip(rng.integers(0, nx, 40), rng.integers(0, ny, 40), strict=True):
            # the collision shape's vertices where the map's heights put them (float32 in
            # PyBullet); between vertices its triangles and height_xy's bilinear patch differ
            ground = world.raycast_ground(((i + 0.5) * d, (j + 0.5) * d))
            assert ground == pytest.approx(z[j, i], abs=1e-4)
        for j in rng.integers(0, ny, 5):  # beyond the west and east edges: the edge's heights
            y = (j + 0.5) * d
            assert world.raycast_ground((-0.5 * APRON, y)) == pytest.approx(z[j, 0], abs=1e-4)
            east = nx * d + 0.5 * APRON
            assert world.raycast_ground((east, y)) == pytest.approx(z[j, -1], abs=1e-4)
        for i in rng.integers(0, nx, 5):  # and south and north
            x = (i + 0.5) * d
            assert world.raycast_ground((x, -0.5 * APRON)) == pytest.approx(z[0, i], abs=1e-4)
            north = ny * d + 0.5 * APRON
            assert world.raycast_ground((x, north)) == pytest.approx(z[-1, i], abs=1e-4)


def test_a_rover_pushed_over_the_maps_edge_stands_on_the_apron_and_drives_back():
    from marsbullet.bodies.physics.control import ARRIVED
    from marsbullet.bodies.physics.world import PhysicsWorld
    from marsbullet.terrain.heightfield import HeightfieldConfig

    with PhysicsWorld(
        hand_map(np.ones((4, 4))), heightfield=HeightfieldConfig(cell_size=2.0)
    ) as world:
        rover = world.add_rover((0, 2))
        world.settle(1.0)
        c = world.client
        pos, q = c.getBasePositionAndOrientation(rover.body)
        # the pose of the stall check's pushed rover: centre 0.1 m from the edge, most of it
        # beyond (it fell to z = -46 m and was reported tipped)
        c.resetBasePositionAndOrientation(rover.body, (0.1, pos[1], pos[2]), q)
        world.run(3.0)
        assert not rover.out
        assert rover.pose.tilt < math.radians(5.0)
        off = rover.pose.z
        assert rover.cell == (0, 2)  # the brain is told of an edge cell, never x = -1
        rover.follow([(1.0, 5.0)])
        world.run(60.0, until=lambda w: rover.status != "driving")
        assert rover.status == ARRIVED
        assert off == pytest.approx(rover.pose.z, abs=0.02)  # it stood on ground level with the map
