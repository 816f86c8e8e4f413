"""The planner's kernels in numpy: same results as :mod:`.compiled`, without numba.

Loading numba's LLVM costs a process ~110 MB of RSS. The grid body runs tens of thousands of
ticks a second and needs the compiled kernels; a physics run plans a few thousand times in
minutes of ``stepSimulation``, so a millisecond per plan is nothing there and the memory is
worth more (docs/physics.md). Every function here returns exactly what its compiled twin returns —
the same hits in the same order, the same parents, the same tie-breaks —
so a run record does not depend on the backend (tests/brain/test_kernels.py checks it on
random maps).

BFS goes a level at a time: a level's cells are found in the compiled loop's order (frontier
cell by frontier cell, move by move, a cell to the first that reaches it), so the visit order,
every parent and every hit are the same, and it stops where the compiled loop stops. Numpy
only: scipy.sparse.csgraph would add ~10-30 MB of imports to the process.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

# Move order 0-3 straight, 4-7 diagonal: the same as compiled._DX/_DY.
_DX = np.array([1, -1, 0, 0, 1, -1, 1, -1], dtype=np.int64)
_DY = np.array([0, 0, 1, -1, 1, 1, -1, -1], dtype=np.int64)


@lru_cache(maxsize=4)
def _moves(width: int, height: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n, 8) arrays: the cell each move reaches and the two cells a diagonal passes.

    Index ``n`` is a sentinel: an off-map move reaches it (never enterable), and a straight
    move "passes" it (always clear), so one gather tests every rule of ``_neighbour``."""
    n = width * height
    i = np.arange(n, dtype=np.int64)[:, None]
    x, y = i % width, i // width
    nx, ny = x + _DX, y + _DY
    on_map = (nx >= 0) & (nx < width) & (ny >= 0) & (ny < height)
    to = np.where(on_map, ny * width + nx, n)
    diagonal = np.arange(8) >= 4
    pass_a = np.where(on_map & diagonal, y * width + nx, n)
    pass_b = np.where(on_map & diagonal, ny * width + x, n)
    return to, pass_a, pass_b


def _level(
    frontier: np.ndarray, enter_x: np.ndarray, ok_x: np.ndarray, seen: np.ndarray, moves
) -> tuple[np.ndarray, np.ndarray]:
    """One BFS level: the cells first entered from ``frontier`` (in the compiled loop's order:
    frontier cell by frontier cell, move by move; a cell goes to the first that reaches it),
    and their parents. Marks them in ``seen``."""
    to, pass_a, pass_b = moves
    reach = to[frontier]
    allowed = enter_x[reach] & ok_x[pass_a[frontier]] & ok_x[pass_b[frontier]]
    rows, cols = np.nonzero(allowed)  # row-major: the discovery order
    cells = reach[rows, cols]
    fresh = ~seen[cells]
    cells, rows = cells[fresh], rows[fresh]
    _, first = np.unique(cells, return_index=True)
    first.sort()
    cells = cells[first]
    seen[cells] = True
    return cells, frontier[rows[first]]


def _start(ok: np.ndarray, enter: np.ndarray, width: int, height: int, start: int):
    n = width * height
    ok_x = np.append(ok, True)  # the sentinel passes every straight move
    enter_x = np.append(enter, False)  # and is never entered
    seen = np.zeros(n + 1, dtype=bool)
    seen[start] = True
    return ok_x, enter_x, seen, _moves(width, height), np.array([start], dtype=np.int64)


def bfs(
    ok: np.ndarray,
    targets: np.ndarray,
    width: int,
    height: int,
    start: int,
    stop_at_targets: bool,
    gen: np.ndarray,
    g: int,
    parent: np.ndarray,
    dist: np.ndarray,
    queue: np.ndarray,
    hits: np.ndarray,
) -> int:
    """:func:`.compiled.bfs`, a level at a time: the same buffers filled for the same visited
    cells, the same hits in the same order."""
    ok = np.asarray(ok, dtype=bool)
    targets = np.asarray(targets, dtype=bool)
    ok_x, enter_x, seen, moves, frontier = _start(ok, ok | targets, width, height, start)
    gen[start], dist[start], parent[start], queue[0] = g, 0, -1, start
    tail, nhits, depth = 1, 0, 0
    while frontier.size:
        cells, parents = _level(frontier, enter_x, ok_x, seen, moves)
        depth += 1
        gen[cells], dist[cells], parent[cells] = g, depth, parents
        queue[tail : tail + cells.size] = cells
        tail += cells.size
        is_target = targets[cells]
        found = cells[is_target]
        hits[nhits : nhits + found.size] = found
        nhits += found.size
        if stop_at_targets and found.size:
            break  # every target at this depth is in: the compiled loop stops here too
        frontier = cells[~is_target]  # targets are entered, not expanded
    return nhits


def meeting_bfs(ok: np.ndarray, offer_cost: np.ndarray, width: int, height: int, start: int) -> int:
    """:func:`.compiled.meeting_bfs`: the first cell in BFS order with the lowest score."""
    ok = np.asarray(ok, dtype=bool)
    ok_x, enter_x, seen, moves, frontier = _start(ok, ok, width, height, start)
    best = float(offer_cost[start]) if offer_cost[start] < np.inf else np.inf
    best_cell = start if best < np.inf else -1
    depth = 0
    while frontier.size and depth + 1 < best:
        cells, _ = _level(frontier, enter_x, ok_x, seen, moves)
        depth += 1
        if cells.size:
            score = np.maximum(float(depth), offer_cost[cells])
            k = int(np.argmin(score))  # the first of the ties: the compiled loop takes a strict <
            if score[k] < best:
                best, best_cell = float(score[k]), int(cells[k])
        frontier = cells
    return best_cell


