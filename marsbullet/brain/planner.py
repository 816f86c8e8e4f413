"""Route planning for the brain: one interface, two engines.

With unit hazard costs (the default: one move = one tick whatever the terrain) every query is a
BFS of the chosen kernel backend (:mod:`marsbullet.brain.kernels`: compiled or numpy, the same
answers); with weighted hazard costs it falls back to the heap-based A*/Dijkstra of
:class:`marsbullet.brain.gridgraph.GridGraph`. Masks are flat (index y * W + x); returned paths
include the start cell.
"""

from __future__ import annotations

import numpy as np

from marsbullet.brain.gridgraph import GridGraph, path_to
from marsbullet.brain.kernels import Backend, load


class Planner:
    def __init__(
        self, shape: tuple[int, int], step_cost: np.ndarray, kernels: Backend = "numba"
    ) -> None:
        self.shape = shape
        self._k = load(kernels)
        self.height, self.width = shape
        finite = step_cost[np.isfinite(step_cost)]
        self.unit = bool(finite.size == 0 or np.all(finite == 1.0))
        self.graph = GridGraph(np.isfinite(step_cost).reshape(shape), step_cost)
        n = self.width * self.height
        self._none = np.zeros(n, dtype=bool)
        # BFS work buffers, reused across searches (see kernels.bfs: generation stamps).
        self._gen = np.zeros(n, dtype=np.int64)
        self._g = 0
        self._parent = np.empty(n, dtype=np.int64)
        self._dist = np.empty(n, dtype=np.int64)
        self._queue = np.empty(n, dtype=np.int64)
        self._hits = np.empty(n, dtype=np.int64)

    def _bfs(self, start: int, safe: np.ndarray, targets: np.ndarray, stop: bool = True) -> int:
        """Run one BFS into the work buffers; returns the number of hits."""
        self._g += 1
        return self._k.bfs(
            safe,
            targets,
            self.width,
            self.height,
            start,
            stop,
            self._gen,
            self._g,
            self._parent,
            self._dist,
            self._queue,
            self._hits,
        )

    def _visited(self, cell: int) -> bool:
        return bool(self._gen[cell] == self._g)

    def route(self, start: int, goal: int, safe: np.ndarray) -> list[int] | None:
        """Cheapest route over ``safe`` cells, or None."""
        if start == goal:
            return [start]
        if not (safe[goal] and safe[start]):
            return None
        return self.route_into(start, goal, safe)

    def route_into(self, start: int, goal: int, safe: np.ndarray) -> list[int] | None:
        """Route over ``safe`` cells whose last step enters ``goal`` (which may be unknown)."""
        if start == goal:
            return [start]
        if not self.unit:
            return self.graph.astar(start, goal, safe, goal_open=True)
        targets = self._none.copy()
        targets[goal] = True
        self._bfs(start, safe, targets)
        return self._k.backtrack(self._parent, goal).tolist() if self._visited(goal) else None

    def nearest(
        self, start: int, safe: np.ndarray, targets: np.ndarray, rng: np.random.Generator
    ) -> list[int] | None:
        """Route to a random one of the nearest ``targets`` (which may lie off ``safe``)."""
        if self.unit:
            ties = self._hits[: self._bfs(start, safe, targets)].tolist()
        else:
            ties, parent_map = self.graph.nearest(start, safe, targets)
        if not ties:
            return None
        goal = ties[int(rng.integers(len(ties)))] if len(ties) > 1 else ties[0]
        if self.unit:
            return self._k.backtrack(self._parent, goal).tolist()
        return path_to(parent_map, goal)

    def spread_targets(
        self, start: int, safe: np.ndarray, targets: np.ndarray, n: int, spread: int, reach: int
    ) -> np.ndarray:
        """(<= n, 2) ``targets`` cells reachable over ``safe`` (entered, not crossed) and their
        moves, nearest first, each ``spread`` cells from those before, within ``reach`` moves
        more than the nearest (moves whatever the step costs): :func:`kernels.spread_targets`."""
        self._g += 1
        out = np.empty((n, 2), dtype=np.int64)
        got = self._k.spread_targets(
            safe, targets, self.width, self.height, start, n, spread, reach,
            self._gen, self._g, self._dist, self._queue, out,
        )  # fmt: skip
        return out[:got]

    def reachable(self, start: int, safe: np.ndarray) -> np.ndarray:
        """Flat mask of cells reachable from ``start``."""
        self._bfs(start, safe, self._none, stop=False)
        return self._gen == self._g

    def moves_from(self, start: int, safe: np.ndarray) -> np.ndarray:
        """Moves from ``start`` to every cell over ``safe`` cells (-1: not reachable)."""
        self._bfs(start, safe, self._none, stop=False)
        return np.where(self._gen == self._g, self._dist, -1)

    def frontier(self, known: np.ndarray, safe: np.ndarray) -> np.ndarray:
        """Unknown cells bordering known safe cells."""
        return self._k.frontier(known, safe, self.width, self.height)

    def best_meeting(self, start: int, safe: np.ndarray, offers: dict[int, float]) -> int | None:
        """Offered cell minimising max(own moves, offered cost) over ``safe`` cells (moves)."""
        cost = np.full(safe.size, np.inf)
        cost[list(offers)] = list(offers.values())
        cell = int(self._k.meeting_bfs(safe, cost, self.width, self.height, start))
        return None if cell < 0 else cell
