"""Rovers meeting rovers: another rover in the way is reported YIELDED, never BLOCKED."""

from __future__ import annotations

import math

import numpy as np
import pytest

from marsbullet.brain.exploration.body import Report
from tests.physics.physics_maps import hand_map

pytest.importorskip("pybullet")


def _corridor_body():
    from marsbullet.bodies.physics.exploration import PhysicsExplorationBody
    from marsbullet.bodies.physics.world import PhysicsWorld
    from marsbullet.terrain.heightfield import HeightfieldConfig

    # 16 x 6: a two-cell corridor (rows 2-3) between level-5 walls, plus the spawn niche (7, 1)
    hazard = np.full((6, 16), 5)
    hazard[2:4, :] = 1
    hazard[1, 7] = 1
    world = PhysicsWorld(hand_map(hazard), seed=0, heightfield=HeightfieldConfig(cell_size=2.0))
    body = PhysicsExplorationBody(world, 2, (8, 3), 1.0, 2.0, None)  # rovers at (8,3), (7,2)
    return world, body


def _drive(body, paths, ticks):
    """Command each rover's remaining path (popping entered cells); collect every report."""
    reports = []
    for _ in range(ticks * body.substeps_per_tick):
        for k, path in paths.items():
            body.command(k, path)
        for rep in body.advance():
            reports.append(rep)
            path = paths.get(rep.robot)
            if rep.kind is Report.ENTERED and path and rep.cell in path:
                del path[: path.index(rep.cell) + 1]
        if not any(paths.values()):
            break
    return reports


def test_two_rovers_meeting_head_on_in_a_corridor_pass_without_blocking():
    world, body = _corridor_body()
    try:
        body.start()
        w = body.width
        cells = {k: body.position(k) for k in range(2)}
        assert cells == {0: 3 * w + 8, 1: 2 * w + 7}
        # rover 0 drives east first, out of the way, then both drive head-on along row 3
        _drive(body, {0: [3 * w + x for x in range(9, 14)], 1: []}, ticks=15)
        east = [3 * w + x for x in range(8, 15)]
        west = [3 * w + x for x in range(12, 1, -1)]
        faults = []  # the rover's fault whenever the body reports it blocked
        advance = body.advance

        def watched():
            reps = advance()
            faults.extend(body.rovers[r.robot].fault for r in reps if r.kind is Report.BLOCKED)
            return reps

        body.advance = watched
        reports = _drive(body, {0: west, 1: [3 * w + 7, *east]}, ticks=40)
        kinds = [r.kind for r in reports]
        # no cell learnt as blocked because of the other rover: a blocked report here can only
        # be the tilt protection stopping a rover whose wheel rode up the wall's foot while the
        # two squeezed past (the terrain tilted it)
        assert set(faults) <= {"tilt limit"}
        assert body.refused_passes > 0  # the walls left no room to side-shift: one made room
        assert Report.YIELDED in kinds  # they did meet
        assert body.position(0) == 3 * w + 2 and body.position(1) == 3 * w + 14
    finally:
        world.close()


def _block_world():
    """A corridor along row 3 closed by a level-5 block at x = 12, one rover at (6, 3)."""
    from marsbullet.bodies.physics.exploration import PhysicsExplorationBody
    from marsbullet.bodies.physics.world import PhysicsWorld
    from marsbullet.terrain.heightfield import HeightfieldConfig

    hazard = np.full((6, 16), 5)
    hazard[2:4, :12] = 1
    world = PhysicsWorld(hand_map(hazard), seed=0, heightfield=HeightfieldConfig(cell_size=2.0))
    return world, PhysicsExplorationBody(world, 1, (6, 3), 1.0, 2.0, None)


def _drive_into_the_block(body, until) -> bool:
    """Drive rover 0 east along row 3 into the block until ``until(reports)`` (True) or time
    runs out (False); the brain's part: cells entered leave the path."""
    w = body.width
    path = [3 * w + x for x in range(7, 14)]  # into the block
    for _ in range(120 * body.substeps_per_tick):
        body.command(0, path)
        reps = body.advance()
        for rep in reps:
            if rep.kind is Report.ENTERED and rep.cell in path:
                del path[: path.index(rep.cell) + 1]
        if until(reps):
            return True
    return False


