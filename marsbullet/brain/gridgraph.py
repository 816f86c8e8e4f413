"""The grid as a graph: moves, reachability, A* and nearest-target search.

Cells are addressed by flat index ``i = y * W + x``. Moves are 8-connected; a diagonal move is
allowed only when both orthogonal cells it passes are passable (no squeezing between two
obstacles' corners, which a rover body could not do either). Step cost is geometric length
(1 or sqrt 2) times the hazard cost of the cell entered, so planned routes are the shortest
*safe* routes; with unit hazard costs A* is exact shortest path in metres.

Pure Python with flat arrays: searches here are short (nearby frontiers, local detours), where
a heap-based A* beats building a compiled graph each call.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable

import numpy as np

SQRT2 = math.sqrt(2.0)
# (dx, dy, length); diagonals last so ties in BFS order prefer straight moves.
MOVES: tuple[tuple[int, int, float], ...] = (
    (1, 0, 1.0),
    (-1, 0, 1.0),
    (0, 1, 1.0),
    (0, -1, 1.0),
    (1, 1, SQRT2),
    (-1, 1, SQRT2),
    (1, -1, SQRT2),
    (-1, -1, SQRT2),
)


class GridGraph:
    """Neighbourhood structure of a W x H grid with a passability mask.

    ``passable`` is read live (not copied), so a robot's knowledge-limited graph can be a view
    over an array that grows as it explores.
    """

    def __init__(self, passable: np.ndarray, step_cost: np.ndarray | None = None) -> None:
        self.height, self.width = passable.shape
        self.passable = passable.reshape(-1)
        self.step_cost = (
            np.ones(self.passable.size) if step_cost is None else step_cost.reshape(-1)
        ).tolist()

    def neighbours(self, i: int, passable: np.ndarray | None = None) -> Iterable[tuple[int, float]]:
        """(j, length) for each legal move out of cell i over ``passable`` (default: own mask)."""
        ok = self.passable if passable is None else passable
        w, h = self.width, self.height
        x, y = i % w, i // w
        for dx, dy, length in MOVES:
            nx, ny = x + dx, y + dy
            if not (0 <= nx < w and 0 <= ny < h):
                continue
            j = ny * w + nx
            if not ok[j]:
                continue
            if dx and dy and not (ok[y * w + nx] and ok[ny * w + x]):
                continue
            yield j, length

    # ------------------------------------------------------------------ searches

    def reachable(self, start: int, passable: np.ndarray | None = None) -> np.ndarray:
        """Boolean (H*W,) mask of cells reachable from ``start``."""
        ok = self.passable if passable is None else passable
        seen = np.zeros(ok.size, dtype=bool)
        if not ok[start]:
            return seen
        seen[start] = True
        stack = [start]
        while stack:
            i = stack.pop()
            for j, _ in self.neighbours(i, ok):
                if not seen[j]:
                    seen[j] = True
                    stack.append(j)
        return seen

    def astar(self, start: int, goal: int, passable: np.ndarray | None = None) -> list[int] | None:
        """Cheapest path start -> goal (both included) or None; octile-distance heuristic."""
        ok = self.passable if passable is None else passable
        if start == goal:
            return [start]
        if not ok[goal] or not ok[start]:
            return None
        w = self.width
        gx, gy = goal % w, goal // w
        cost = self.step_cost
        min_cost = min(cost) if cost else 1.0

        def h(i: int) -> float:
            dx, dy = abs(i % w - gx), abs(i // w - gy)
            return min_cost * (max(dx, dy) + (SQRT2 - 1.0) * min(dx, dy))

        g = {start: 0.0}
        parent = {start: -1}
        heap = [(h(start), 0.0, start)]
        closed = set()
        while heap:
            _, gi, i = heapq.heappop(heap)
            if i in closed:
                continue
            if i == goal:
                return _unwind(parent, goal)
            closed.add(i)
            for j, length in self.neighbours(i, ok):
                gj = gi + length * cost[j]
                if gj < g.get(j, math.inf):
                    g[j] = gj
                    parent[j] = i
                    heapq.heappush(heap, (gj + h(j), gj, j))
        return None

    def dijkstra(
        self,
        start: int,
        passable: np.ndarray | None = None,
        targets: np.ndarray | None = None,
        max_cost: float = math.inf,
    ) -> tuple[dict[int, float], dict[int, int], int]:
        """Costs from ``start``; stops at the first cell with ``targets[j]`` true (returned as the
        third element, -1 if none). Cells in ``targets`` need not be passable: they are reached but
        not expanded (frontier cells are unknown, hence not on the robot's passable map)."""
        ok = self.passable if passable is None else passable
        cost = self.step_cost
        dist = {start: 0.0}
        parent = {start: -1}
        heap = [(0.0, start)]
        done = set()
        w, h = self.width, self.height
        while heap:
            d, i = heapq.heappop(heap)
            if i in done:
                continue
            done.add(i)
            if targets is not None and targets[i] and i != start:
                return dist, parent, i
            if d > max_cost:
                break
            if not ok[i] and i != start:
                continue
            x, y = i % w, i // w
            for dx, dy, length in MOVES:
                nx, ny = x + dx, y + dy
                if not (0 <= nx < w and 0 <= ny < h):
                    continue
                j = ny * w + nx
                enter = ok[j] or (targets is not None and targets[j])
                if not enter:
                    continue
                if dx and dy and not (ok[y * w + nx] and ok[ny * w + x]):
                    continue
                dj = d + length * cost[j]
                if dj < dist.get(j, math.inf):
                    dist[j] = dj
                    parent[j] = i
                    heapq.heappush(heap, (dj, j))
        return dist, parent, -1


def _unwind(parent: dict[int, int], goal: int) -> list[int]:
    path = [goal]
    while parent[path[-1]] != -1:
        path.append(parent[path[-1]])
    path.reverse()
    return path


def path_to(parent: dict[int, int], goal: int) -> list[int]:
    """The path from a search's start to ``goal`` read off its parent map."""
    return _unwind(parent, goal)
