"""Fidelity "adaptive": kinematic driving on benign ground, full physics elsewhere."""

import dataclasses
import itertools
import math

import numpy as np
import pytest
from physics_maps import hand_map

from marsbullet.bodies.physics import DRIVING, PhysicsConfig, PhysicsWorld
from marsbullet.bodies.physics.frames import tilt_of, yaw_of
from marsbullet.bodies.physics.kinematic import (
    BenignGround,
    _quat_from_axes,
    advance,
    belly_clearance,
    fit_ground_plane,
    footprint_radius,
    terrain_pose,
)
from marsbullet.bodies.physics.trials import straight_drive, turn_on_the_spot
from marsbullet.core.errors import InputError

ADAPTIVE = PhysicsConfig(fidelity="adaptive")
SUPPORTS = ((0.0, 0.225), (0.0, -0.225), (-0.28, 0.0))


def plane(a, b, c):
    return lambda x, y: a + b * x + c * y


def test_ground_plane_fit_is_exact_through_three_supports_and_least_squares_through_four():
    assert fit_ground_plane(plane(1.0, 0.1, -0.2), [(0, 0), (1, 0), (0, 1)]) == pytest.approx(
        (1.0, 0.1, -0.2)
    )
    a, b, c = fit_ground_plane(plane(0.5, 0.3, 0.0), [(0, 0), (1, 0), (0, 1), (1, 1)])
    assert (a, b, c) == pytest.approx((0.5, 0.3, 0.0))


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5])
def test_terrain_pose_on_a_tilted_plane(yaw):
    b, c = 0.10, -0.05  # rise over run along x and y
    z, q, tilt, slope = terrain_pose(plane(2.0, b, c), SUPPORTS, 3.0, 4.0, yaw, 0.1)
    assert yaw_of(q) == pytest.approx(yaw)
    assert tilt == pytest.approx(math.acos(1 / math.sqrt(1 + b * b + c * c)))
    assert tilt_of(q) == pytest.approx(tilt)
    assert slope == pytest.approx(b * math.cos(yaw) + c * math.sin(yaw))
    # the axle centre is one wheel radius above the plane, along its normal
    n = np.array([-b, -c, 1.0]) / math.sqrt(1 + b * b + c * c)
    ground = np.array([3.0, 4.0, z]) - 0.1 * n
    assert ground[2] == pytest.approx(2.0 + b * ground[0] + c * ground[1])


def test_the_kinematic_step_is_diff_drive_kinematics_on_the_surface():
    # straight, level: the run is v dt along the heading
    assert advance(1.0, 2.0, 0.5, 0.2, 0.0, 0.1, 0.0) == pytest.approx(
        (1.0 + 0.02 * math.cos(0.5), 2.0 + 0.02 * math.sin(0.5), 0.5), abs=1e-15
    )
    # on the spot: the heading turns by w dt, the position stays
    assert advance(1.0, 2.0, 0.5, 0.0, 0.3, 0.1, 0.2) == pytest.approx((1.0, 2.0, 0.53), abs=1e-15)
    # an arc: the chord is taken along the mid-period heading (second order in w dt)
    x, y, yaw = advance(0.0, 0.0, 0.0, 0.2, 0.4, 0.1, 0.0)
    assert math.atan2(y, x) == pytest.approx(0.02, abs=1e-12) and yaw == pytest.approx(0.04)
    assert math.hypot(x, y) == pytest.approx(0.02, abs=1e-15)
    # a slope of 3/4 along the heading: v is along the surface, the horizontal run is 4/5 of it
    x, y, _ = advance(0.0, 0.0, math.pi / 2, 0.2, 0.0, 0.1, 0.75)
    assert (x, y) == pytest.approx((0.0, 0.016), abs=1e-15)
    # the heading stays in (-pi, pi]
    assert advance(0.0, 0.0, 3.1, 0.0, 1.0, 0.1, 0.0)[2] == pytest.approx(3.2 - 2 * math.pi)