def _blocked(reps) -> bool:
    return any(r.kind is Report.BLOCKED for r in reps)


def test_a_rover_stuck_on_the_terrain_backs_out_before_driving_on():
    from marsbullet.bodies.physics.exploration import RECOVER_DISTANCE

    world, body = _block_world()
    try:
        body.start()
        w = body.width
        rover = body.rovers[0]
        stuck_at = None
        if _drive_into_the_block(body, _blocked):
            stuck_at = (rover.pose.x, rover.pose.y)
        assert stuck_at is not None and stuck_at[0] > 21.0  # nosed into the block
        path = [3 * w + 6, 3 * w + 5]  # the brain's new plan: back west
        backed, entered = 0.0, False
        for _ in range(60 * body.substeps_per_tick):
            body.command(0, path)
            for rep in body.advance():
                assert rep.kind is not Report.BLOCKED
                entered |= rep.kind is Report.ENTERED and rep.cell == 3 * w + 5
            if body._recover[0]:  # still reversing: straight back, no turn
                backed = max(backed, stuck_at[0] - rover.pose.x)
            if entered:
                break
        assert backed >= RECOVER_DISTANCE - 0.1  # it reversed out first ...
        assert entered  # ... then drove the new plan
    finally:
        world.close()


def test_a_recovery_that_fails_with_no_rover_near_is_reported_blocked_once():
    # a rover that gets stuck while recovering (the tilt stop of a reverse, or no progress)
    # with no other rover near: reported blocked to the brain, no second reverse (this crashed
    # comparing the robot id with "no rover near")
    from marsbullet.bodies.physics.control import STUCK

    world, body = _block_world()
    try:
        body.start()
        _drive_into_the_block(body, lambda reps: body._recover[0])
        assert body._recover[0]  # backing out after the block
        rover = body.rovers[0]
        rover.status, rover.fault = STUCK, "tilt limit while recovering"
        reps = body.advance()
        assert [r.kind for r in reps if r.robot == 0] == [Report.BLOCKED]
        assert not body._recover[0] and rover.status != "driving"
    finally:
        world.close()


def test_a_rover_whose_plan_runs_out_parks_at_the_last_cell_centre():
    """A grid move ends at a cell's centre; stopping where the rover entered its last cell left
    rovers meeting on neighbouring cells out of short range (meetings aborted)."""
    from marsbullet.bodies.physics.control import DRIVING

    world, body = _corridor_body()
    try:
        body.start()
        w = body.width
        path = [3 * w + x for x in range(9, 12)]
        entered_at = None
        for _ in range(20 * body.substeps_per_tick):
            body.command(0, path)
            for rep in body.advance():
                if rep.kind is Report.ENTERED and rep.robot == 0 and rep.cell in path:
                    del path[: path.index(rep.cell) + 1]
                    if not path:
                        entered_at = body.rovers[0].pose.x
        assert entered_at is not None and body.position(0) == 3 * w + 11
        ((cx, cy),) = world.cells_to_world([(11, 3)])
        pose = body.rovers[0].pose
        assert cx - entered_at > 0.7  # it entered the cell near its edge ...
        assert abs(pose.x - cx) < 0.35 and abs(pose.y - cy) < 0.35  # ... and parked mid-cell
        assert body.rovers[0].status != DRIVING  # and stopped there
    finally:
        world.close()


