"""One contract, three exploration bodies: the fake, the grid and the PyBullet rovers.

Every body the exploration episode drives must behave the same way where the brain can tell:
where the base station is, how a commanded move is reported, that an empty plan keeps a robot
still, that a halted robot is silent, that links are symmetric.
"""

from __future__ import annotations

import numpy as np
import pytest

from marsbullet.bodies.grid.exploration import GridExplorationBody
from marsbullet.brain.exploration.body import BASE, Report
from marsbullet.terrain.maps import generate_flat
from tests.episode.fake_body import FakeExplorationBody

W, H = 12, 10  # non-square on purpose
START = (H // 2) * W + W // 2


def _fake():
    return FakeExplorationBody((H, W), 2, START), None


def _grid():
    return GridExplorationBody((H, W), 2, START, 3.0, 2.0, None), None


def _physics():
    pytest.importorskip("pybullet")
    from marsbullet.bodies.physics.exploration import PhysicsExplorationBody
    from marsbullet.bodies.physics.world import PhysicsWorld
    from marsbullet.terrain.heightfield import HeightfieldConfig

    terrain = generate_flat(W, H)
    world = PhysicsWorld(terrain, seed=0, heightfield=HeightfieldConfig(cell_size=2.0))
    sx, sy = terrain.start_cell()
    assert sy * W + sx == START
    body = PhysicsExplorationBody(world, 2, (sx, sy), 3.0, 2.0, None)
    return body, world


@pytest.fixture(params=["fake", "grid", "physics"])
def body(request):
    made, world = {"fake": _fake, "grid": _grid, "physics": _physics}[request.param]()
    made.start()
    yield made
    if world is not None:
        world.close()


def _neighbour(cell: int) -> int:
    """A neighbouring cell away from the map centre (free on every body's landing site)."""
    return cell + 1 if cell % W < W - 2 else cell - 1


def _drive(body, k: int, path, max_ticks: int = 20):
    """Command ``path`` every substep until robot k reports something; return its reports."""
    for _ in range(max_ticks * body.substeps_per_tick):
        body.command(k, path)
        mine = [r for r in body.advance() if r.robot == k]
        if mine:
            return mine
    return []


def test_base_station_stands_on_the_start_cell(body):
    assert body.position(BASE) == START


def test_robots_start_on_the_landing_site_and_see_their_own_cell(body):
    assert body.n_robots == 2 and body.substeps_per_tick >= 1
    for k in range(body.n_robots):
        cell = body.position(k)
        assert abs(cell % W - START % W) <= 2 and abs(cell // W - START // W) <= 2
        seen = body.sensed(k)
        assert seen.dtype.kind == "i" and cell in set(seen.tolist())


def test_a_commanded_neighbour_is_entered_and_reported(body):
    k = 0
    target = _neighbour(body.position(k))
    reports = _drive(body, k, [target])
    assert reports and reports[0].kind is Report.ENTERED and reports[0].cell == target
    assert body.position(k) == target


def test_an_empty_plan_keeps_the_robot_still(body):
    here = [body.position(k) for k in range(body.n_robots)]
    for _ in range(body.substeps_per_tick):
        for k in range(body.n_robots):
            body.command(k, [])
        assert body.advance() == []
    assert [body.position(k) for k in range(body.n_robots)] == here


def test_a_halted_robot_reports_nothing_more(body):
    body.halt(1)
    target = _neighbour(body.position(1))
    for _ in range(3 * body.substeps_per_tick):
        body.command(1, [target])
        assert [r for r in body.advance() if r.robot == 1] == []


def test_links_are_symmetric_and_up_on_the_landing_site(body):
    for a, b in ((0, 1), (0, BASE), (1, BASE)):
        assert body.short_link(a, b) == body.short_link(b, a)
        assert body.long_link(a, b) == body.long_link(b, a)
        assert body.short_link(a, b) and body.long_link(a, b)


def test_sensed_cells_are_on_the_map(body):
    for k in range(body.n_robots):
        seen = body.sensed(k)
        assert np.all((seen >= 0) & (seen < W * H))