def test_the_quaternion_of_body_axes_is_scipys_for_every_branch():
    import scipy.spatial.transform as tf

    # random attitudes and half turns about each axis and near it: the trace branch and the
    # three largest-diagonal branches of the conversion
    turns = [tf.Rotation.random(random_state=k) for k in range(20)]
    for axis in ((1, 0, 0), (0, 1, 0), (0, 0, 1), (0.3, 0.1, 1.0), (1.0, 0.4, 0.2), (0.2, 1, 0.5)):
        v = np.array(axis, dtype=float)
        turns.append(tf.Rotation.from_rotvec(0.97 * math.pi * v / np.linalg.norm(v)))
    for r in turns:
        m = r.as_matrix()
        q = _quat_from_axes(tuple(m[:, 0]), tuple(m[:, 1]), tuple(m[:, 2]))
        assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12)
        assert np.allclose(tf.Rotation.from_quat(q).as_matrix(), m, atol=1e-12)


def test_the_supports_are_placed_on_the_heading_and_the_plane_fitted_through_them():
    supports = ((0.3, 0.25), (0.2, -0.3), (-0.35, 0.05), (-0.1, 0.4))  # no symmetry

    def ground(x, y):
        return 0.05 * x * x + 0.2 * y - 0.03 * x * y  # curved: where the supports sit matters

    x, y, yaw, r = 1.3, -0.7, 0.8, 0.1
    z, _, _, slope = terrain_pose(ground, supports, x, y, yaw, r)
    cy, sy = math.cos(yaw), math.sin(yaw)
    pts = np.array([(x + px * cy - py * sy, y + px * sy + py * cy) for px, py in supports])
    a, b, c = np.linalg.lstsq(
        np.column_stack([np.ones(4), pts]), [ground(*p) for p in pts], rcond=None
    )[0]
    assert slope == pytest.approx(b * cy + c * sy, abs=1e-12)
    n = np.array([-b, -c, 1.0]) / math.sqrt(1 + b * b + c * c)
    foot = np.array([x, y, z]) - r * n  # one wheel radius back along the normal: on the plane
    assert foot[2] == pytest.approx(a + b * foot[0] + c * foot[1], abs=1e-12)


def test_a_footprint_holds_the_farthest_support_and_collinear_supports_give_a_level_plane():
    assert footprint_radius([(0.1, 0.5), (-0.2, 0.1)], 0.1) == pytest.approx(
        math.hypot(0.1, 0.5) + 0.1
    )
    # supports on one line carry no attitude across it: level at their mean height
    line = [(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)]
    assert fit_ground_plane(plane(0.5, 0.2, 0.1), line) == pytest.approx((0.5 + 0.3, 0.0, 0.0))


def test_belly_clearance_sees_a_rock_under_the_chassis():
    belly = ((-0.33, -0.15, 0.0), (0.17, 0.15, 0.0), (-0.08, 0.0, 0.0))
    flat = plane(0.0, 0.0, 0.0)
    z, q, *_ = terrain_pose(flat, SUPPORTS, 1.0, 1.0, 0.0, 0.1)
    assert belly_clearance(flat, belly, 1.0, 1.0, z, q) == pytest.approx(0.1)

    def rock(x, y):
        return 0.08 if abs(x - 0.92) < 0.05 and abs(y - 1.0) < 0.05 else 0.0

    assert belly_clearance(rock, belly, 1.0, 1.0, z, q) == pytest.approx(0.02)


def test_benign_ground_keeps_a_footprint_margin_from_rough_cells_and_the_map_edge():
    hazard = np.ones((6, 6), np.uint8)
    hazard[2, 4] = 2
    ground = BenignGround(hazard, cell_size=2.0, level=1, radius=0.9)
    assert ground.clear(3.0, 3.0)  # middle of cell (1, 1)
    assert not ground.clear(7.5, 5.0)  # 0.5 m from the level-2 cell (4, 2)
    assert not ground.clear(0.5, 5.0)  # the footprint would leave the map
    assert BenignGround(hazard, 2.0, level=2, radius=0.9).clear(7.5, 5.0)


