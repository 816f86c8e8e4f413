"""Closed-form driving checks, watchdogs, spawn, URDF loading and bad input."""

import math
from pathlib import Path

import numpy as np
import pybullet
import pytest
from physics_maps import hand_map

from marsbullet.bodies.physics import (
    ARRIVED,
    IDLE,
    STUCK,
    TIPPED,
    DriveLimits,
    PhysicsConfig,
    PhysicsWorld,
    read_rover_urdf,
)
from marsbullet.bodies.physics.trials import hazard_trials
from marsbullet.core.assets import assets_root
from marsbullet.core.errors import InputError

FLAT = hand_map(np.ones((20, 30)))
URDFS = sorted((assets_root() / "urdf").glob("*.urdf"))
ROVER_URDFS = [p for p in URDFS if "base_station" not in p.name]


def settled_world(urdf=None, cell=(5, 10), terrain=FLAT, **kw):
    world = PhysicsWorld(terrain, **kw)
    rover = world.add_rover(cell, urdf=urdf)
    world.settle(1.0)
    return world, rover


def test_urdf_geometry_read_from_file():
    m = read_rover_urdf(assets_root() / "urdf" / "rover.urdf")
    assert m.wheel_radius == pytest.approx(0.10) and m.track == pytest.approx(0.45)
    assert 20 <= m.mass <= 30 and m.left == ("left_wheel_joint",)
    assert m.antenna_offset[2] + m.wheel_radius == pytest.approx(0.5)  # 0.5 m above ground
    m4 = read_rover_urdf(assets_root() / "urdf" / "rover4.urdf")
    assert len(m4.left) == len(m4.right) == 2 and 20 <= m4.mass <= 30


@pytest.mark.parametrize("urdf", ROVER_URDFS, ids=lambda p: p.name)
def test_every_rover_urdf_loads_settles_upright_and_steps_quietly(urdf, capfd):
    world, rover = settled_world(urdf)
    with world:
        world.settle(2.0)
        assert rover.pose.tilt < math.radians(2)
        assert rover.pose.z == pytest.approx(rover.model.wheel_radius, abs=0.01)  # on the ground
        rover.command(0.15, 0.2)
        world.run(3.0)
        assert rover.distance > 0.3 and rover.pose.tilt < math.radians(5)
    out = capfd.readouterr()
    text = (out.out + out.err).lower()
    assert "warning" not in text and "error" not in text and "argv" not in out.out


def test_base_station_loads_fixed_with_antenna_and_talks(capfd):
    from marsbullet.bodies.physics import LONG_RANGE

    with PhysicsWorld(FLAT) as world:
        base = world.add_station((15, 10))
        rover = world.add_rover((5, 10))
        world.run(1.0)
        x, y, z = base.antenna_position()
        assert (x, y) == pytest.approx((15.8, 10.8)) and z == pytest.approx(1.0, abs=1e-3)
        assert world.link_up(rover, base, LONG_RANGE) and world.link_up(base, rover, LONG_RANGE)
        rover.follow([(14.0, 10.5)])  # drives up to the lander and stops in front of it
        world.run(70.0, until=lambda w: rover.status != "driving")
        assert rover.status == ARRIVED
    out = capfd.readouterr()
    assert "warning" not in (out.out + out.err).lower() and out.out == ""


def test_straight_drive_covers_v_times_t():
    """At v for T s (after the acceleration ramp) the rover covers v*T - v^2/(2a) within 2 %."""
    v, duration = 0.2, 10.0
    world, rover = settled_world()
    with world:
        start = rover.pose
        rover.command(v, 0.0)
        world.run(duration)
        a = rover.limits.max_accel
        expected = v * duration - v * v / (2 * a)
        dx, dy = rover.pose.x - start.x, rover.pose.y - start.y
        assert math.hypot(dx, dy) == pytest.approx(expected, rel=0.02)
        assert abs(dy) < 0.1  # straight: < 5 cm per metre of drift sideways
        assert abs(rover.pose.yaw - start.yaw) < math.radians(3)


def test_turn_in_place_returns_to_the_same_spot():
    """One commanded revolution about the axle centre: the rover ends where it started.

    The caster's drag makes the wheels slip a little, so the body turns 90-100 % of the
    commanded angle; the position is what must come back (within 5 cm: the caster carries
    more of the weight since the centre of mass sits at the support triangle's incentre, and
    drags the axle centre ~4 cm round a revolution; it was ~2 cm)."""
    w_cmd = 0.5
    world, rover = settled_world()
    with world:
        start = rover.pose
        turned, last = 0.0, start.yaw
        rover.command(0.0, w_cmd)
        for _ in range(round(2 * math.pi / w_cmd / world.config.control_period)):
            world.step()
            turned += (rover.pose.yaw - last + math.pi) % (2 * math.pi) - math.pi
            last = rover.pose.yaw
        rover.stop()
        world.run(1.0)
        assert math.hypot(rover.pose.x - start.x, rover.pose.y - start.y) < 0.05
        assert 0.9 * 2 * math.pi <= turned <= 1.02 * 2 * math.pi


def test_rover_at_rest_does_not_drift():
    world, rover = settled_world()
    with world:
        start = rover.pose
        world.run(30.0)
        assert rover.status == IDLE
        assert math.hypot(rover.pose.x - start.x, rover.pose.y - start.y) < 1e-3
        assert abs(rover.pose.yaw - start.yaw) < 1e-3


