"""The planner's kernels in numpy and scipy: same results as :mod:`.compiled`, no numba.

Loading numba's LLVM costs a process ~110 MB of RSS. The grid body runs tens of thousands of
ticks a second and needs the compiled kernels; a physics run plans a few thousand times in
minutes of ``stepSimulation``, so a millisecond per plan is nothing there and the memory is
worth more (issue 18). Every function here returns exactly what its compiled twin returns —
the same hits in the same order, the same parents, the same tie-breaks —
so a run record does not depend on the backend (tests/brain/test_kernels.py checks it on
random maps).

BFS is scipy's ``breadth_first_order`` (compiled C) on a CSR graph built per search from the
masks: each row lists its neighbours in the move order of :func:`.compiled._neighbour`, and
scipy scans a row in storage order and marks a node when it first discovers it, as the
compiled BFS does; so the visit order and every parent are the same.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order

# Move order 0-3 straight, 4-7 diagonal: the same as compiled._DX/_DY.
_DX = np.array([1, -1, 0, 0, 1, -1, 1, -1], dtype=np.int64)
_DY = np.array([0, 0, 1, -1, 1, 1, -1, -1], dtype=np.int64)


@lru_cache(maxsize=4)
def _grid(width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Flat offset of each move, and a ones array long enough for any graph's edge weights."""
    offset = (_DY * width + _DX).astype(np.int32)
    return offset, np.ones(8 * width * height)


def _padded(mask: np.ndarray, width: int, height: int) -> np.ndarray:
    """``mask`` as (height + 2, width + 2) with a False border: off-map is never ok."""
    out = np.zeros((height + 2, width + 2), dtype=bool)
    out[1:-1, 1:-1] = mask.reshape(height, width)
    return out