def test_a_rover_passing_one_parked_on_the_map_edge_keeps_both_on_the_map():
    # Rovers parked on a west-edge cell tipped over the map's edge when another rover
    # passed them. The side away from the parked rover is over the map's rim here (the ground
    # ends half a vertex spacing inside the map): the passer goes round the parked rover's
    # other side, and neither leaves the ground.
    from marsbullet.bodies.physics.exploration import PhysicsExplorationBody
    from marsbullet.bodies.physics.world import PhysicsWorld
    from marsbullet.terrain.heightfield import HeightfieldConfig

    hazard = np.ones((8, 5), dtype=int)  # flat, 10 x 16 m
    world = PhysicsWorld(hand_map(hazard), seed=0, heightfield=HeightfieldConfig(cell_size=2.0))
    with world:
        body = PhysicsExplorationBody(world, 2, (1, 4), 1.0, 2.0, None)  # at (1, 4), (0, 3)
        body.start()
        w = body.width
        assert body.position(1) == 3 * w + 0
        parked = body.rovers[1]
        c = world.client
        pos, q = c.getBasePositionAndOrientation(parked.body)
        # 0.1 m east of the column's centre line: the passer's side away from it is west
        c.resetBasePositionAndOrientation(parked.body, (pos[0] + 0.1, pos[1], pos[2]), q)
        world.settle(1.0)
        start = parked.pose.xy
        _drive(body, {0: [5 * w + 1, 6 * w + 0], 1: []}, ticks=15)  # to the column's north
        assert body.position(0) == 6 * w + 0
        path = [y * w + 0 for y in range(5, -1, -1)]  # south along x = 0, past the parked one
        lowest = {0: math.inf, 1: math.inf}
        closest = [math.inf]
        advance = body.advance

        def watched():
            reps = advance()
            for k in lowest:
                lowest[k] = min(lowest[k], body.rovers[k].pose.x)
            closest[0] = min(closest[0], math.dist(body.rovers[0].pose.xy, parked.pose.xy))
            return reps

        body.advance = watched
        reports = _drive(body, {0: path, 1: []}, ticks=40)
        assert Report.YIELDED in [r.kind for r in reports]  # they met
        # never in contact (the rover is ~0.55 m wide; pressed against the parked rover's
        # side, shifted towards the rim, the centres were 0.42 m apart)
        assert closest[0] > 0.7
        assert body.position(0) == 0  # and it got past
        # the footprint disc stays on the heightfield (its first vertices sit D / 2 inside)
        rim = 0.5 * world.heightfield.spacing + world.traversability.limits.footprint_radius
        assert lowest[0] >= rim - 0.1  # the passer kept its footprint on the ground
        assert math.dist(parked.pose.xy, start) < 0.05  # not pushed
        assert lowest[1] >= rim - 0.1
        assert not any(r.out for r in body.rovers)


def test_a_re_drive_goes_round_the_spot_where_the_terrain_stopped_the_rover():
    # the lone base-station rover re-drove the line that had just failed, from the
    # end of its recovery, and stuck at the same spot until it gave up (cell (92, 12))
    from marsbullet.bodies.physics.exploration import DETOUR_OFFSET

    world, body = _block_world()
    try:
        body.start()
        w = body.width
        rover = body.rovers[0]
        spot = (rover.pose.x + 3.0, rover.pose.y)  # 3 m ahead, on the way east
        body._stuck_at[0] = [spot]
        body._sent[0] = (3 * w + 8,)  # east, past the spot
        pts = body._path(0, 0.0)
        (wx, wy), rest = pts[0], pts[1:]
        assert rest == world.cells_to_world([(8, 3)])
        assert math.isclose(math.dist((wx, wy), spot), DETOUR_OFFSET, abs_tol=1e-9)
        assert abs(wx - spot[0]) < 1e-6 and not world.keep_out_at(wx, wy)
        assert body.detours == 1
        body._sent[0] = (3 * w + 5,)  # west, away from the spot: no detour
        assert body._path(0, 0.0) == world.cells_to_world([(5, 3)])
    finally:
        world.close()


def test_a_rover_stuck_on_the_terrain_remembers_where():
    world, body = _block_world()
    try:
        body.start()
        _drive_into_the_block(body, _blocked)
        ((sx, sy),) = body._stuck_at[0]
        assert sx > 21.0 and 4.0 < sy < 8.0  # where it nosed into the block
    finally:
        world.close()


