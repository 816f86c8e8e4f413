"""A*, BFS kernels and frontier sets on small hand-drawn maps with known answers."""

import itertools

import numpy as np
import pytest

from marsbullet.brain.exploration.frontier import plan_to_frontier
from marsbullet.brain.gridgraph import GridGraph
from marsbullet.brain.kernels import BACKENDS
from marsbullet.brain.planner import Planner


@pytest.fixture(params=BACKENDS)
def kernels(request):
    """Every planner test runs on both kernel backends."""
    return request.param


def grid(text: str) -> np.ndarray:
    """'#' = impassable, '.' = passable; first text row is y = 0."""
    rows = [r.strip() for r in text.strip().splitlines()]
    return np.array([[c != "#" for c in r] for r in rows])


def idx(x: int, y: int, w: int) -> int:
    return y * w + x


WALL = grid("""
    .......
    .#####.
    .#...#.
    .#.#.#.
    ...#...
""")


def test_astar_goes_around_the_wall_with_the_fewest_moves():
    g = GridGraph(WALL)
    w = WALL.shape[1]
    # (0,2) -> (6,2): over the top row is 2 + 6 + 2 = 10 moves (the corner rule forbids the
    # diagonals at the wall's ends); through the pocket below would be 14.
    path = g.astar(idx(0, 2, w), idx(6, 2, w))
    assert len(path) - 1 == 10
    assert all(WALL.reshape(-1)[c] for c in path)
    assert len(g.astar(idx(2, 2, w), idx(4, 2, w))) - 1 == 2  # along the pocket's top row


def test_no_corner_cutting_between_two_obstacles(kernels):
    m = grid("""
        .#
        #.
    """)
    g = GridGraph(m)
    assert g.astar(0, 3) is None  # the diagonal squeezes between two blocked corners
    assert Planner(m.shape, np.ones(4), kernels).route(0, 3, m.reshape(-1)) is None


def test_bfs_kernel_and_astar_agree_on_random_maps(kernels):
    rng = np.random.default_rng(0)
    for _ in range(30):
        m = rng.random((17, 23)) > 0.3
        flat = m.reshape(-1)
        cells = np.flatnonzero(flat)
        a, b = (int(c) for c in rng.choice(cells, 2, replace=False))
        ref = GridGraph(m).astar(a, b)
        got = Planner(m.shape, np.ones(m.size), kernels).route(a, b, flat)
        assert (ref is None) == (got is None)
        if ref is not None:
            assert len(got) == len(ref)  # same (optimal) number of moves
            assert got[0] == a and got[-1] == b
            for p, q in itertools.pairwise(got):  # every step is a legal move
                assert q in {j for j, _ in GridGraph(m).neighbours(p)}


def test_weighted_costs_prefer_safer_route(kernels):
    # straight route through the middle row crosses expensive cells; A* detours one row up
    m = np.ones((3, 5), dtype=bool)
    cost = np.ones(15)
    cost[[6, 7, 8]] = 10.0  # middle of row y=1
    planner = Planner(m.shape, cost, kernels)
    assert not planner.unit
    path = planner.route(5, 9, m.reshape(-1))
    assert not set(path) & {6, 7, 8}


def test_frontier_set_and_nearest_frontier(kernels):
    m = np.ones((5, 5), dtype=bool)
    planner = Planner(m.shape, np.ones(25), kernels)
    known = np.zeros(25, dtype=bool)
    known[[12, 13]] = True  # (2,2) and (3,2) known and safe
    safe = known.copy()
    frontier = planner.frontier(known, safe)
    expected = set()
    for c in (12, 13):
        x, y = c % 5, c // 5
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                j = (y + dy) * 5 + x + dx
                if j not in (12, 13):
                    expected.add(j)
    assert set(np.flatnonzero(frontier)) == expected
    path = plan_to_frontier(planner, 12, known, safe, "nearest", np.random.default_rng(0))
    assert len(path) == 1 and path[0] in expected  # a frontier cell one move away
    path = plan_to_frontier(planner, 12, known, safe, "uniform", np.random.default_rng(0))
    assert path[-1] in expected and all(safe[c] for c in path[:-1])


def test_unreachable_pocket_is_not_accessible(kernels):
    m = grid("""
        .......
        .###...
        .#.#...
        .###...
        .......
    """)
    reach = Planner(m.shape, np.ones(m.size), kernels).reachable(0, m.reshape(-1))
    assert not reach[idx(2, 2, 7)]
    assert reach.sum() == m.sum() - 1


@pytest.mark.parametrize("policy", ["nearest", "uniform"])
def test_no_frontier_left_gives_none(policy, kernels):
    m = np.ones((3, 3), dtype=bool)
    known = np.ones(9, dtype=bool)
    planner = Planner(m.shape, np.ones(9), kernels)
    assert (
        plan_to_frontier(planner, 4, known, known.copy(), policy, np.random.default_rng(0)) is None
    )


def test_weighted_engine_agrees_with_bfs_when_costs_are_uniform(kernels):
    # costs of 2 everywhere: the heap-based engine must find the same nearest targets as BFS
    rng = np.random.default_rng(5)
    m = rng.random((15, 15)) > 0.25
    flat = m.reshape(-1)
    targets = np.zeros(m.size, dtype=bool)
    targets[rng.choice(np.flatnonzero(~flat), 6, replace=False)] = True
    start = int(np.flatnonzero(flat)[0])
    unit, weighted = (
        Planner(m.shape, np.ones(m.size), kernels),
        Planner(m.shape, np.full(m.size, 2.0), kernels),
    )
    assert unit.unit and not weighted.unit
    a = unit.nearest(start, flat, targets, np.random.default_rng(0))
    b = weighted.nearest(start, flat, targets, np.random.default_rng(0))
    assert (a is None) == (b is None)
    if a is not None:
        assert len(a) == len(b) and targets[a[-1]] and targets[b[-1]]
