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


# ---------------------------------------------------------------- against an independent Dijkstra
def _reference_graph(m: np.ndarray, cost: np.ndarray, enter: np.ndarray, expand: np.ndarray):
    """scipy's sparse graph of the grid's moves: out of ``expand`` cells into ``enter`` cells,
    8-connected, a diagonal only past two passable corners, a move costing the cell entered."""
    from scipy.sparse import coo_matrix

    h, w = m.shape
    ok = m.reshape(-1)
    rows, cols, vals = [], [], []
    for i in np.flatnonzero(expand):
        x, y = i % w, i // w
        for dx, dy in itertools.product((-1, 0, 1), repeat=2):
            nx, ny = x + dx, y + dy
            if (dx, dy) == (0, 0) or not (0 <= nx < w and 0 <= ny < h):
                continue
            j = ny * w + nx
            if enter[j] and (not (dx and dy) or (ok[y * w + nx] and ok[ny * w + x])):
                rows.append(i), cols.append(j), vals.append(cost[j])
    return coo_matrix((vals, (rows, cols)), shape=(m.size, m.size)).tocsr()


def _path_cost(path, cost):
    return sum(cost[c] for c in path[1:])


def test_astar_is_optimal_on_weighted_maps_and_open_goals():
    from scipy.sparse.csgraph import dijkstra

    rng = np.random.default_rng(3)
    for trial in range(25):
        m = rng.random((9, 13)) > 0.25
        cost = rng.choice([0.25, 1.0, 1.5, 4.0], size=m.size)  # some cheaper than a unit move
        ok = m.reshape(-1)
        g = GridGraph(m, cost.reshape(m.shape))
        a = int(rng.choice(np.flatnonzero(ok)))
        b = int(rng.integers(m.size))  # passable or not
        open_goal = bool(trial % 2)
        enter = ok.copy()
        if open_goal:
            enter[b] = True
        ref = dijkstra(_reference_graph(m, cost, enter, ok), indices=a)[b]
        path = g.astar(a, b, goal_open=open_goal)
        if not ok[b] and not open_goal:
            assert path is None
            continue
        if np.isinf(ref):
            assert path is None
            continue
        assert path[0] == a and path[-1] == b
        assert all(ok[c] for c in path[:-1]) and (ok[b] or open_goal)
        assert _path_cost(path, cost) == pytest.approx(ref)  # the cheapest, not just a route
        for p, q in itertools.pairwise(path):
            assert q in {j for j, _ in g.neighbours(p, enter)}
        if not ok[b]:
            assert GridGraph(m, cost.reshape(m.shape)).astar(a, b) is None  # closed goal
    assert GridGraph(m).astar(a, a) == [a]
    blocked = int(np.flatnonzero(~ok)[0])
    assert GridGraph(m).astar(blocked, a) is None  # no route out of an impassable start


def test_nearest_finds_every_cheapest_target_and_never_crosses_one():
    from scipy.sparse.csgraph import dijkstra

    rng = np.random.default_rng(5)
    for _ in range(25):
        m = rng.random((8, 11)) > 0.2
        cost = rng.choice([0.25, 1.0, 2.0, 3.0], size=m.size)  # a way back cheaper than 1
        ok = m.reshape(-1)
        targets = rng.random(m.size) < 0.08  # some off the passable cells
        start = int(rng.choice(np.flatnonzero(ok & ~targets)))
        g = GridGraph(m, cost.reshape(m.shape))
        found, parent = g.nearest(start, ok, targets)
        expand = ok & ~targets  # targets are entered, not passed through
        dist = dijkstra(_reference_graph(m, cost, ok | targets, expand), indices=start)
        reach = dist[targets]
        if not np.isfinite(reach).any():
            assert found == []
            continue
        best = reach[np.isfinite(reach)].min()
        expected = {int(t) for t in np.flatnonzero(targets) if dist[t] <= best + 1e-9}
        assert set(found) == expected
        for t in found:  # the parent map leads back to the start at the cheapest cost
            path = [t]
            while parent[path[-1]] != -1:
                path.append(parent[path[-1]])
            assert path[-1] == start
            assert _path_cost(path[::-1], cost) == pytest.approx(best)


def test_searches_read_the_mask_they_are_given_not_the_graphs_own():
    own = np.ones((3, 5), dtype=bool)
    g = GridGraph(own)
    known = own.reshape(-1).copy()
    known[[2, 7, 12]] = False  # column x = 2 closed in the robot's own view
    assert g.astar(5, 9, known) is None
    assert {j for j, _ in g.neighbours(6, known)} == {0, 1, 5, 10, 11}
    assert len(g.astar(5, 9)) == 5  # the graph's own mask: straight across


def test_nearest_searches_out_of_a_cell_it_now_deems_impassable():
    # the robot stands on a cell its mask closes (it learnt the cell's hazard there): it still
    # searches out of it
    m = np.ones((1, 6), dtype=bool)
    ok = m.reshape(-1).copy()
    ok[0] = False
    targets = np.zeros(6, dtype=bool)
    targets[5] = True
    found, _ = GridGraph(m).nearest(0, ok, targets)
    assert found == [5]


def test_ties_go_to_the_first_found_route_straight_moves_first():
    m = np.ones((3, 3), dtype=bool)
    targets = np.zeros(9, dtype=bool)
    targets[5] = True  # (2, 1): two moves either way
    found, parent = GridGraph(m).nearest(0, m.reshape(-1), targets)
    assert found == [5] and parent[5] == 1  # (0,0) -> (1,0) -> (2,1): first in MOVES order


def _component(m: np.ndarray, start: int) -> np.ndarray:
    """The cells scipy's breadth-first search reaches from ``start`` over mask ``m``."""
    from scipy.sparse.csgraph import breadth_first_order

    ok = m.reshape(-1)
    out = np.zeros(m.size, dtype=bool)
    reached = breadth_first_order(_reference_graph(m, np.ones(m.size), ok, ok), start)
    out[reached[0]] = True
    return out


def test_reachable_is_the_component_of_the_start_under_the_corner_rule():
    rng = np.random.default_rng(8)
    for _ in range(10):
        m = rng.random((9, 12)) > 0.35
        ok = m.reshape(-1)
        start = int(rng.choice(np.flatnonzero(ok)))
        assert np.array_equal(GridGraph(m).reachable(start), _component(m, start))
        # over a mask given in the call (the robot's own view), not the graph's
        view = ok & (rng.random(m.size) > 0.2)
        view[start] = True
        want = _component(view.reshape(m.shape), start)
        assert np.array_equal(GridGraph(m).reachable(start, view), want)
    blocked = int(np.flatnonzero(~ok)[0])
    assert not GridGraph(m).reachable(blocked).any()  # from an impassable cell: nothing
    assert GridGraph(m).reachable(start).dtype == bool  # a mask callers negate and index with


def test_astar_ties_go_to_the_first_found_route():
    # (0,0) -> (2,1) on open ground: two moves either way; the route through (1,0), found
    # first (straight moves first), is kept; so is the straight-first route of a longer trip
    assert GridGraph(np.ones((3, 3), dtype=bool)).astar(0, 5) == [0, 1, 5]
    assert GridGraph(np.ones((4, 6), dtype=bool)).astar(0, 22) == [0, 1, 8, 15, 22]
