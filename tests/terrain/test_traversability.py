"""The traversability map and the tip-over margins against closed forms (docs/physics.md,
"Traversability map")."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from marsbullet.bodies.physics.kinematic import footprint_radius
from marsbullet.bodies.physics.urdf import read_rover_urdf
from marsbullet.core.assets import asset_path
from marsbullet.core.errors import InputError
from marsbullet.terrain.heightfield import GridFrame, HeightfieldConfig, build_heightfield
from marsbullet.terrain.maps import TerrainMap, load_map
from marsbullet.terrain.traversability import (
    MARGIN,
    RoverLimits,
    Stability,
    TraversabilityMap,
    analyse_heights,
    patch_half_width,
    squeezed_cells,
    stability_margins,
    support_polygon,
    tip_angles,
)

D = 0.5  # vertex spacing [m]
CROSSING = ((1.0, 0.0), (1.0, 0.0), (1.2, 0.0), (1.0, 0.3))  # (time, risk) ticks, levels 1-4
# limits the test shapes are measured against (the rover's own come from its URDF below)
LIMITS = RoverLimits(footprint_radius=0.38, slope=math.radians(20.0), step=0.09, belly=0.08)


def rover():
    return read_rover_urdf(asset_path("urdf", "rover.urdf"))


def grid(width: int, height: int, cell: float = 2.0) -> tuple[GridFrame, np.ndarray, np.ndarray]:
    """Frame and world x, y of the vertices of a width x height map of 2 m cells at D."""
    k = round(cell / D)
    x = (np.arange(width * k) + 0.5) * D
    y = (np.arange(height * k) + 0.5) * D
    xx, yy = np.meshgrid(x, y)
    return GridFrame(width, height, cell), xx, yy


def quat(axis, angle):
    """(x, y, z, w) rotation by ``angle`` about the unit ``axis``."""
    s = math.sin(angle / 2)
    return (axis[0] * s, axis[1] * s, axis[2] * s, math.cos(angle / 2))


# --- per vertex: closed forms -----------------------------------------------------------------
def test_a_flat_plane_has_no_slope_step_roughness_or_belly():
    _, xx, _ = grid(5, 4)
    f = analyse_heights(np.full(xx.shape, 1.7), D, 1)
    for name in ("slope", "roughness", "step", "belly"):
        assert f[name].shape == xx.shape
        assert np.abs(f[name]).max() < 1e-12, name


@pytest.mark.parametrize("deg, azimuth", [(10.0, 0.0), (25.0, 30.0), (5.0, 200.0)])
def test_a_tilted_plane_has_its_slope_everywhere_and_no_roughness(deg, azimuth):
    _, xx, yy = grid(5, 4)
    g = math.tan(math.radians(deg))
    a = math.radians(azimuth)
    z = 3.0 + g * (math.cos(a) * xx + math.sin(a) * yy)
    f = analyse_heights(z, D, 1)
    assert np.allclose(f["slope"], math.radians(deg), atol=1e-12)  # border vertices too
    for name in ("roughness", "step", "belly"):
        assert np.abs(f[name]).max() < 1e-12, name


def test_a_spike_flags_exactly_its_patch():
    # a spike of h on flat ground: the 3 x 3 fit gives its own patch residuals 8h/9 and -h/9
    # (step h, belly 8h/9), an edge neighbour's patch step h and a diagonal one's 5h/6
    h = 0.1
    frame, xx, _ = grid(3, 3)
    z = np.zeros(xx.shape)
    j0, i0 = 5, 6
    z[j0, i0] = h
    f = analyse_heights(z, D, 1)
    dist = {(j - j0, i - i0) for j in range(12) for i in range(12)}
    step = {(dj, di): f["step"][j0 + dj, i0 + di] for dj, di in dist}
    for (dj, di), s in step.items():
        if (dj, di) == (0, 0) or abs(dj) + abs(di) == 1:
            assert s == pytest.approx(h, abs=1e-12)
        elif max(abs(dj), abs(di)) == 1:
            assert s == pytest.approx(5 * h / 6, abs=1e-12)
        else:
            assert abs(s) < 1e-12
    assert f["belly"][j0, i0] == pytest.approx(8 * h / 9, abs=1e-12)
    assert f["belly"][j0 + 1, i0] == pytest.approx(-h / 9, abs=1e-12)
    assert f["roughness"][j0, i0] == pytest.approx(math.sqrt((64 + 8) / 81) * h / 3, abs=1e-12)
    # step limit between 5h/6 and h: the spike and its 4 edge neighbours; belly limit under
    # 8h/9: the spike alone (and the belly flag adds nothing to the step's)
    limits = RoverLimits(0.38, math.radians(45.0), 0.9 * h, 0.85 * h)
    m = TraversabilityMap.from_heights(z, frame, D, limits, crossing=CROSSING)
    flagged = set(zip(*np.nonzero(m.vertex_keep_out), strict=True))
    assert flagged == {(j0, i0), (j0 + 1, i0), (j0 - 1, i0), (j0, i0 + 1), (j0, i0 - 1)}
    only_belly = RoverLimits(0.38, math.radians(45.0), 10.0, 0.85 * h)
    m = TraversabilityMap.from_heights(z, frame, D, only_belly, crossing=CROSSING)
    assert set(zip(*np.nonzero(m.vertex_keep_out), strict=True)) == {(j0, i0)}


def test_the_patch_holds_the_footprint():
    assert patch_half_width(0.38, 0.5) == 1  # the shipped rover: 3 x 3
    assert patch_half_width(0.5, 0.5) == 1
    assert patch_half_width(0.51, 0.5) == 2
    assert patch_half_width(0.38, 0.2) == 2
    assert patch_half_width(0.05, 0.5) == 1


# --- per cell ---------------------------------------------------------------------------------
def test_a_cell_is_judged_by_the_vertices_whose_patch_lies_inside_it():
    # 3 x 2 cells of 4 x 4 vertices: a spike on the first vertex column of cell (1, 0) is seen
    # by cell (1, 0)'s inner patches, not by cell (0, 0)'s, but the fine map flags the last
    # vertex column of cell (0, 0) (a footprint centred there has a wheel on the spike)
    frame, xx, _ = grid(3, 2)
    z = np.zeros(xx.shape)
    z[1, 4] = 0.2  # vertex row 1 of cell row 0, column 4 = first of cell x = 1
    m = TraversabilityMap.from_heights(z, frame, D, LIMITS, crossing=CROSSING)
    assert m.keep_out.tolist() == [[False, True, False], [False, False, False]]
    assert m.cell_step[0, 1] == pytest.approx(0.2) and m.cell_step[0, 0] == 0.0
    # the belly is measured under the inner footprints' centres: this peak is the fine map's
    assert m.cell_belly[0, 1] == pytest.approx(0.0, abs=1e-12)
    assert m.belly[1, 4] == pytest.approx(0.2 * 8 / 9) and m.vertex_keep_out[1, 4]
    assert m.vertex_keep_out[1, 3] and not m.keep_out[0, 0]
    assert m.keep_out_at(1.76, 0.75)  # vertex (3, 1)'s Voronoi cell, inside cell (0, 0)
    assert not m.keep_out_at(1.0, 1.0)  # cell (0, 0)'s centre
    assert m.cell_slope.shape == m.cell_roughness.shape == (2, 3)


def test_keep_out_at_agrees_with_the_cell_map_at_every_cell_centre():
    terrain = load_map("rugged")
    sub = TerrainMap(
        terrain.hazard[40:64, 30:60].copy(),
        terrain.ruggedness[40:64, 30:60].copy(),
        terrain.elevation[40:64, 30:60].copy(),
        "rugged-part",
        dict(terrain.meta),
    )
    m = TraversabilityMap.from_terrain(sub, HeightfieldConfig.exploration(), rover(), CROSSING)
    assert m.keep_out.any() and not m.keep_out.all()
    h, w = sub.shape
    for y in range(h):
        for x in range(w):
            # a squeezed cell's centre may be free ground: it is kept out for want of room
            centre = m.vertex_keep_out[4 * y + 1 : 4 * y + 3, 4 * x + 1 : 4 * x + 3].any()
            assert m.keep_out_at((x + 0.5) * 2.0, (y + 0.5) * 2.0) == centre
            assert m.keep_out[y, x] == (centre or m.squeezed[y, x])
            if m.keep_out[y, x]:  # somewhere in a keep-out cell the fine map says so too
                assert m.vertex_keep_out[4 * y : 4 * y + 4, 4 * x : 4 * x + 4].any()
    for x, y in ((-0.01, 5.0), (5.0, -1.0), (2.0 * w, 5.0), (5.0, 2.0 * h + 3), (math.nan, 1.0)):
        assert m.keep_out_at(x, y)  # off the map


def test_a_footprint_over_the_maps_rim_is_keep_out():
    # the heightfield's outermost vertices sit D / 2 inside the map: a footprint centred less
    # than D / 2 + its radius from the edge hangs over the end of the ground (a rover
    # side-shifted there to pass another one dropped off the map)
    frame, xx, _ = grid(3, 2)  # 6 x 4 m, flat
    m = TraversabilityMap.from_heights(np.zeros(xx.shape), frame, D, LIMITS, crossing=CROSSING)
    assert m.rim == pytest.approx(D / 2 + 0.38)
    assert not m.vertex_keep_out.any()
    for x, y in ((0.6, 2.0), (5.4, 2.0), (3.0, 0.6), (3.0, 3.4), (0.25, 1.0)):
        assert m.keep_out_at(x, y)
    for x, y in ((0.65, 2.0), (5.35, 2.0), (3.0, 0.65), (3.0, 3.35), (1.0, 1.0)):
        assert not m.keep_out_at(x, y)


def test_hazard_5_is_always_keep_out_even_on_flat_ground():
    frame, xx, _ = grid(4, 3)
    hazard = np.ones((3, 4), np.uint8)
    hazard[1, 2] = 5
    hazard[0, 0] = 4
    m = TraversabilityMap.from_heights(
        np.zeros(xx.shape), frame, D, LIMITS, hazard=hazard, crossing=CROSSING
    )
    assert m.keep_out.tolist() == (hazard == 5).tolist()
    for x, y in ((4.1, 2.1), (5.0, 3.0), (5.9, 3.9)):
        assert m.keep_out_at(x, y)
    costs = m.cell_costs()
    assert costs.shape == (12,)
    assert costs[1 * 4 + 2] == math.inf
    assert costs[0] == pytest.approx(1.3)  # level 4 on flat: its time and its risk
    assert costs[1] == pytest.approx(1.0)
    assert m.share_kept_out() == {1: 0.0, 4: 0.0, 5: 1.0}


def test_cost_is_the_crossing_time_along_the_surface_plus_the_risk():
    frame, _, yy = grid(3, 3)
    deg = 12.0
    z = math.tan(math.radians(deg)) * yy
    hazard = np.array([[1, 2, 3], [4, 1, 1], [3, 3, 3]], np.uint8)
    terms = ((1.0, 0.0), (1.1, 0.05), (1.2, 0.1), (1.0, 0.3))  # no two levels alike
    m = TraversabilityMap.from_heights(z, frame, D, LIMITS, hazard=hazard, crossing=terms)
    stretch = 1.0 / math.cos(math.radians(deg))
    want = [terms[lv - 1][0] * stretch + terms[lv - 1][1] for lv in hazard.ravel()]
    assert np.allclose(m.cell_costs(), want)
    steep = RoverLimits(0.38, math.radians(10.0), 1.0, 1.0)  # the 12 deg plane is too steep
    m = TraversabilityMap.from_heights(z, frame, D, steep, hazard=hazard, crossing=CROSSING)
    assert m.keep_out.all() and np.isinf(m.cell_costs()).all()


def test_the_map_is_deterministic():
    terrain = load_map("rugged")
    cfg = HeightfieldConfig.exploration()
    a = TraversabilityMap.from_terrain(terrain, cfg, rover(), CROSSING)
    b = TraversabilityMap.from_terrain(terrain, cfg, rover(), CROSSING)
    for name in ("slope", "step", "roughness", "belly", "vertex_keep_out", "keep_out"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert np.array_equal(a.cell_costs(), b.cell_costs())
    assert a.slope.shape == (400, 400) and a.keep_out.shape == (100, 100)
    # the calibration of docs/physics.md: level 1 clear, level 2 (squeezed cells) and level 3
    # nearly, level 5 all
    share = a.share_kept_out()
    assert share[1] == 0.0 and share[2] < 0.005 and share[3] < 0.05 and 0.05 < share[4] < 0.5
    assert share[5] == 1.0


def test_bad_heights_are_refused():
    frame, xx, _ = grid(2, 2)
    with pytest.raises(ValueError, match="heights"):
        TraversabilityMap.from_heights(np.zeros((7, 8)), frame, D, LIMITS, crossing=CROSSING)
    with pytest.raises(ValueError, match="crossing"):
        TraversabilityMap.from_heights(np.zeros(xx.shape), frame, D, LIMITS, crossing=())
    with pytest.raises(ValueError, match="heights"):
        analyse_heights(np.zeros((2, 5)), D, 1)


def test_the_limits_keep_the_geometry_they_came_from():
    from collections import namedtuple

    model = namedtuple("Model", "supports wheel_radius track belly com")  # hashable: cached
    m = model(
        supports=((0.3, 0.2), (0.3, -0.25), (-0.35, 0.0)),
        wheel_radius=0.12,
        track=0.45,
        belly=((0.1, 0.1, 0.03), (-0.1, -0.1, 0.05)),
        com=(0.0, 0.0, 0.2),
    )
    lim = RoverLimits.from_model(m, D, margin=0.8)
    assert (lim.wheel_radius, lim.track, lim.margin) == (0.12, 0.45, 0.8)
    assert lim.clearance == pytest.approx(0.12 + 0.03)  # the underside's lowest point
    assert lim.belly == pytest.approx(0.8 * 0.15)
    assert lim.footprint_radius == pytest.approx(math.hypot(0.3, -0.25) + 0.12)
    bare = RoverLimits.from_model(m._replace(belly=()), D)
    assert bare.clearance == math.inf  # no chassis box: nothing to ground


def test_every_refusal_names_its_field_and_says_what_it_must_be():
    frame, xx, _ = grid(2, 3)
    flat = np.zeros(xx.shape)

    def refusal(call):
        with pytest.raises(InputError) as e:
            call()
        return e.value.field, e.value.message

    assert refusal(lambda: TraversabilityMap.from_heights(np.zeros((7, 8)), frame, D, LIMITS)) == (
        "heights",
        "expected 12 x 8 vertices (4 per 2 m cell), got (7, 8)",
    )
    # a spacing coarser than a cell: fewer than one vertex per cell
    assert refusal(lambda: TraversabilityMap.from_heights(flat, frame, 4.5, LIMITS))[0] == "heights"
    assert refusal(
        lambda: TraversabilityMap.from_heights(flat, frame, D, LIMITS, np.ones((2, 3)))
    ) == ("hazard", "expected shape (3, 2)")
    assert refusal(
        lambda: TraversabilityMap.from_heights(flat, frame, D, LIMITS, crossing=CROSSING[:3])
    ) == ("crossing", "give (time, risk) ticks for hazard levels 1-4")
    assert refusal(lambda: analyse_heights(np.zeros((2, 5)), D, 1)) == (
        "heights",
        "need a 2-D grid of at least 3 x 3 vertices",
    )
    assert refusal(lambda: analyse_heights(np.zeros(9), D, 1))[0] == "heights"  # not 2-D
    assert analyse_heights(np.zeros((3, 3)), D, 1)["slope"].shape == (3, 3)  # 3 x 3 is enough
    for margin in (0.0, 1.5):
        assert refusal(lambda m=margin: RoverLimits.from_model(rover(), D, margin=m)) == (
            "margin",
            f"must be in (0, 1], got {margin}",
        )
    assert RoverLimits.from_model(rover(), D, margin=1.0).slope == pytest.approx(
        RoverLimits.from_model(rover(), D).static_stability
    )
    # a map of the ground alone has no cell costs
    with pytest.raises(ValueError) as e:
        TraversabilityMap.from_heights(flat, frame, D, LIMITS).cell_costs()
    assert str(e.value) == "this map was built without crossing terms: no cell costs"


def test_the_support_polygon_is_scipys_convex_hull_on_random_supports():
    from scipy.spatial import ConvexHull

    rng = np.random.default_rng(11)
    for _ in range(40):
        pts = [tuple(p) for p in rng.uniform(-1.0, 1.0, (int(rng.integers(3, 12)), 2))]
        hull = support_polygon(pts)
        ref = ConvexHull(np.array(pts)).vertices  # counter-clockwise in 2-D
        want = [pts[i] for i in ref]
        start = want.index(min(want))  # the monotone chain starts at the lowest (x, y)
        assert hull == want[start:] + want[:start]


def _rough(frame, k, seed=0):
    rng = np.random.default_rng(seed)
    return rng.normal(0.0, 0.08, (frame.height * k, frame.width * k))


@pytest.mark.parametrize(
    "cell, footprint, inner",
    [
        (2.0, 0.38, [1, 2]),  # k = 4, n = 1: the vertices whose patch stays in the cell
        (1.5, 0.38, [1]),  # k = 3, n = 1
        (1.0, 0.38, [0, 1]),  # k = 2 = 2n: no vertex has a whole patch inside: all of them
        (2.0, 0.75, [0, 1, 2, 3]),  # k = 4 = 2n (n = 2)
    ],
)
def test_a_cells_figures_are_its_worst_inner_vertex(cell, footprint, inner):
    frame = GridFrame(3, 2, cell)
    k = round(cell / D)
    limits = RoverLimits(footprint, math.radians(20.0), 0.09, 0.08)
    m = TraversabilityMap.from_heights(_rough(frame, k), frame, D, limits, lateral_room=0.0)
    assert m.patch == max(1, math.ceil(footprint / D - 1e-9))
    for name in ("slope", "roughness", "step", "belly"):
        per_vertex = getattr(m, name)
        assert per_vertex.shape == (frame.height * k, frame.width * k)
        cells = per_vertex.reshape(frame.height, k, frame.width, k)
        want = cells[:, inner][:, :, :, inner].max(axis=(1, 3))
        assert np.array_equal(getattr(m, "cell_" + name), want), name


def test_one_vertex_per_cell_is_a_map_too():
    frame = GridFrame(4, 4, D)  # k = 1: the cell is its vertex
    m = TraversabilityMap.from_heights(np.zeros((4, 4)), frame, D, LIMITS, lateral_room=0.0)
    assert m.keep_out.shape == (4, 4) and not m.keep_out.any()


@pytest.mark.parametrize(
    "lateral_room, squeezed", [(0.25, False), (0.5, False), (0.75, True), (1.0, True)]
)
def test_the_lateral_room_is_counted_in_whole_vertices(lateral_room, squeezed):
    # a column of three 4 m cells (8 vertices a side), steps two vertex rows outside the middle
    # cell on both sides: with a 5 x 5 patch they keep out the cell's first and last vertex
    # rows only, two rows from its inner ones, so a squeeze shows with room for 2 vertices
    # (0.75 m and 1 m at 0.5 m) but not for 1 (0.25 m and 0.5 m)
    frame = GridFrame(1, 3, 4.0)
    z = np.zeros((24, 8))
    z[[6, 17], :] = 0.3
    limits = RoverLimits(0.75, math.radians(20.0), 0.05, 0.05)
    m = TraversabilityMap.from_heights(z, frame, D, limits, lateral_room=lateral_room)
    assert m.patch == 2
    assert m.vertex_keep_out[8:16, 0].tolist() == [True] + [False] * 6 + [True]
    assert bool(m.squeezed[1, 0]) is squeezed


# --- limits from the URDF ---------------------------------------------------------------------
def test_the_centre_of_mass_is_the_mass_weighted_link_origins():
    m = rover()
    # rover.urdf: chassis 18 kg at (-0.1206, 0, 0.06), wheels 2 x 1.5 kg on the axle, caster
    # 0.5 kg at (-0.28, 0, -0.05), mill 0.2 kg at (-0.25, 0, 0.41), antenna 0.1 kg at
    # (0.05, 0.10, 0.26)
    x = (18 * -0.1206 + 0.5 * -0.28 + 0.2 * -0.25 + 0.1 * 0.05) / 21.8
    y = 0.1 * 0.10 / 21.8
    z = (18 * 0.06 + 0.5 * -0.05 + 0.2 * 0.41 + 0.1 * 0.26) / 21.8
    assert m.com == pytest.approx((x, y, z), abs=1e-12)


def test_the_centre_of_mass_follows_rotated_joints(tmp_path):
    text = asset_path("urdf", "rover.urdf").read_text()
    text = text.replace(
        '<origin xyz="0.05 0.10 0.40"/>',
        '<origin xyz="0.05 0.10 0.40" rpy="0 0 1.5707963267948966"/>',
    ).replace(
        '<origin xyz="0 0 -0.14"/>\n      <mass value="0.1"/>',
        '<origin xyz="0.2 0 -0.14"/>\n      <mass value="0.1"/>',
    )
    path = tmp_path / "turned.urdf"
    path.write_text(text)
    a, b = rover().com, read_rover_urdf(path).com
    # the antenna's inertial origin (0.2, 0, 0) turned 90 deg about z: + 0.2 m along y
    assert b[0] == pytest.approx(a[0], abs=1e-12)
    assert b[1] - a[1] == pytest.approx(0.1 * 0.2 / 21.8, abs=1e-12)
    assert b[2] == pytest.approx(a[2], abs=1e-12)


def test_the_shipped_rover_is_equally_stable_every_way():
    m = rover()
    edges = tip_angles(m)
    cx, _, cz = m.com
    height = cz + m.wheel_radius  # above the ground, one wheel radius below the base frame
    by_dir = {tuple(round(c, 6) for c in e.direction): e for e in edges}
    front = by_dir[(0.0, 1.0)]  # the axle, right to left wheel: the rover's inside behind it
    assert front.angle == pytest.approx(math.atan(-cx / height), abs=1e-9)
    # the centre of mass at the support triangle's incentre: ~35 deg over every edge (with the
    # chassis' mass centred in its box it was 26 deg nose-down, 40 sideways)
    assert math.degrees(front.angle) == pytest.approx(35.2, abs=0.1)
    sides = [e for e in edges if e is not front]
    assert len(sides) == 2 and all(34.5 < math.degrees(e.angle) < 35.5 for e in sides)
    assert Stability(m).static_angle == min(e.angle for e in edges)
    # nose up the centre of mass reaches the caster: its two edges reach 0 together
    pitch = math.atan((cx + 0.28) / height)
    assert math.degrees(pitch) == pytest.approx(48.2, abs=0.3)
    up = stability_margins(m, quat((0.0, 1.0, 0.0), -pitch))
    for e, margin in zip(edges, up, strict=True):
        assert (abs(margin) < 0.01) if e is not front else margin > 1.0


def test_limits_follow_from_the_urdf():
    m = rover()
    lim = RoverLimits.from_model(m, D)
    assert lim.footprint_radius == pytest.approx(footprint_radius(m.supports, m.wheel_radius))
    assert lim.clearance == pytest.approx(0.10)  # wheel radius + the underside at axle height
    assert lim.belly == pytest.approx(MARGIN * 0.10)
    assert lim.slope == pytest.approx(MARGIN * lim.static_stability)
    assert math.degrees(lim.slope) == pytest.approx(23.3, abs=0.1)
    assert lim.step == pytest.approx(D * math.tan(lim.slope))
    fine = RoverLimits.from_model(m, 0.1)  # vertices closer than a wheel: the wheel's step
    assert fine.step == pytest.approx(MARGIN * m.wheel_radius)
    with pytest.raises(ValueError, match="margin"):
        RoverLimits.from_model(m, D, margin=0.0)


# --- stability margins ------------------------------------------------------------------------
def square_rover(a: float = 0.3, com_z: float = 0.2, r: float = 0.1):
    supports = ((a, a), (-a, a), (-a, -a), (a, -a))
    return SimpleNamespace(supports=supports, wheel_radius=r, com=(0.0, 0.0, com_z))


def test_the_support_polygon_is_the_convex_hull_counter_clockwise():
    # an irregular pentagon (no symmetry to hide a swapped coordinate), with points inside,
    # a point on an edge and a duplicate: the hull's corners only, from the lowest x round
    corners = [(0.0, 0.0), (2.0, 0.5), (3.0, 2.0), (1.0, 3.0), (-1.0, 1.5)]
    extra = [(1.0, 1.0), (1.5, 1.7), (1.0, 0.25), (2.0, 0.5)]  # inside, inside, on an edge, twice
    hull = support_polygon(extra + corners[::-1])
    assert hull == [(-1.0, 1.5), (0.0, 0.0), (2.0, 0.5), (3.0, 2.0), (1.0, 3.0)]
    area = sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(hull, hull[1:] + hull[:1], strict=True))
    assert area > 0  # counter-clockwise
    with pytest.raises(InputError) as e:
        support_polygon([(0.0, 0.0), (0.0, 0.0), (1.0, 1.0)])  # two distinct points
    assert e.value.field == "urdf" and "3 or more ground supports, got 2" in e.value.message
    with pytest.raises(InputError) as e:
        support_polygon([(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)])
    assert (e.value.field, e.value.message) == (
        "urdf",
        "the ground supports are collinear: no support polygon",
    )


def test_tip_angles_of_a_square_by_hand():
    m = square_rover()
    st = Stability(m)
    assert len(st.edges) == 4
    hull = support_polygon(m.supports)
    assert [(e.start, e.end) for e in st.edges] == list(zip(hull, hull[1:] + hull[:1], strict=True))
    for e in st.edges:
        assert e.angle == pytest.approx(math.atan(0.3 / 0.3), abs=1e-12)  # 45 deg
    assert support_polygon(m.supports) == [(-0.3, -0.3), (0.3, -0.3), (0.3, 0.3), (-0.3, 0.3)]
    # an off-centre centre of mass: 0.1 m forward, 0.4 m above the ground
    m = SimpleNamespace(supports=m.supports, wheel_radius=0.1, com=(0.1, 0.0, 0.3))
    angles = {tuple(round(c) for c in e.direction): e.angle for e in Stability(m).edges}
    assert angles[(0, 1)] == pytest.approx(math.atan(0.2 / 0.4))  # front edge, x = 0.3
    assert angles[(0, -1)] == pytest.approx(math.atan(0.4 / 0.4))  # rear edge, x = -0.3
    assert angles[(1, 0)] == pytest.approx(math.atan(0.3 / 0.4))  # sides
    assert angles[(-1, 0)] == pytest.approx(math.atan(0.3 / 0.4))


@pytest.mark.parametrize("model", [square_rover(), rover()], ids=["square", "rover.urdf"])
def test_margins_flat_and_tilted_about_an_edge(model):
    st = Stability(model)
    static = [e.angle for e in st.edges]
    assert st.margins_quat((0.0, 0.0, 0.0, 1.0)) == pytest.approx(static, abs=1e-12)
    # yaw changes nothing; gravity's length neither
    assert st.margins_quat(quat((0, 0, 1), 1.1)) == pytest.approx(static, abs=1e-12)
    assert st.margins(0.0, 0.0, -3.711) == pytest.approx(static, abs=1e-12)
    for k, e in enumerate(st.edges):
        for theta in (0.1, 0.3, e.angle + 0.05):
            q = quat((*e.direction, 0.0), theta)  # rolls the rover towards edge k
            got = st.margins_quat(q)
            assert got[k] == pytest.approx(static[k] - theta, abs=1e-12)
            assert st.min_margin(q) == pytest.approx(min(got))
            back = st.margins_quat(quat((*e.direction, 0.0), -theta))
            assert back[k] == pytest.approx(static[k] + theta, abs=1e-12)
        q = quat((*e.direction, 0.0), e.angle + 0.05)
        assert st.margins_quat(q)[k] < 0  # over that edge


def test_stability_margins_is_cached_per_model():
    m = rover()
    q = quat((1.0, 0.0, 0.0), 0.2)
    assert stability_margins(m, q) == Stability(m).margins_quat(q)
    assert tip_angles(m) is tip_angles(m)


def _band(rows_blocked: tuple[int, ...], k: int = 4) -> np.ndarray:
    """One cell of k x k vertices with the given vertex rows keep-out (the rest free)."""
    v = np.zeros((k, k), dtype=bool)
    v[list(rows_blocked), :] = True
    return v


def test_a_cell_with_keep_out_ground_on_both_sides_of_its_centre_is_squeezed():
    # walls in the outer rows on both sides (south and north): a band one rover wide
    assert squeezed_cells(_band((0, 3)), k=4, n=1, room=1)[0, 0]
    assert squeezed_cells(_band((0, 3)).T, k=4, n=1, room=1)[0, 0]  # west and east
    # a wall on one side only leaves room to drive; no room asked: never squeezed
    assert not squeezed_cells(_band((0,)), k=4, n=1, room=1)[0, 0]
    assert not squeezed_cells(_band((3,)), k=4, n=1, room=1)[0, 0]
    assert not squeezed_cells(_band((0, 3)), k=4, n=1, room=0)[0, 0]
    # walls only at the cell's corners (outside the inner columns) do not squeeze it
    corners = np.zeros((4, 4), dtype=bool)
    corners[[0, 0, 3, 3], [0, 3, 0, 3]] = True
    assert not squeezed_cells(corners, k=4, n=1, room=1)[0, 0]
    # cells of 2 x 2 vertices have no ground outside their inner ones
    assert not squeezed_cells(np.ones((2, 2), dtype=bool), k=2, n=1, room=1).any()


def test_squeezed_cells_are_keep_out_on_the_canonical_map_and_the_rule_can_be_turned_off():
    terrain = load_map("rugged")
    hf = HeightfieldConfig.exploration()
    m = TraversabilityMap.from_terrain(terrain, hf, rover(), CROSSING)
    assert m.squeezed.any() and (m.keep_out[m.squeezed]).all()
    assert not m.squeezed[terrain.hazard >= 5].any()  # level 5 is keep-out by rule anyway
    # the level-4 corridor between level-5 blocks where the redesigned rovers stranded
    assert m.squeezed[31, 9] and not m.keep_out[31, 10]
    built = build_heightfield(terrain, hf)
    off = TraversabilityMap.from_heights(
        built.heights, built.frame, built.spacing, m.limits, terrain.hazard, CROSSING, 0.0
    )
    assert not off.squeezed.any()
    assert (off.keep_out | m.squeezed == m.keep_out).all()


def test_the_docs_share_table_is_the_maps():
    from pathlib import Path

    from marsbullet.core.docblocks import block
    from marsbullet.terrain.traversability_figure import DOCS_WHO, shares_markdown

    docs = Path(__file__).resolve().parents[2] / "docs" / "physics.md"
    table = shares_markdown(load_map("rugged"), rover(), HeightfieldConfig.exploration())
    assert block(docs.read_text(encoding="utf-8"), DOCS_WHO) == table