def _order(
    expand: np.ndarray, enter: np.ndarray, ok: np.ndarray, width: int, height: int, start: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """BFS from ``start``, expanding ``expand`` cells (and the start), entering ``enter`` cells;
    a diagonal needs both cells it passes ``ok`` (the rules of ``compiled._neighbour``).

    Returns (visit order, parent of each visited cell in that order, depth in that order)."""
    n = width * height
    offset, ones = _grid(width, height)
    ok_p, enter_p = _padded(ok, width, height), _padded(enter, width, height)
    rows = expand.reshape(height, width).copy()
    rows.flat[start] = True
    # edge[y, x, k]: move k from (x, y) is allowed; shifted slices of the padded masks
    edge = np.empty((height, width, 8), dtype=bool)
    for k, (dx, dy) in enumerate(zip(_DX.tolist(), _DY.tolist(), strict=True)):
        allowed = enter_p[1 + dy : 1 + dy + height, 1 + dx : 1 + dx + width]
        if k >= 4:
            allowed = (
                allowed & ok_p[1:-1, 1 + dx : 1 + dx + width] & ok_p[1 + dy : 1 + dy + height, 1:-1]
            )
        np.logical_and(rows, allowed, out=edge[:, :, k])
    flat = np.flatnonzero(edge)  # row-major: each cell's moves stay in move order
    indices = ((flat >> 3) + offset[flat & 7]).astype(np.int32)
    indptr = np.zeros(n + 1, dtype=np.int32)
    np.cumsum(np.bincount(flat >> 3, minlength=n), out=indptr[1:])
    graph = csr_matrix((ones[: indices.size], indices, indptr), shape=(n, n))
    order, pred = breadth_first_order(graph, start, directed=True, return_predecessors=True)
    order = order.astype(np.int64)
    parent = pred[order].astype(np.int64)
    parent[0] = -1
    # Depth: BFS appends children in their parents' order, so the parents' positions in the
    # order never decrease and level d + 1 starts at the first cell whose parent is at level d + 1.
    pos = np.empty(n, dtype=np.int64)
    pos[order] = np.arange(order.size)
    up = pos[parent[1:]]
    starts = [0, 1]
    while starts[-1] < order.size:
        starts.append(1 + int(np.searchsorted(up, starts[-1])))
    depth = np.repeat(np.arange(len(starts) - 1), np.diff(starts))
    return order, parent, depth


def bfs(ok, targets, width, height, start, stop_at_targets, gen, g, parent, dist, queue, hits):
    """:func:`.compiled.bfs`: the same buffers filled for the same visited cells, the same hits
    in the same order; ``queue`` gets the visit order."""
    ok = np.asarray(ok, dtype=bool)
    targets = np.asarray(targets, dtype=bool)
    order, par, depth = _order(ok & ~targets, ok | targets, ok, width, height, start)
    is_hit = targets[order]
    is_hit[0] = False  # the start is never entered, so never a hit
    keep = slice(None)
    if stop_at_targets and is_hit.any():
        best = depth[np.argmax(is_hit)]
        is_hit &= depth == best
        keep = slice(None, int(np.searchsorted(depth, best, side="right")))
    order, par, depth = order[keep], par[keep], depth[keep]
    gen[order] = g
    dist[order] = depth
    parent[order] = par
    queue[: order.size] = order
    found = order[is_hit[keep]]
    hits[: found.size] = found
    return int(found.size)


def meeting_bfs(ok, offer_cost, width, height, start):
    """:func:`.compiled.meeting_bfs`: the first cell in BFS order with the lowest score."""
    ok = np.asarray(ok, dtype=bool)
    order, _, depth = _order(ok, ok, ok, width, height, start)
    score = np.maximum(depth.astype(np.float64), offer_cost[order])
    score[0] = offer_cost[start]  # the start scores its offer alone, as in the compiled one
    k = int(np.argmin(score))  # first of the ties: the compiled loop only takes a strict <
    return int(order[k]) if score[k] < np.inf else -1


def frontier(known, safe, width, height):
    """:func:`.compiled.frontier`: unknown cells 8-adjacent to a known safe cell."""
    s = np.zeros((height + 2, width + 2), dtype=bool)
    s[1:-1, 1:-1] = np.asarray(safe, dtype=bool).reshape(height, width)
    near = np.zeros((height, width), dtype=bool)
    for dx, dy in zip(_DX.tolist(), _DY.tolist(), strict=True):
        near |= s[1 + dy : 1 + dy + height, 1 + dx : 1 + dx + width]
    return near.reshape(-1) & ~np.asarray(known, dtype=bool)


def backtrack(parent, goal):
    """:func:`.compiled.backtrack`: path start -> goal (a path is ~100 cells: a Python loop)."""
    path = [int(goal)]
    i = parent[goal]
    while i >= 0:
        path.append(int(i))
        i = parent[i]
    return np.array(path[::-1], dtype=np.int64)


def disk_cells(cell, width, height, dx, dy):
    """:func:`.compiled.disk_cells`: cells at offsets (dx, dy) from ``cell`` on the map."""
    x = cell % width + dx
    y = cell // width + dy
    on = (x >= 0) & (x < width) & (y >= 0) & (y < height)
    return (y * width + x)[on].astype(np.int64)


def observe(cells, passable, known, safe, holders, bit, values, team_seen, accessible):
    """:func:`.compiled.observe`: learn ``cells``, take their data, update the team's coverage."""
    new = np.unique(cells[~known[cells]])  # unique: a repeated cell counts once, as in the loop
    known[new] = True
    safe[new] = passable[new]
    holders[new] |= bit
    first = new[~team_seen[new]]
    team_seen[first] = True
    return int(values[new].sum()), int(np.count_nonzero(accessible[first]))


def unique_data(holders, values, n_robots, base_bit):
    """:func:`.compiled.unique_data`: data held by one robot alone, and the base's data."""
    h = holders.astype(np.int64)
    base = int(values[(h & int(base_bit)) != 0].sum())
    alone = (h != 0) & ((h & (h - 1)) == 0)  # exactly one bit, and not the base's
    robot = np.log2(h[alone]).astype(np.int64)  # exact: h is a power of two below 2**16
    vals = values[alone]
    mine = robot < n_robots
    unique = np.zeros(n_robots, dtype=np.int64)
    np.add.at(unique, robot[mine], vals[mine])
    return unique, base
