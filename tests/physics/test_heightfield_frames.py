"""Heightfield and the one cell <-> world conversion, checked against PyBullet itself."""

import numpy as np
import pytest
from physics_maps import hand_map

from marsbullet.bodies.physics import PhysicsWorld
from marsbullet.core.errors import InputError
from marsbullet.terrain.heightfield import GridFrame, HeightfieldConfig, build_heightfield
from marsbullet.terrain.maps import TerrainMap, load_map


def test_frame_round_trip_and_centres():
    f = GridFrame(width=7, height=3, cell_size=2.0)
    cells = np.array([[0, 0], [6, 2], [3, 1]])
    world = f.cell_to_world(cells)
    assert np.allclose(world, [[1, 1], [13, 5], [7, 3]])
    assert np.array_equal(f.world_to_cell(world), cells)
    # cell edges belong to the upper cell; negative coordinates are off the map
    assert np.array_equal(f.world_to_cell([[2.0, 0.0], [-0.01, 0.5]]), [[1, 0], [-1, 0]])
    assert f.contains([[6, 2], [7, 2], [0, 3], [-1, 0]]).tolist() == [True, False, False, False]
    assert f.extent == (14.0, 6.0)


def test_heightfield_array_is_y_by_x_with_subcells():
    hazard = np.ones((4, 9))
    hazard[1, 7] = 5  # asymmetric marker: row y=1, column x=7
    cfg = HeightfieldConfig(cell_size=1.0, vertex_spacing=0.5)
    hf = build_heightfield(hand_map(hazard), cfg)
    assert hf.heights.shape == (8, 18) and hf.rows == 18 and hf.columns == 8
    raised = np.argwhere(hf.heights > 0.5)
    assert {tuple(v) for v in raised} == {(2, 14), (2, 15), (3, 14), (3, 15)}  # [j, i]
    # bilinear lookup at the marker cell centre (7.5, 1.5) is on the block
    assert hf.height_at((7.5, 1.5)) >= cfg.block_height
    assert hf.height_at((2.5, 1.5)) == pytest.approx(0.0)


def test_pybullet_agrees_on_axis_order_and_recentring():
    """A non-square map with one raised cell: PyBullet's surface must put it where we say."""
    hazard = np.ones((6, 11))
    hazard[4, 8] = 5  # x=8, y=4: swapping axes or forgetting the recentring would miss it
    elevation = np.linspace(0, 1, 11)[None, :].repeat(6, axis=0)  # tilted: min != -max
    t = hand_map(hazard, elevation)
    with PhysicsWorld(t, heightfield=HeightfieldConfig(cell_size=2.0, relief=3.0)) as w:
        for cx, cy in [(8, 4), (4, 2), (1, 1), (10, 0), (0, 5)]:
            xy = w.frame.cell_to_world((cx, cy))
            assert w.raycast_ground(xy) == pytest.approx(float(w.ground_height(xy)), abs=0.02)
        top = w.raycast_ground(w.frame.cell_to_world((8, 4)))
        assert top > 0.8 + 3.0 * 0.7  # block on the tilted relief
        assert w.raycast_ground(w.frame.cell_to_world((4, 4))) < 3.0 * 0.5


def test_hazard_levels_get_rougher_and_level5_is_a_wall():
    t = load_map("rugged")
    hf = build_heightfield(t)
    k = HeightfieldConfig().subcells
    hz = np.repeat(np.repeat(t.hazard, k, 0), k, 1)
    # local roughness = deviation from the 3x3 vertex mean, per level
    from scipy.ndimage import uniform_filter

    dev = np.abs(hf.heights - uniform_filter(hf.heights, 3, mode="nearest"))
    rough = [np.median(dev[hz == lvl]) for lvl in (1, 2, 3, 4)]
    assert rough == sorted(rough) and rough[3] > 3 * rough[0]
    # level-5 vertices stand at least the block height above the bare relief
    bare = build_heightfield(
        TerrainMap(np.ones_like(t.hazard), t.ruggedness, t.elevation, meta=t.meta)
    )
    assert (hf.heights - bare.heights)[hz == 5].min() >= HeightfieldConfig().block_height
    assert np.abs(hf.heights - bare.heights)[hz == 1].max() == 0.0


def test_same_map_same_heights_and_bad_configs():
    t = load_map("rugged")
    assert np.array_equal(build_heightfield(t).heights, build_heightfield(t).heights)
    with pytest.raises(InputError, match="vertex_spacing"):
        HeightfieldConfig(cell_size=2.0, vertex_spacing=2.0)  # 0.8 m over 2 m: a ramp
    with pytest.raises(InputError, match="cell_size"):
        HeightfieldConfig(cell_size=0.0)
    assert HeightfieldConfig.exploration().subcells == 4
