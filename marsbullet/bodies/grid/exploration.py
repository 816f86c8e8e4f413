"""Grid body for the exploration mission (implements ``ExplorationBody``).

A tick moves every robot one cell (8-connected) along the path its brain gives it; sensing is a
Euclidean disk of ``sensing_radius`` cells around the robot; the short-range link is up within
``short_range`` cells (Euclidean), the long-range link within ``long_range`` cells (None:
unlimited). The base station stands on the start cell.

With a link model (:class:`marsbullet.terrain.link.LinkModel`, any radio but the paper's) a link
in range is up only if the model says so for the two cells, from the heights the physics body
drives on: the same decision the physics body takes for the same cells.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from marsbullet.brain.exploration.body import BASE, BodyReport, Report
from marsbullet.brain.kernels import load
from marsbullet.terrain.link import LONG, SHORT, LinkModel

ENTERED = Report.ENTERED
SQRT2 = math.sqrt(2.0)


class GridExplorationBody:
    """Positions and the geometry of sensing and links on the grid."""

    substeps_per_tick = 1

    def __init__(
        self,
        shape: tuple[int, int],
        n_robots: int,
        start: int,
        sensing_radius: float,
        short_range: float,
        long_range: float | None,
        links: LinkModel | None = None,
        model_links: tuple[bool, bool] = (True, True),
    ) -> None:
        self.height, self.width = shape
        self.n_robots = n_robots
        self.base_cell = start
        self.cells = [start] * n_robots
        self.short_range = short_range
        self.long_range = math.inf if long_range is None else long_range
        # the radio model of each link (None: range only, the paper's)
        self.links = links
        self._short_model = links if links is not None and model_links[0] else None
        self._long_model = links if links is not None and model_links[1] else None
        if links is not None:
            self._ups = (links.ups(SHORT), links.ups(LONG))
            self._codes = links.codes
        self._next: list[int | None] = [None] * n_robots
        self._halted = [False] * n_robots
        # [cells] length of each robot's path, sqrt(2) a diagonal step: what a physics rover
        # driving the same cells covers (a grid move is one cell entered, diagonal or not)
        self.path_length = [0.0] * n_robots
        r = math.floor(sensing_radius)
        dy, dx = np.mgrid[-r : r + 1, -r : r + 1]
        disk = dx**2 + dy**2 <= sensing_radius**2 + 1e-9
        self._dx, self._dy = dx[disk].astype(np.int64), dy[disk].astype(np.int64)
        # the grid body is the fast path: always the compiled kernels (missions.exploration.KERNELS)
        self._disk_cells = load("numba").disk_cells

    # ------------------------------------------------------------------ ExplorationBody
    def start(self) -> None:
        """Robots stand on the start cell (the landing site) from the beginning."""

    def command(self, k: int, path: Sequence[int]) -> None:
        self._next[k] = path[0] if path and not self._halted[k] else None

    def advance(self) -> list[BodyReport]:
        """Every commanded robot steps one cell."""
        reports = []
        nxt = self._next
        for k, cell in enumerate(nxt):
            if cell is not None:
                nxt[k] = None
                self.move(k, cell)
                reports.append(BodyReport(ENTERED, k, cell))
        return reports

    def halt(self, k: int) -> None:
        self._halted[k] = True
        self._next[k] = None

    def cost_map(self) -> None:
        return None  # the run's hazard-level costs: a grid move is a tick whatever the level

    def moves(self) -> None:
        return None  # a grid move is a cell entered: the brain's count

    # ------------------------------------------------------------------ LinkOracle
    def position(self, k: int) -> int:
        return self.base_cell if k == BASE else self.cells[k]

    def move(self, k: int, cell: int) -> None:
        here = self.cells[k]
        if self._halted[k]:
            raise RuntimeError(f"robot {k} is halted and cannot move")
        if (
            max(
                abs(cell % self.width - here % self.width),
                abs(cell // self.width - here // self.width),
            )
            > 1
        ):
            raise RuntimeError(f"robot {k}: brain asked for a jump {here} -> {cell}")
        diagonal = (
            cell % self.width != here % self.width and cell // self.width != here // self.width
        )
        self.path_length[k] += SQRT2 if diagonal else (1.0 if cell != here else 0.0)
        self.cells[k] = cell

    def sensed(self, k: int) -> np.ndarray:
        """Flat indices of the cells within the sensing radius of robot k."""
        return self._disk_cells(self.cells[k], self.width, self.height, self._dx, self._dy)

    def _dist(self, a: int, b: int) -> float:
        # inline, not position(): the brain asks for links thousands of times a run
        ca = self.base_cell if a == BASE else self.cells[a]
        cb = self.base_cell if b == BASE else self.cells[b]
        return math.hypot(ca % self.width - cb % self.width, ca // self.width - cb // self.width)

    def endpoint(self, k: int) -> int:
        """Robot k's (or the base's) antenna as a link-model endpoint."""
        return 2 * self.base_cell + 1 if k == BASE else 2 * self.cells[k]

    def short_link(self, a: int, b: int) -> bool:
        if self._short_model is not None:
            return self._modelled(SHORT, a, b, self.short_range)
        return self._dist(a, b) <= self.short_range

    def long_link(self, a: int, b: int) -> bool:
        if self._long_model is not None:
            return self._modelled(LONG, a, b, self.long_range)
        return self._dist(a, b) <= self.long_range

    def _modelled(self, radio: int, a: int, b: int, reach: float) -> bool:
        """In range, and up in the link model (inline: a cached check is one dict lookup)."""
        w = self.width
        if a == BASE:
            ca = self.base_cell
            ea = 2 * ca + 1
        else:
            ca = self.cells[a]
            ea = 2 * ca
        if b == BASE:
            cb = self.base_cell
            eb = 2 * cb + 1
        else:
            cb = self.cells[b]
            eb = 2 * cb
        if math.hypot(ca % w - cb % w, ca // w - cb // w) > reach:
            return False
        up = self._ups[radio].get(ea * self._codes + eb if ea <= eb else eb * self._codes + ea)
        return self.links.up(radio, ea, eb) if up is None else up

    def short_rate(self, a: int, b: int) -> float:
        """[bytes/s] the short link carries between a and b (the link model's throughput)."""
        if self.links is None:
            raise RuntimeError("the paper's links have no throughput: exchanges are instant")
        return self.links.throughput(SHORT, self.endpoint(a), self.endpoint(b)) / 8.0

    def pose(self, k: int) -> tuple[float, float, float, float]:
        """(x, y, z, yaw) of robot k in cell units (cell centre), for traces."""
        c = self.cells[k]
        return (c % self.width + 0.5, c // self.width + 0.5, 0.0, 0.0)
