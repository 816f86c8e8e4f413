"""Compiled (numba) breadth-first searches: the planner's hot path (backend ``"numba"``).

On the grid body every move, straight or diagonal, takes one tick, so with unit hazard costs the
cheapest route is the one with the fewest moves and BFS is exact. A 5-robot run plans thousands
of times; compiled BFS keeps each plan to microseconds (pure-Python A* costs ~2 ms on
100 x 100). Move rules match :class:`marsbullet.brain.gridgraph.GridGraph`: 8-connected, a
diagonal needs both orthogonal cells it passes to be passable. ``cache=True`` stores the machine
code next to this file so spawned sweep workers do not recompile.

Masks are flat uint8/bool arrays, index y * width + x.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_DX = np.array([1, -1, 0, 0, 1, -1, 1, -1], dtype=np.int64)
_DY = np.array([0, 0, 1, -1, 1, 1, -1, -1], dtype=np.int64)


@njit(cache=True, inline="always")
def _neighbour(i, k, ok, width, height):
    """Cell reached from ``i`` by move ``k`` (0-3 straight, 4-7 diagonal), or -1 when it is off
    the map or a diagonal would cut between two cells that are not ``ok``."""
    x = i % width
    y = i // width
    nx = x + _DX[k]
    ny = y + _DY[k]
    if nx < 0 or nx >= width or ny < 0 or ny >= height:
        return -1
    if k >= 4 and not (ok[y * width + nx] and ok[ny * width + x]):
        return -1
    return ny * width + nx


@njit(cache=True)
def bfs(ok, targets, width, height, start, stop_at_targets, gen, g, parent, dist, queue, hits):
    """BFS from ``start`` over ``ok`` cells; ``targets`` are entered but never expanded.

    Work buffers are the caller's and are never cleared: a cell counts as visited in this search
    iff ``gen[cell] == g`` (a fresh ``g`` per search), so a search costs what it visits, not the
    map size. Fills parent (-1 at the start) and dist for visited cells; returns the number of
    target cells written to ``hits`` — those at the fewest moves (all ties) when
    ``stop_at_targets``, else every target reached."""
    nhits = 0
    head = 0
    tail = 1
    queue[0] = start
    gen[start] = g
    dist[start] = 0
    parent[start] = -1
    best = -1
    while head < tail:
        i = queue[head]
        head += 1
        d = dist[i]
        if best >= 0 and d >= best:
            break
        for k in range(8):
            j = _neighbour(i, k, ok, width, height)
            if j < 0 or gen[j] == g or not (ok[j] or targets[j]):
                continue
            gen[j] = g
            dist[j] = d + 1
            parent[j] = i
            if targets[j]:
                hits[nhits] = j
                nhits += 1
                if stop_at_targets:
                    best = d + 1
                continue  # targets are entered, not expanded
            queue[tail] = j
            tail += 1
    return nhits


@njit(cache=True)
def spread_targets(ok, targets, width, height, start, n, spread, reach, gen, g, dist, queue, out):
    """Up to ``n`` ``targets`` cells (entered, never expanded) reachable from ``start`` over
    ``ok`` cells, fewest moves first, each at least ``spread`` cells (Chebyshev) from those
    taken before it, at most ``reach`` moves more than the nearest: written to ``out`` as
    (cell, moves) rows; returns how many. A BFS that stops early (a learning env asks at every
    decision); the work buffers are the planner's, with generation stamps as in :func:`bfs`."""
    head = 0
    tail = 1
    queue[0] = start
    gen[start] = g
    dist[start] = 0
    taken = 0
    limit = width * height  # moves: set at the first hit
    while head < tail and taken < n:
        i = queue[head]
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
                far = True
                for t in range(taken):
                    c = out[t, 0]
                    if max(abs(c % width - j % width), abs(c // width - j // width)) < spread:
                        far = False
                        break
                if far and taken < n:
                    out[taken, 0] = j
                    out[taken, 1] = dist[j]
                    taken += 1
                continue
            queue[tail] = j
            tail += 1
    return taken


@njit(cache=True)
def local_view(known, safe, holders, values, bit, width, height, x, y, r, out):
    """Robot-centred (2r+1)^2 crops into ``out`` (4, 2r+1, 2r+1): known, known impassable,
    (channel 2 left alone), data held (value / 4); outside the map counts as a known wall."""
    s = 2 * r + 1
    for cy in range(s):
        my = y - r + cy
        for cx in range(s):
            mx = x - r + cx
            if mx < 0 or my < 0 or mx >= width or my >= height:
                out[0, cy, cx] = 1.0
                out[1, cy, cx] = 1.0
                out[3, cy, cx] = 0.0
                continue
            i = my * width + mx
            kn = known[i]
            out[0, cy, cx] = 1.0 if kn else 0.0
            out[1, cy, cx] = 1.0 if (kn and not safe[i]) else 0.0
            out[3, cy, cx] = 0.25 * values[i] if (holders[i] & bit) != 0 else 0.0


@njit(cache=True)
def meeting_bfs(ok, offer_cost, width, height, start):
    """The offered cell minimising max(moves from ``start``, offer_cost); -1 if none reachable.

    Stops as soon as the BFS depth reaches the best score, since no later cell can beat it."""
    n = width * height
    dist = np.full(n, -1, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    head = 0
    tail = 1
    queue[0] = start
    dist[start] = 0
    best = np.inf
    best_cell = -1
    if offer_cost[start] < np.inf:
        best = offer_cost[start]
        best_cell = start
    while head < tail:
        i = queue[head]
        head += 1
        d = dist[i]
        if d + 1 >= best:
            break
        for k in range(8):
            j = _neighbour(i, k, ok, width, height)
            if j < 0 or dist[j] >= 0 or not ok[j]:
                continue
            dist[j] = d + 1
            queue[tail] = j
            tail += 1
            score = max(float(d + 1), offer_cost[j])
            if score < best:
                best = score
                best_cell = j
    return best_cell


@njit(cache=True)
def frontier(known, safe, width, height):
    """Unknown cells 8-adjacent to a known safe cell."""
    n = width * height
    out = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        if not safe[i]:
            continue
        x = i % width
        y = i // width
        for k in range(8):
            nx = x + _DX[k]
            ny = y + _DY[k]
            if 0 <= nx < width and 0 <= ny < height:
                j = ny * width + nx
                if not known[j]:
                    out[j] = True
    return out


@njit(cache=True)
def backtrack(parent, goal):
    """Path start -> goal from a BFS parent array."""
    length = 1
    i = goal
    while parent[i] >= 0:
        i = parent[i]
        length += 1
    path = np.empty(length, dtype=np.int64)
    i = goal
    for k in range(length - 1, -1, -1):
        path[k] = i
        i = parent[i]
    return path


@njit(cache=True)
def disk_cells(cell, width, height, dx, dy):
    """Flat indices of the cells at offsets (dx, dy) from ``cell`` that lie on the map."""
    x0 = cell % width
    y0 = cell // width
    out = np.empty(dx.size, dtype=np.int64)
    n = 0
    for k in range(dx.size):
        x = x0 + dx[k]
        y = y0 + dy[k]
        if 0 <= x < width and 0 <= y < height:
            out[n] = y * width + x
            n += 1
    return out[:n]


@njit(cache=True)
def observe(cells, passable, known, safe, holders, bit, values, team_seen, accessible):
    """A robot sees ``cells``: learn their hazard, take their data, update the team's coverage.

    Fused for speed (it runs at every cell a robot enters). Returns (data gained from cells new
    to this robot, cells new to the team that count for completion)."""
    gained = 0
    new_accessible = 0
    for c in cells:
        if known[c]:
            continue
        known[c] = True
        safe[c] = passable[c]
        holders[c] |= bit
        gained += values[c]
        if not team_seen[c]:
            team_seen[c] = True
            if accessible[c]:
                new_accessible += 1
    return gained, new_accessible


@njit(cache=True)
def unique_data(holders, values, n_robots, base_bit):
    """(n_robots,) data held by that robot alone, and the data the base holds, in one pass
    (sampled every few ticks of every run: numpy's masks and bincount cost several passes)."""
    unique = np.zeros(n_robots, dtype=np.int64)
    base = 0
    for c in range(holders.size):
        h = holders[c]
        if h == 0:
            continue
        if h & base_bit:
            base += values[c]
        elif h & (h - 1) == 0:  # exactly one robot's bit
            k = 0
            while h > 1:
                h >>= 1
                k += 1
            if k < n_robots:  # no bounds checks in compiled code: never write past the end
                unique[k] += values[c]
    return unique, base