def test_belly_clearance_reads_each_point_where_it_is_on_a_tilted_chassis():
    # a lone point off the axes, the chassis yawed, pitched and raised: the gap is the point's
    # world height (rotated, z included) over the ground under its own world (x, y)
    import scipy.spatial.transform as tf

    q = tuple(tf.Rotation.from_euler("zyx", [0.6, 0.2, -0.1]).as_quat())  # (x, y, z, w)
    point = (0.3, -0.2, -0.05)
    ground = plane(0.1, 0.05, -0.08)
    wx, wy, wz = tf.Rotation.from_quat(q).apply(point) + np.array([2.0, 3.0, 0.6])
    got = belly_clearance(ground, [point], 2.0, 3.0, 0.6, q)
    assert got == pytest.approx(wz - ground(wx, wy), abs=1e-12)
    # the lowest of several points; a rover without a chassis box has no belly to touch
    two = [point, (-0.3, 0.2, 0.02)]
    gaps = [belly_clearance(ground, [p], 2.0, 3.0, 0.6, q) for p in two]
    assert belly_clearance(ground, two, 2.0, 3.0, 0.6, q) == min(gaps) != max(gaps)
    assert belly_clearance(ground, [], 2.0, 3.0, 0.6, q) == math.inf


def test_benign_ground_reaches_the_map_edge_but_not_past_it():
    hazard = np.ones((4, 5), np.uint8)
    ground = BenignGround(hazard, cell_size=1.0, level=1, radius=0.4)
    # footprints touching the first and last row and column are on the map
    for x, y in ((0.45, 2.0), (4.55, 2.0), (2.0, 0.45), (2.0, 3.55), (0.45, 0.45), (4.55, 3.55)):
        assert ground.clear(x, y), (x, y)
    # a footprint reaching past any one edge is not
    for x, y in ((0.35, 2.0), (4.65, 2.0), (2.0, 0.35), (2.0, 3.65)):
        assert not ground.clear(x, y), (x, y)
    # every cell the footprint's bounding box touches counts, in both axes
    hazard[1, 2] = 2  # cell (2, 1)
    for x, y in ((2.5, 2.3), (2.5, 0.7), (1.7, 1.5), (3.3, 1.5)):
        assert not BenignGround(hazard, 1.0, 1, 0.4).clear(x, y), (x, y)
    assert BenignGround(hazard, 1.0, 1, 0.4).clear(2.5, 2.5)


def test_fidelity_is_checked():
    with pytest.raises(InputError, match="fidelity"):
        PhysicsConfig(fidelity="fast")
    with pytest.raises(InputError, match="kinematic_level"):
        PhysicsConfig(kinematic_level=5)


def drive_across(hazard, config, start=(2, 4), goal=(17, 4)):
    with PhysicsWorld(hand_map(hazard), config, seed=1) as world:
        rover = world.add_rover(start)
        world.settle(1.0)
        rover.follow(world.cells_to_world([goal]))
        modes = []
        while rover.status == DRIVING and world.time < 150:
            world.step()
            modes.append((rover.kinematic, round(rover.pose.x, 3)))
        return rover, modes, world.time


def test_a_lone_rover_on_open_ground_drives_kinematically_and_arrives_where_physics_does():
    hazard = np.ones((9, 20), np.uint8)
    kin, _, t_kin = drive_across(hazard, ADAPTIVE)
    full, _, t_full = drive_across(hazard, PhysicsConfig())
    assert kin.status == full.status == "arrived"
    assert kin.kinematic_time > 0.8 * (kin.full_drive_time + kin.kinematic_time)
    assert full.kinematic_time == 0.0
    assert math.dist(kin.pose.xy, full.pose.xy) < 0.1
    assert t_kin == pytest.approx(t_full, rel=0.03)


def test_rough_ground_hands_over_to_full_physics_and_back_without_a_jump():
    hazard = np.ones((9, 20), np.uint8)
    hazard[:, 9:11] = 4  # a band of level-4 ground across the lane
    rover, modes, _ = drive_across(hazard, ADAPTIVE)
    assert rover.status == "arrived"
    kinds = [k for k, _ in modes]
    switches = sum(a != b for a, b in itertools.pairwise(kinds))
    assert kinds[0] is True and switches >= 2  # kinematic, full over the band, kinematic again
    on_band = [k for k, x in modes if 9.0 <= x <= 11.0]  # 1 m cells
    assert on_band and not any(on_band)
    steps = np.diff([x for _, x in modes])
    assert steps.max() < 0.2 * 0.1 * 1.5  # never more than cruise speed allows in a period


GAP_RULE = PhysicsConfig(fidelity="adaptive", near_rule="gap")