def test_follower_arrives_through_waypoints():
    world, rover = settled_world(cell=(3, 3))
    with world:
        path = world.cells_to_world([(8, 3), (8, 8), (4, 10)])
        rover.follow(path)
        world.run(120.0, until=lambda w: rover.status != "driving")
        assert rover.status == ARRIVED
        assert math.dist(rover.pose.xy, path[-1]) <= rover.gains.arrival_tolerance
        assert rover.cell == tuple(world.frame.world_to_cell(rover.pose.xy)) == (4, 10)
        assert rover.distance == pytest.approx(5 + 5 + math.hypot(4, 2), rel=0.1)


def test_level5_ridge_stops_the_rover():
    hazard = np.ones((10, 30))
    hazard[:, 15] = 5
    world, rover = settled_world(cell=(10, 5), terrain=hand_map(hazard))
    with world:
        rover.follow(world.cells_to_world([(20, 5)]))
        world.run(60.0, until=lambda w: rover.status != "driving")
        assert rover.status == STUCK and rover.fault == "no progress"
        assert rover.pose.x < 15.0  # still in front of the wall
        assert rover.pose.tilt < math.radians(30)


def test_tip_over_is_detected():
    world, rover = settled_world()
    with world:
        q = pybullet.getQuaternionFromEuler([math.pi / 2, 0, 0])
        world.client.resetBasePositionAndOrientation(rover.body, [5.5, 10.5, 0.4], q)
        rover.command(0.2, 0.0)
        world.run(2.0)
        assert rover.status == TIPPED
        rover.follow([(9.0, 9.0)])  # a tipped rover stays tipped
        assert rover.status == TIPPED


def test_hazard_levels_success_and_speed():
    """Levels 1-3 always cross, level 4 mostly, level 5 never (table in docs/physics.md)."""
    results = {lvl: hazard_trials(lvl, lanes=4, band=10) for lvl in (1, 2, 3, 4, 5)}
    for lvl in (1, 2, 3):
        assert results[lvl]["success_rate"] == 1.0
    assert results[4]["success_rate"] >= 0.5
    assert results[5]["success_rate"] == 0.0
    assert max(results[5]["max_x_reached"]) < (6 + 0.0)  # stopped at the wall (x = 6 m)
    assert results[1]["mean_speed"] >= results[4]["mean_speed"] > 0.15
    tilt = [results[lvl]["mean_peak_tilt_deg"] for lvl in (1, 2, 3, 4)]
    assert tilt == sorted(tilt) and tilt[0] < 2 < tilt[1] and tilt[3] > 10  # rougher ride


def test_same_seed_same_commands_bit_identical():
    from marsbullet.bodies.physics import OdometryNoise
    from marsbullet.terrain.maps import load_map

    terrain = load_map("rugged")

    def run(seed):
        with PhysicsWorld(terrain, seed=seed) as world:
            rovers = [
                world.add_rover(c, odometry_noise=OdometryNoise()) for c in ((50, 50), (52, 49))
            ]
            rovers[0].follow(world.cells_to_world([(55, 50), (55, 55)]))
            rovers[1].command(0.15, -0.1)
            world.run(15.0)
            return np.array(
                [
                    [*world.client.getBasePositionAndOrientation(r.body)[0], r.estimated_pose.x]
                    for r in rovers
                ]
            )

    a, b, c = run(3), run(3), run(4)
    assert np.array_equal(a, b)
    assert np.array_equal(a[:, :3], c[:, :3])  # same map, same commands: same physics
    assert not np.array_equal(a[:, 3], c[:, 3])  # a different seed gives different noise


def test_bad_control_period_and_speeds_rejected():
    with pytest.raises(InputError, match="control_period"):
        PhysicsConfig(physics_dt=1 / 60, control_period=0.07)
    with pytest.raises(ValueError, match="whole multiple"):
        PhysicsConfig(physics_dt=0.01, control_period=0.005)
    assert PhysicsConfig(physics_dt=0.01, control_period=0.1).steps_per_control == 10
    with PhysicsWorld(FLAT) as world, pytest.raises(InputError, match="tunnel"):
        world.add_rover((5, 5), limits=DriveLimits(max_speed=3.0))


def test_bad_spawns_rejected():
    hazard = np.ones((10, 10))
    hazard[4, 6] = 5
    with PhysicsWorld(hand_map(hazard)) as world:
        with pytest.raises(InputError, match="outside"):
            world.add_rover((10, 2))
        with pytest.raises(InputError, match="impassable"):
            world.add_rover((6, 4))
        assert world.rovers == []


@pytest.mark.parametrize(
    "text, match",
    [
        (None, "not found"),
        ("<robot", "not valid XML"),
        ("<robot name='r'><link name='a'/></robot>", "wheel"),
    ],
)
def test_bad_urdf_rejected_before_pybullet(tmp_path: Path, text, match):
    path = tmp_path / "bad.urdf"
    if text is not None:
        path.write_text(text)
    with PhysicsWorld(FLAT) as world, pytest.raises(InputError, match=match) as exc:
        world.add_rover((5, 5), urdf=path)
    assert exc.value.field == "urdf"


def test_worlds_do_not_leak_between_runs():
    """Fresh worlds in one process: body ids restart and the client is released."""
    ids = []
    for _ in range(3):
        world, rover = settled_world()
        ids.append((world.terrain_body, rover.body))
        client = world.client
        world.close()
        assert not client.isConnected()
    assert ids[0] == ids[1] == ids[2]


def test_world_without_renderer_drives_the_same():
    """Unloading TinyRenderer (saves memory) changes nothing physical."""
    poses = []
    for renderer in (True, False):
        with PhysicsWorld(FLAT, PhysicsConfig(renderer=renderer)) as world:
            rover = world.add_rover((5, 10))
            rover.command(0.2, 0.1)
            world.run(3.0)
            poses.append(world.client.getBasePositionAndOrientation(rover.body))
    assert poses[0] == poses[1]
