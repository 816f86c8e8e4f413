"""Rovers a rover engineer would accept: stability margins, tilt fault protection, recoveries
along the rover's own track, hazard-checked passing, and why a rover was lost."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from marsbullet.bodies.physics.control import RESERVE
from marsbullet.bodies.physics.frames import yaw_quat
from marsbullet.terrain.traversability import Stability

# A square support polygon (1 m side, COM 0.5 m above the contacts, centred): every edge's
# static tip angle is atan(0.5 / 0.5) = 45 deg.
SQUARE = ((0.5, 0.5), (0.5, -0.5), (-0.5, 0.5), (-0.5, -0.5))


def _square(com):
    return Stability(SimpleNamespace(supports=SQUARE, wheel_radius=0.1, com=com))


def _pitch(theta: float):  # rotation about body y (nose down for theta > 0)
    return (0.0, math.sin(theta / 2), 0.0, math.cos(theta / 2))


def test_static_tip_angles_and_margins_follow_the_closed_form():
    tip = _square((0.0, 0.0, 0.4))
    assert len(tip.edges) == 4
    for e in tip.edges:
        assert math.degrees(e.angle) == pytest.approx(45.0)
    assert tip.margins_quat(yaw_quat(0.7)) == pytest.approx([math.radians(45.0)] * 4)
    # pitched nose-down by 10 deg: the front edge (x = +0.5) loses 10 deg, the rear gains 10
    m = tip.margins_quat(_pitch(math.radians(10.0)))
    front = next(i for i, e in enumerate(tip.edges) if e.start[0] == e.end[0] == 0.5)
    rear = next(i for i, e in enumerate(tip.edges) if e.start[0] == e.end[0] == -0.5)
    assert math.degrees(m[front]) == pytest.approx(35.0)
    assert math.degrees(m[rear]) == pytest.approx(55.0)
    assert tip.weakest_share(_pitch(math.radians(10.0))) == pytest.approx(35.0 / 45.0)
    # beyond the tip angle the margin is negative: over
    assert tip.weakest_share(_pitch(math.radians(50.0))) < 0


def test_an_off_centre_com_is_weakest_on_its_side():
    # COM 0.25 m towards +x, 0.5 m above the contacts: the front edge's angle is atan(0.5)
    tip = _square((0.25, 0.0, 0.4))
    assert tip.static_angle == pytest.approx(math.atan(0.5))
    assert tip.weakest_share((0.0, 0.0, 0.0, 1.0)) == pytest.approx(1.0)


pytest.importorskip("pybullet")


def _ramp_world(degrees: float):
    """10 x 4 one-metre cells: flat up to x = 4 m, then a nose-down ramp of ``degrees``."""
    from marsbullet.bodies.physics.world import PhysicsWorld
    from marsbullet.terrain.heightfield import GridFrame, Heightfield
    from marsbullet.terrain.maps import generate_flat

    d = 0.25
    xs = (np.arange(40) + 0.5) * d
    z = -np.clip(xs - 4.0, 0, None) * math.tan(math.radians(degrees))
    hf = Heightfield(np.tile(z, (16, 1)), GridFrame(10, 4, 1.0), d)
    return PhysicsWorld(generate_flat(10, 4), heightfield=hf)


def _drive_until_not_driving(world, rover, periods: int) -> None:
    for _ in range(periods):
        world.step()
        if rover.status != "driving":
            return


def test_a_tilt_beyond_the_limit_stops_the_rover_and_it_recovers_along_its_track():
    # 28 deg nose-down: inside the 35 deg static stability, beyond the limit (a third in reserve)
    with _ramp_world(28.0) as world:
        rover = world.add_rover((1, 2))
        world.settle(1.0)
        rover.follow([(8.5, 2.5)])
        _drive_until_not_driving(world, rover, 400)
        assert (rover.status, rover.fault) == ("stuck", "tilt limit")
        assert rover.stability < RESERVE and rover.pose.x < 5.0
        track = list(rover.track)
        assert rover.recover(0.8, 0.15, 8.0)
        _drive_until_not_driving(world, rover, 200)
        assert rover.status == "arrived" and not rover.out
        assert rover.stability > 0.9  # back on the flat it came over
        # it reversed onto its own breadcrumbs, not somewhere else
        assert min(math.dist(rover.pose.xy, p) for p in track) < 0.15


def test_a_recovery_that_tilts_the_rover_further_stops_before_it_tips():
    # a (made-up) track leading back down a 40 deg slope, beyond the static stability: the
    # reverse goes on below the reserve but stops once the margin is RECOVER_TILT_SLACK under it
    from marsbullet.bodies.physics.control import RECOVER_TILT_SLACK

    with _ramp_world(40.0) as world:
        rover = world.add_rover((3, 2), yaw=math.pi)
        world.settle(1.0)
        rover.track.clear()
        rover.track.extend((x, 2.5) for x in np.arange(7.0, 3.4, -0.2))
        assert rover.recover(3.0, 0.15, 30.0)
        _drive_until_not_driving(world, rover, 400)
        assert (rover.status, rover.fault) == ("stuck", "tilt limit while recovering")
        assert 0.0 < rover.stability < RESERVE - RECOVER_TILT_SLACK
        assert rover.pose.x < 4.5  # it stopped near the top, not 3 m down the slope


def test_without_a_track_a_stuck_rover_does_not_reverse_blind():
    with _ramp_world(0.0) as world:
        rover = world.add_rover((1, 2))
        world.settle(1.0)
        assert not rover.recover(0.8, 0.15, 8.0)  # never driven: nothing behind it is known
        assert rover.status != "driving"


def test_a_rover_dropped_through_the_terrain_is_reported_fell_through_terrain():
    from marsbullet.bodies.physics.exploration import PhysicsExplorationBody
    from marsbullet.bodies.physics.world import PhysicsWorld
    from marsbullet.brain.exploration.body import Report
    from marsbullet.terrain.heightfield import HeightfieldConfig
    from marsbullet.terrain.maps import generate_flat

    world = PhysicsWorld(generate_flat(12, 12), heightfield=HeightfieldConfig(cell_size=2.0))
    with world:
        body = PhysicsExplorationBody(world, 2, (6, 6), 1.0, 2.0, None)
        body.start()
        rover = body.rovers[1]
        c = world.client
        pos, q = c.getBasePositionAndOrientation(rover.body)
        c.resetBasePositionAndOrientation(rover.body, (pos[0], pos[1], pos[2] - 2.0), q)
        reports = body.advance()
        assert (Report.LOST, 1) in [(r.kind, r.robot) for r in reports]
        assert rover.status == "fell_through_terrain" and rover.out
        body.halt(1)
        (loss,) = body.losses(stranded=[])
        assert loss["robot"] == 1 and loss["cause"] == "fell_through_terrain"
        assert loss["hazard"] == 1 and loss["manoeuvre"] == "parked" and loss["tilt_deg"]


def test_a_passing_side_shift_onto_keep_out_ground_is_refused():
    from marsbullet.bodies.physics.exploration import PhysicsExplorationBody
    from marsbullet.bodies.physics.world import PhysicsWorld
    from marsbullet.terrain.heightfield import HeightfieldConfig
    from tests.physics.physics_maps import hand_map

    hazard = np.ones((8, 16), dtype=int)
    hazard[5:, :] = 5  # y >= 10 m: a wall to the rovers' left (world +y)
    world = PhysicsWorld(hand_map(hazard), heightfield=HeightfieldConfig(cell_size=2.0))
    with world:
        body = PhysicsExplorationBody(world, 1, (4, 3), 1.0, 2.0, None)
        body.start()
        w = body.width
        body._sent[0] = tuple(3 * w + x for x in (5, 6, 7))  # east along row y = 3 (7 m)
        assert body._clear_to_pass(0, 0.75)  # right (south): open ground
        assert not body._clear_to_pass(0, -3.5)  # left by 3.5 m: into the wall at y >= 10