def _corridor_lead_and_follower():
    """A one-cell corridor along row 2 closed by a level-5 block at x = 12; rover 1 lands in
    the corridor at (5, 2), rover 0 in a niche at (6, 3) above it; rover 1 has driven east to
    (9, 2), ahead of rover 0."""
    from marsbullet.bodies.physics.exploration import PhysicsExplorationBody
    from marsbullet.bodies.physics.world import PhysicsWorld
    from marsbullet.terrain.heightfield import HeightfieldConfig

    hazard = np.full((6, 16), 5)
    hazard[2, :12] = 1
    hazard[3, 6] = 1
    world = PhysicsWorld(hand_map(hazard), seed=0, heightfield=HeightfieldConfig(cell_size=2.0))
    body = PhysicsExplorationBody(world, 2, (6, 3), 1.0, 2.0, None)
    body.start()
    w = body.width
    assert body.position(1) == 2 * w + 5 and body.position(0) == 3 * w + 6
    _drive(body, {1: [2 * w + x for x in range(6, 10)], 0: []}, ticks=15)
    return world, body


def test_a_rover_stopped_by_the_terrain_with_a_rover_behind_it_gets_room_to_back_out():
    # A rover the terrain stops cannot back out with another rover right behind it. When the
    # one behind had the lower id it waited for the stopped one ("no room" to pass), and the
    # stopped one drove forward again and again from the pocket until it gave up every way
    # out (stranded at cell (92, 12) of the rugged map): the one behind makes room first.
    from marsbullet.bodies.physics.exploration import YIELD_GAP

    world, body = _corridor_lead_and_follower()
    with world:
        w = body.width
        lead, follow = body.rovers[1], body.rovers[0]
        # both keep driving into the block (the brain retries it): the follower closes up
        paths = {1: [2 * w + x for x in range(10, 14)], 0: [2 * w + x for x in range(6, 14)]}
        stuck_at, backed, follower_at, gave_room, released = None, 0.0, None, 0.0, False
        for _ in range(150 * body.substeps_per_tick):
            for k, path in paths.items():
                body.command(k, path)
            for rep in body.advance():
                path = paths[rep.robot]
                if rep.kind is Report.ENTERED and rep.cell in path:
                    del path[: path.index(rep.cell) + 1]
                if rep.kind is Report.BLOCKED and rep.robot == 1 and stuck_at is None:
                    if math.dist(lead.pose.xy, follow.pose.xy) < YIELD_GAP:
                        stuck_at = lead.pose.x  # stopped, the follower right behind it
                        follower_at = follow.pose.x
            if stuck_at is None:
                continue
            backed = max(backed, stuck_at - lead.pose.x)
            gave_room = max(gave_room, follower_at - follow.pose.x)
            state = body._traffic[0]
            if backed > 0.5 and gave_room > 0.0 and (state is None or state[0] != "room"):
                released = True  # the follower is back on its plan
                break
        assert stuck_at is not None and stuck_at > 21.0  # nosed into the block
        assert gave_room > 1.0  # the follower backed off along its track ...
        assert backed > 0.5  # ... and the stopped rover backed out of the pocket
        assert released  # then the follower went back to its plan (not held for ever)
        assert not any(r.out for r in body.rovers)


def test_a_rover_in_contact_behind_a_stopped_one_makes_room_too():
    # Within the 1 m contact gap a rover right behind used to make the stop read "stuck
    # against a rover" (yielded): the make-room rule never ran and the two waited for each
    # other. A rover behind does not stop one that drives forward: the terrain did.
    from marsbullet.bodies.physics.control import STUCK

    world, body = _corridor_lead_and_follower()
    with world:
        w = body.width
        _drive(body, {0: [2 * w + x for x in range(6, 8)], 1: []}, ticks=15)
        lead, follow = body.rovers[1], body.rovers[0]
        c = world.client
        pos, q = c.getBasePositionAndOrientation(follow.body)
        lx, ly = lead.pose.xy
        # the follower 0.95 m straight behind the lead (both face east)
        c.resetBasePositionAndOrientation(follow.body, (lx - 0.95, ly, pos[2]), q)
        world.settle(0.5)
        assert math.dist(lead.pose.xy, follow.pose.xy) < 1.0
        body._sent[1] = (2 * w + 11,)
        lead.status, lead.fault = STUCK, "no progress"
        reps = [r for r in body.advance() if r.robot == 1]
        assert [r.kind for r in reps] == [Report.BLOCKED]  # the terrain, not the follower
        assert body._awaiting[1] is not None  # it waits for room ...
        assert body._traffic[0][0] == "room"  # ... which the follower makes
