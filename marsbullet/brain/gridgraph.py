"""The grid as a graph: moves, reachability, A* and nearest-target search.

Cells are addressed by flat index ``i = y * W + x``. Moves are 8-connected; a diagonal move is
allowed only when both orthogonal cells it passes are passable (no squeezing between two
obstacles' corners, which a rover body could not do either). A move, straight or diagonal, takes
one tick on the grid body (Moore neighbourhood, as in the paper's Mesa model), so a move costs
the hazard cost of the cell entered; with unit hazard costs A* finds fewest-moves routes.

Pure Python with flat arrays: searches here are short (nearby frontiers, local detours), where
a heap-based A* beats building a compiled graph each call.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable

import numpy as np

# (dx, dy, ticks); diagonals last so ties in search order prefer straight moves.
MOVES: tuple[tuple[int, int, float], ...] = (
    (1, 0, 1.0),
    (-1, 0, 1.0),
    (0, 1, 1.0),
    (0, -1, 1.0),
    (1, 1, 1.0),
    (-1, 1, 1.0),
    (1, -1, 1.0),
    (-1, -1, 1.0),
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
        return self._moves(i, self.passable if passable is None else passable)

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

    def astar(
        self, start: int, goal: int, passable: np.ndarray | None = None, goal_open: bool = False
    ) -> list[int] | None:
        """Cheapest path start -> goal (both included) or None; Chebyshev-distance heuristic.

        With ``goal_open`` the goal may lie off ``passable`` (e.g. an unknown frontier cell the
        robot drives into to look at it)."""
        ok = self.passable if passable is None else passable
        if start == goal:
            return [start]
        if (not ok[goal] and not goal_open) or not ok[start]:
            return None
        w = self.width
        gx, gy = goal % w, goal // w
        cost = self.step_cost
        min_cost = min(cost) if cost else 1.0

        def h(i: int) -> float:
            dx, dy = abs(i % w - gx), abs(i // w - gy)
            return min_cost * max(dx, dy)

        enter = ok
        if goal_open and not ok[goal]:
            enter = ok.copy()
            enter[goal] = True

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
            for j, length in self._moves(i, ok, enter):
                gj = gi + length * cost[j]
                if gj < g.get(j, math.inf):
                    g[j] = gj
                    parent[j] = i
                    heapq.heappush(heap, (gj + h(j), gj, j))
        return None

    def _moves(
        self, i: int, ok: np.ndarray, enter: np.ndarray | None = None
    ) -> Iterable[tuple[int, float]]:
        """Moves out of ``i`` into ``enter`` cells (default ``ok``); corners judged on ``ok``."""
        enter = ok if enter is None else enter
        w, h = self.width, self.height
        x, y = i % w, i // w
        for dx, dy, length in MOVES:
            nx, ny = x + dx, y + dy
            if not (0 <= nx < w and 0 <= ny < h):
                continue
            j = ny * w + nx
            if not enter[j]:
                continue
            if dx and dy and not (ok[y * w + nx] and ok[ny * w + x]):
                continue
            yield j, length

    def nearest(
        self, start: int, passable: np.ndarray, targets: np.ndarray, tie_tol: float = 1e-9
    ) -> tuple[list[int], dict[int, int]]:
        """Target cells at the minimum path cost from ``start`` (all ties), with the search's
        parent map. Targets may be off ``passable``: they are entered but not expanded."""
        cost = self.step_cost
        dist = {start: 0.0}
        parent = {start: -1}
        heap = [(0.0, start)]
        done = set()
        found: list[int] = []
        best = math.inf
        enter = passable | targets
        while heap:
            d, i = heapq.heappop(heap)
            if d > best + tie_tol:
                break
            if i in done:
                continue
            done.add(i)
            if targets[i] and i != start:
                found.append(i)
                best = d
                continue
            if not passable[i] and i != start:
                continue
            for j, length in self._moves(i, passable, enter):
                dj = d + length * cost[j]
                if dj < dist.get(j, math.inf):
                    dist[j] = dj
                    parent[j] = i
                    heapq.heappush(heap, (dj, j))
        return found, parent


def _unwind(parent: dict[int, int], goal: int) -> list[int]:
    path = [goal]
    while parent[path[-1]] != -1:
        path.append(parent[path[-1]])
    path.reverse()
    return path


def path_to(parent: dict[int, int], goal: int) -> list[int]:
    """The path from a search's start to ``goal`` read off its parent map."""
    return _unwind(parent, goal)
