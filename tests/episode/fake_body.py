"""A scripted exploration body for tests: grid moves, walls that block, robots that get lost.

Shared by the loop tests and the conformance suite (it must pass the same contract as the real
bodies). Everything is explicit: a ``walls`` set of flat cells the robots bump into (reported
BLOCKED), a ``lose_at`` map robot -> substep at which it reports LOST.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from marsbullet.brain.exploration.body import BASE, BodyReport, Report


class FakeExplorationBody:
    def __init__(
        self,
        shape: tuple[int, int],
        n_robots: int,
        start: int,
        radius: int = 1,
        walls: Sequence[int] = (),
        lose_at: dict[int, int] | None = None,
        short_range: float = 2.0,
        substeps_per_tick: int = 1,
    ) -> None:
        self.height, self.width = shape
        self.n_robots = n_robots
        self.substeps_per_tick = substeps_per_tick
        self.base_cell = start
        self.cells = [start] * n_robots
        self.radius = radius
        self.walls = set(walls)
        self.lose_at = dict(lose_at or {})
        self.short_range = short_range
        self.substeps = 0
        self.calls: list[str] = []  # the call order, for the loop tests
        self._next: list[int | None] = [None] * n_robots
        self._halted = [False] * n_robots

    def start(self) -> None:
        self.calls.append("start")

    def position(self, k: int) -> int:
        return self.base_cell if k == BASE else self.cells[k]

    def sensed(self, k: int) -> np.ndarray:
        x0, y0 = self.cells[k] % self.width, self.cells[k] // self.width
        out = [
            y * self.width + x
            for y in range(max(0, y0 - self.radius), min(self.height, y0 + self.radius + 1))
            for x in range(max(0, x0 - self.radius), min(self.width, x0 + self.radius + 1))
        ]
        return np.array(out, dtype=np.int64)

    def command(self, k: int, path: Sequence[int]) -> None:
        self.calls.append(f"command{k}")
        self._next[k] = None if self._halted[k] or not path else path[0]

    def advance(self) -> list[BodyReport]:
        self.calls.append("advance")
        self.substeps += 1
        reports = []
        for k in range(self.n_robots):
            if self._halted[k]:
                continue
            if self.lose_at.get(k) == self.substeps:
                reports.append(BodyReport(Report.LOST, k, self.cells[k]))
                continue
            cell = self._next[k]
            self._next[k] = None
            if cell is None:
                continue
            if cell in self.walls:
                reports.append(BodyReport(Report.BLOCKED, k, cell))
                continue
            self.cells[k] = cell
            reports.append(BodyReport(Report.ENTERED, k, cell))
        return reports

    def halt(self, k: int) -> None:
        self._halted[k] = True
        self._next[k] = None

    def cost_map(self) -> None:
        return None  # the run's hazard-level costs: a grid move is a tick whatever the level

    def moves(self) -> None:
        return None  # a grid move is a cell entered: the brain's count

    def _dist(self, a: int, b: int) -> float:
        ca, cb = self.position(a), self.position(b)
        return math.hypot(ca % self.width - cb % self.width, ca // self.width - cb // self.width)

    def short_link(self, a: int, b: int) -> bool:
        return self._dist(a, b) <= self.short_range

    def long_link(self, a: int, b: int) -> bool:
        return True

    def pose(self, k: int) -> tuple[float, float, float, float]:
        c = self.cells[k]
        return (c % self.width + 0.5, c // self.width + 0.5, 0.0, 0.0)
