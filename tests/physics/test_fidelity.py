"""Fidelity "adaptive": kinematic driving on benign ground, full physics elsewhere."""

import itertools
import math

import numpy as np
import pytest
from physics_maps import hand_map

from marsbullet.bodies.physics import DRIVING, PhysicsConfig, PhysicsWorld
from marsbullet.bodies.physics.frames import tilt_of, yaw_of
from marsbullet.bodies.physics.kinematic import (
    BenignGround,
    belly_clearance,
    fit_ground_plane,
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


def test_another_rover_nearby_keeps_both_on_full_physics():
    hazard = np.ones((9, 20), np.uint8)
    with PhysicsWorld(hand_map(hazard), ADAPTIVE, seed=1) as world:
        a, b = world.add_rover((2, 3)), world.add_rover((2, 4))  # 2 m apart, side by side
        world.settle(1.0)
        for r in (a, b):
            y = r.pose.y
            r.follow([(30.0, y)])
        world.run(20.0)
        assert a.kinematic_time == b.kinematic_time == 0.0
        assert a.distance > 3.0 and b.distance > 3.0


def test_adaptive_worlds_are_deterministic():
    hazard = np.ones((9, 20), np.uint8)
    hazard[:, 9:11] = 3
    first = drive_across(hazard, ADAPTIVE)[1]
    assert drive_across(hazard, ADAPTIVE)[1] == first


def test_the_closed_form_guards_hold_on_the_default_physics():
    assert abs(straight_drive(ADAPTIVE)) < 2.0  # percent of v*T, kinematic on flat ground
    assert abs(straight_drive(PhysicsConfig())) < 2.0  # and simulated in full
    assert abs(turn_on_the_spot(ADAPTIVE)) < 2.0  # degrees; a manual turn is always simulated
    # 10 solver iterations (the old default) turn 5 % short of the command
    assert turn_on_the_spot(PhysicsConfig(solver_iterations=10)) < -3.0