def test_another_rover_within_the_gap_keeps_both_on_full_physics():
    hazard = np.ones((9, 20), np.uint8)
    with PhysicsWorld(hand_map(hazard), GAP_RULE, seed=1) as world:
        a, b = world.add_rover((2, 3)), world.add_rover((2, 4))  # 1 m apart, side by side
        world.settle(1.0)
        for r in (a, b):
            y = r.pose.y
            r.follow([(30.0, y)])
        world.run(20.0)
        assert a.kinematic_time == b.kinematic_time == 0.0
        assert a.distance > 3.0 and b.distance > 3.0


def test_swept_footprints_let_parallel_rovers_drive_kinematically_but_not_closing_ones():
    hazard = np.ones((9, 20), np.uint8)
    with PhysicsWorld(hand_map(hazard), ADAPTIVE, seed=1) as world:
        a, b = world.add_rover((2, 3)), world.add_rover((2, 4))  # 1 m apart: cannot touch
        world.settle(1.0)
        for r in (a, b):
            r.follow([(15.0, r.pose.y)])
        world.run(20.0)
        assert a.kinematic_time > 10.0 and b.kinematic_time > 10.0
    with PhysicsWorld(hand_map(hazard), ADAPTIVE, seed=1) as world:
        a, b = world.add_rover((3, 4)), world.add_rover((16, 4), yaw=math.pi)  # head-on
        world.settle(1.0)
        a.follow([(18.0, 4.5)])
        b.follow([(1.0, 4.5)])
        reach = 2 * a.reach + 0.05  # footprints this close could touch within a period
        closest, kinematic_seen = math.inf, False
        for _ in range(600):
            world.step()
            d = math.dist(a.pose.xy, b.pose.xy)
            closest = min(closest, d)
            kinematic_seen |= a.kinematic or b.kinematic
            if d < reach:
                assert not (a.kinematic or b.kinematic), d
        assert kinematic_seen and closest < reach  # both modes were exercised


def test_adaptive_worlds_are_deterministic():
    hazard = np.ones((9, 20), np.uint8)
    hazard[:, 9:11] = 3
    first = drive_across(hazard, ADAPTIVE)[1]
    assert drive_across(hazard, ADAPTIVE)[1] == first


def test_the_closed_form_guards_hold_on_the_default_physics():
    assert abs(straight_drive(ADAPTIVE)) < 2.0  # percent of v*T, kinematic on flat ground
    assert abs(straight_drive(PhysicsConfig())) < 2.0  # and simulated in full
    # degrees: kinematic on flat ground with kinematic manoeuvres, simulated in full without
    assert abs(turn_on_the_spot(dataclasses.replace(ADAPTIVE, kinematic_manoeuvres=True))) < 0.1
    assert abs(turn_on_the_spot(ADAPTIVE)) < 2
    # 10 solver iterations (the old default) turn 5 % short of the command
    assert turn_on_the_spot(PhysicsConfig(solver_iterations=10)) < -3.0


def test_a_parked_rover_freezes_costs_no_physics_and_wakes_exactly_where_it_stood():
    hazard = np.ones((9, 20), np.uint8)
    with PhysicsWorld(hand_map(hazard), ADAPTIVE, seed=1) as world:
        rover = world.add_rover((3, 4))
        world.settle(3.0)  # at rest on its wheels: frozen
        assert rover.frozen and rover.mode == "frozen"
        stood = rover.pose
        periods = world.cost.physics_periods
        world.run(30.0)
        assert world.cost.physics_periods == periods  # nothing in the contact world: no steps
        assert rover.pose == stood
        rover.follow([(12.0, stood.y)])
        world.step()
        assert not rover.frozen and rover.pose.xy == pytest.approx(stood.xy, abs=0.03)
        world.run(60.0, until=lambda w: rover.status != DRIVING)
        assert rover.status == "arrived" and rover.pose.x == pytest.approx(12.0, abs=0.25)


def test_a_frozen_rover_rejoins_physics_before_a_moving_one_can_touch_it():
    hazard = np.ones((9, 20), np.uint8)
    with PhysicsWorld(hand_map(hazard), ADAPTIVE, seed=1) as world:
        parked, mover = world.add_rover((12, 4)), world.add_rover((3, 4))
        world.settle(3.0)
        assert parked.frozen and mover.frozen
        mover.follow([(18.0, 4.5)])  # straight through the parked rover's cell
        reach = 2 * parked.reach + 0.05
        met = False
        for _ in range(700):
            world.step()
            close = math.dist(parked.pose.xy, mover.pose.xy) < reach
            met |= close
            if close and mover.status == DRIVING:  # two standing rovers may both freeze
                assert not parked.frozen
                assert not mover.kinematic
        assert met  # they met in the contact world: the mover never drove through it
        assert mover.pose.x < parked.pose.x + 0.3


