"""Grid body for the exploration mission.

A tick moves every robot one cell (8-connected) along the path its brain gives it; sensing is a
Euclidean disk of ``sensing_radius`` cells around the robot; the short-range link is up within
``short_range`` cells (Euclidean), the long-range link within ``long_range`` cells.
"""

from __future__ import annotations

import math

import numpy as np

from marsbullet.brain import kernels
from marsbullet.brain.exploration.mission import BASE, ExplorationBrain
from marsbullet.brain.exploration.recorder import ExplorationRecorder


class GridExplorationBody:
    """Positions and the geometry of sensing and links on the grid."""

    def __init__(
        self,
        shape: tuple[int, int],
        n_robots: int,
        start: int,
        sensing_radius: float,
        short_range: float,
        long_range: float,
    ) -> None:
        self.height, self.width = shape
        self.base_cell = start
        self.cells = [start] * n_robots
        self.short_range = short_range
        self.long_range = long_range
        r = math.floor(sensing_radius)
        dy, dx = np.mgrid[-r : r + 1, -r : r + 1]
        disk = dx**2 + dy**2 <= sensing_radius**2 + 1e-9
        self._dx, self._dy = dx[disk].astype(np.int64), dy[disk].astype(np.int64)

    def run(self, brain: ExplorationBrain, max_steps: int, recorder: ExplorationRecorder) -> int:
        """Tick until the brain is done (or ``max_steps``); returns the ticks taken.

        A tick: every robot moves one cell along its brain's path and looks around, then the
        brain runs its communication step (exchanges, thresholds, requests)."""
        for k in range(len(self.cells)):  # everyone looks around at the landing site
            brain.sense(k, self.sensed(k))
        steps = 0
        while not (brain.done or brain.stalled) and steps < max_steps:
            recorder.sample(steps, brain)
            steps += 1
            for k in range(len(self.cells)):
                path = brain.path(k, self.cells[k])
                if path:
                    self.move(k, path[0])
                    brain.entered(k, path[0], self.sensed(k))
            brain.communicate(steps, self)
        recorder.sample(steps, brain, force=True)
        return steps

    def position(self, k: int) -> int:
        return BASE if k == BASE else self.cells[k]

    def move(self, k: int, cell: int) -> None:
        here = self.cells[k]
        if (
            max(
                abs(cell % self.width - here % self.width),
                abs(cell // self.width - here // self.width),
            )
            > 1
        ):
            raise RuntimeError(f"robot {k}: brain asked for a jump {here} -> {cell}")
        self.cells[k] = cell

    def sensed(self, k: int) -> np.ndarray:
        """Flat indices of the cells within the sensing radius of robot k."""
        return kernels.disk_cells(self.cells[k], self.width, self.height, self._dx, self._dy)

    def _dist(self, a: int, b: int) -> float:
        ca = self.base_cell if a == BASE else self.cells[a]
        cb = self.base_cell if b == BASE else self.cells[b]
        return math.hypot(ca % self.width - cb % self.width, ca // self.width - cb // self.width)

    def short_link(self, a: int, b: int) -> bool:
        return self._dist(a, b) <= self.short_range

    def long_link(self, a: int, b: int) -> bool:
        return self._dist(a, b) <= self.long_range