def frontier(known: np.ndarray, safe: np.ndarray, width: int, height: int) -> np.ndarray:
    """:func:`.compiled.frontier`: unknown cells 8-adjacent to a known safe cell."""
    s = np.zeros((height + 2, width + 2), dtype=bool)
    s[1:-1, 1:-1] = np.asarray(safe, dtype=bool).reshape(height, width)
    near = np.zeros((height, width), dtype=bool)
    for dx, dy in zip(_DX.tolist(), _DY.tolist(), strict=True):
        near |= s[1 + dy : 1 + dy + height, 1 + dx : 1 + dx + width]
    return near.reshape(-1) & ~np.asarray(known, dtype=bool)


def backtrack(parent: np.ndarray, goal: int) -> np.ndarray:
    """:func:`.compiled.backtrack`: path start -> goal (a path is ~100 cells: a Python loop)."""
    path = [int(goal)]
    i = parent[goal]
    while i >= 0:
        path.append(int(i))
        i = parent[i]
    return np.array(path[::-1], dtype=np.int64)


def disk_cells(cell: int, width: int, height: int, dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """:func:`.compiled.disk_cells`: cells at offsets (dx, dy) from ``cell`` on the map."""
    x = cell % width + dx
    y = cell // width + dy
    on = (x >= 0) & (x < width) & (y >= 0) & (y < height)
    return (y * width + x)[on].astype(np.int64)


def observe(
    cells: np.ndarray,
    passable: np.ndarray,
    known: np.ndarray,
    safe: np.ndarray,
    holders: np.ndarray,
    bit: np.uint16,
    values: np.ndarray,
    team_seen: np.ndarray,
    accessible: np.ndarray,
) -> tuple[int, int]:
    """:func:`.compiled.observe`: learn ``cells``, take their data, update the team's coverage."""
    new = np.unique(cells[~known[cells]])  # unique: a repeated cell counts once, as in the loop
    known[new] = True
    safe[new] = passable[new]
    holders[new] |= bit
    first = new[~team_seen[new]]
    team_seen[first] = True
    return int(values[new].sum()), int(np.count_nonzero(accessible[first]))


def unique_data(
    holders: np.ndarray, values: np.ndarray, n_robots: int, base_bit: np.uint16
) -> tuple[np.ndarray, int]:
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


# --- the learning envs' kernels: plain Python loops, the compiled ones' arithmetic line for
# line (a learning env asks once per decision, not per search step, so speed matters less) ----
def _neighbour(i: int, k: int, ok: np.ndarray, width: int, height: int) -> int:
    x, y = i % width, i // width
    nx, ny = x + int(_DX[k]), y + int(_DY[k])
    if nx < 0 or nx >= width or ny < 0 or ny >= height:
        return -1
    if k >= 4 and not (ok[y * width + nx] and ok[ny * width + x]):
        return -1
    return ny * width + nx


def spread_targets(
    ok: np.ndarray,
    targets: np.ndarray,
    width: int,
    height: int,
    start: int,
    n: int,
    spread: int,
    reach: int,
    gen: np.ndarray,
    g: int,
    dist: np.ndarray,
    queue: np.ndarray,
    out: np.ndarray,
) -> int:
    """:func:`.compiled.spread_targets`: the same BFS, the same rows in ``out``."""
    head, tail = 0, 1
    queue[0] = start
    gen[start] = g
    dist[start] = 0
    taken = 0
    limit = width * height
    while head < tail and taken < n:
        i = int(queue[head])
        head += 1
        if dist[i] >= limit:
            break
        for k in range(8):
            j = _neighbour(i, k, ok, width, height)
            if j < 0 or gen[j] == g or not (ok[j] or targets[j]):
                continue
            gen[j] = g
            dist[j] = dist[i] + 1
            if targets[j]:
                if taken == 0:
                    limit = dist[j] + reach
                far = all(
                    max(
                        abs(int(out[t, 0]) % width - j % width),
                        abs(int(out[t, 0]) // width - j // width),
                    )
                    >= spread
                    for t in range(taken)
                )
                if far and taken < n:
                    out[taken, 0] = j
                    out[taken, 1] = dist[j]
                    taken += 1
                continue
            queue[tail] = j
            tail += 1
    return taken


def local_view(
    known: np.ndarray,
    safe: np.ndarray,
    holders: np.ndarray,
    values: np.ndarray,
    bit: int,
    width: int,
    height: int,
    x: int,
    y: int,
    r: int,
    out: np.ndarray,
) -> None:
    """:func:`.compiled.local_view` with numpy slices: the same crops."""
    out[0], out[1], out[3] = 1.0, 1.0, 0.0  # outside the map: a known wall
    x0, y0 = max(x - r, 0), max(y - r, 0)
    x1, y1 = min(x + r + 1, width), min(y + r + 1, height)
    if x0 >= x1 or y0 >= y1:
        return
    cells = (np.arange(y0, y1)[:, None] * width + np.arange(x0, x1)[None, :]).ravel()
    kn = np.asarray(known)[cells].astype(bool)
    sf = np.asarray(safe)[cells].astype(bool)
    held = (np.asarray(holders)[cells] & bit) != 0
    block = (slice(y0 - (y - r), y1 - (y - r)), slice(x0 - (x - r), x1 - (x - r)))
    shape = (y1 - y0, x1 - x0)
    out[0][block] = np.where(kn, 1.0, 0.0).reshape(shape)
    out[1][block] = np.where(kn & ~sf, 1.0, 0.0).reshape(shape)
    out[3][block] = np.where(held, 0.25 * np.asarray(values)[cells], 0.0).reshape(shape)