def test_hand_backs_to_full_physics_carry_the_kinematic_velocity():
    hazard = np.ones((9, 20), np.uint8)
    hazard[:, 9:11] = 4
    with PhysicsWorld(hand_map(hazard), ADAPTIVE, seed=1) as world:
        rover = world.add_rover((2, 4))
        world.settle(1.0)
        rover.follow(world.cells_to_world([(17, 4)]))
        jumps = []
        was = rover.kinematic
        while rover.status == DRIVING and world.time < 150:
            before = rover.pose
            world.step()
            if was and not rover.kinematic and rover.status == DRIVING:
                lin, _ = world.client.getBaseVelocity(rover.body)
                jumps.append((math.hypot(lin[0], lin[1]), rover.drive.v))
                # the pose moves on from the kinematic one by one period's driving at most
                assert math.dist(before.xy, rover.pose.xy) < 1.5 * 0.2 * 0.1
            was = rover.kinematic
        assert jumps  # the level-4 band forced a hand-back
        for speed, commanded in jumps:
            assert speed == pytest.approx(commanded, abs=0.03)


def test_mill_samples_on_the_kinematic_path_match_full_physics():
    # a 20 Hz mill samples twice per control period: on a kinematic rover the mid-period
    # sample is taken on the kinematic step (interpolated), where full physics reads the body
    from marsbullet.bodies.physics import MillSpec
    from marsbullet.fields import DustDevil, make_field

    field = make_field("physical", [DustDevil(x=12.0, y=6.0, strength=2000.0)])
    mill = MillSpec(noise=0.0, offset_max=0.0)
    hazard = np.ones((9, 20), np.uint8)

    def readings(config):
        with PhysicsWorld(hand_map(hazard), config, seed=2, field=field) as world:
            rover = world.add_rover((2, 4), mill=mill)
            world.settle(1.0)
            rover.follow([(17.0, 4.5)])
            world.run(120.0, until=lambda w: rover.status != DRIVING)
            assert rover.status == "arrived"
            return rover.mill.readings, rover.kinematic_time

    full, _ = readings(PhysicsConfig())
    kin, kinematic_time = readings(ADAPTIVE)
    assert kinematic_time > 30.0
    by_time = {round(r.t, 3): r for r in full}
    pairs = [(r, by_time[round(r.t, 3)]) for r in kin if round(r.t, 3) in by_time]
    assert len(pairs) > 0.9 * len(kin) > 500
    # the kinematic rover runs ~1 % ahead of the slipping one: compare where they were
    gaps = [math.dist((a.x, a.y), (b.x, b.y)) for a, b in pairs]
    assert max(gaps) < 0.2
    values = np.array([[a.value, b.value] for a, b in pairs])
    assert np.corrcoef(values.T)[0, 1] > 0.999
    # mid-period samples lie between the period's end samples (interpolated, not held)
    xs = [r.x for r in kin]
    assert all(a < b for a, b in itertools.pairwise(xs[len(xs) // 4 : len(xs) // 2]))


def test_kinematic_driving_on_a_slope_keeps_the_commanded_speed_along_the_surface():
    hazard = np.ones((9, 30), np.uint8)
    ramp = np.tile(np.linspace(0.0, 10.0, 30), (9, 1))
    with PhysicsWorld(hand_map(hazard, ramp), ADAPTIVE, seed=1) as world:
        h = world.heightfield.height_xy
        slope = (h(20.0, 4.5) - h(10.0, 4.5)) / 10.0
        assert slope > 0.1, slope  # steep enough that the correction is 0.5 % or more
        rover = world.add_rover((3, 4))
        world.settle(1.0)
        rover.follow([(28.0, 4.5)])
        world.run(6.0)
        assert rover.kinematic and rover.drive.v == pytest.approx(0.2)
        x0 = rover.pose.x
        world.run(20.0)
        assert rover.kinematic
        run = rover.pose.x - x0  # metres over the ground's plan
        assert run * math.sqrt(1.0 + slope * slope) == pytest.approx(0.2 * 20.0, rel=2e-3)
