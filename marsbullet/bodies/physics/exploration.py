"""Physics body for the exploration mission (implements ``ExplorationBody``).

The supervisor maps the brain's grid plans onto wheel control and reports back what the rovers
physically did:

* brain path (cells) -> :meth:`Rover.follow` over the next few cell centres (pure pursuit);
* the rover's real pose entering a new cell -> ``brain.entered`` with the cells in view of its
  real position (optionally only those in line of sight over the terrain);
* stuck (no progress) -> ``brain.blocked``: the cell is learnt as undrivable and re-planned;
  tipped over -> ``brain.lost``: the robot, and the data only it held, are gone;
* links: both radios need range and line of sight between antenna links (raycasts on the
  heightfield the wheels drive on); ranges are the grid's, in cells, times the cell size, so the
  two bodies compare like for like.

One brain tick is the time a rover needs to cross a cell at cruise speed, so the brain's
tick-based settings (retry interval, meeting deadlines) and the ``steps`` metric keep their
meaning across bodies.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

from marsbullet.bodies.physics.control import ARRIVED, IDLE, STUCK, TIPPED
from marsbullet.bodies.physics.radio import LONG_RANGE, SHORT_RANGE, RadioSpec
from marsbullet.bodies.physics.world import PhysicsWorld
from marsbullet.brain.exploration.body import BASE, BodyReport, Report

LOOKAHEAD_CELLS = 3  # cell centres handed to the follower at once: smooth pure pursuit
# Robots land on distinct cells of the cleared 5 x 5 landing site (a rover fills a cell).
SPAWN_OFFSETS = [
    (dx, dy)
    for r in (0, 1, 2)
    for dx in range(-r, r + 1)
    for dy in range(-r, r + 1)
    if max(abs(dx), abs(dy)) == r
]


class PhysicsExplorationBody:
    """Positions, sensing and links of ``n_robots`` PyBullet rovers for the exploration brain."""

    def __init__(
        self,
        world: PhysicsWorld,
        n_robots: int,
        start_cell: tuple[int, int],
        sensing_radius: float,
        short_range_cells: float,
        long_range_cells: float | None,
        line_of_sight: bool = False,
        radio_line_of_sight: bool = True,
    ) -> None:
        if n_robots > len(SPAWN_OFFSETS):
            raise ValueError(f"at most {len(SPAWN_OFFSETS)} rovers fit on the landing site")
        self.world = world
        self.width = world.frame.width
        s = world.frame.cell_size
        self.sensing_radius = sensing_radius
        self.line_of_sight = line_of_sight
        self.radio_line_of_sight = radio_line_of_sight  # False: radios need range only
        sx, sy = start_cell
        self.rovers = [world.add_rover((sx + dx, sy + dy)) for dx, dy in SPAWN_OFFSETS[:n_robots]]
        self.base = world.add_station(start_cell)
        self._pass_through_base()
        self.short = RadioSpec(
            "short", range=max(short_range_cells, 0.5) * s, bandwidth=SHORT_RANGE.bandwidth
        )
        unlimited = long_range_cells is None or not math.isfinite(long_range_cells)
        long_m = 1e9 if unlimited else long_range_cells * s
        self.long = RadioSpec("long", range=long_m, bandwidth=LONG_RANGE.bandwidth)
        speed = self.rovers[0].limits.max_speed
        # control periods per brain tick: the time to cross one cell at cruise speed
        self.substeps_per_tick = max(1, round(s / speed / world.config.control_period))
        self.n_robots = n_robots
        self.base_cell = start_cell[1] * self.width + start_cell[0]
        self.cells = [self._cell(k) for k in range(n_robots)]
        self._sent: list[tuple[int, ...] | None] = [None] * n_robots
        self._halted = [False] * n_robots
        self._substep = 0  # control periods run so far
        self._stalled_until = [0] * n_robots  # substep a stalled motor turns again (faults)

    def _pass_through_base(self) -> None:
        """Rovers do not collide with the base station's mast: on the grid the base shares its
        cell with passing robots, and routes to the base end on its cell."""
        c = self.world.client
        for rover in self.rovers:
            for a in range(-1, c.getNumJoints(self.base.body)):
                for b in range(-1, c.getNumJoints(rover.body)):
                    c.setCollisionFilterPair(self.base.body, rover.body, a, b, 0)

    # ------------------------------------------------------------------ LinkOracle
    def _cell(self, k: int) -> int:
        x, y = self.rovers[k].cell
        return y * self.width + x

    def position(self, k: int) -> int:
        return self.base_cell if k == BASE else self.cells[k]

    def _node(self, k: int):
        return self.base if k == BASE else self.rovers[k]

    def short_link(self, a: int, b: int) -> bool:
        return self._link(a, b, self.short)

    def long_link(self, a: int, b: int) -> bool:
        return self._link(a, b, self.long)

    def _link(self, a: int, b: int, radio: RadioSpec) -> bool:
        na, nb = self._node(a), self._node(b)
        if self.radio_line_of_sight:
            return self.world.link_up(na, nb, radio)
        return math.dist(na.antenna_position(), nb.antenna_position()) <= radio.range

    def sensed(self, k: int) -> np.ndarray:
        cells = self.world.cells_in_view(self.rovers[k], self.sensing_radius, self.line_of_sight)
        return (cells[:, 1] * self.width + cells[:, 0]).astype(np.int64)

    # ------------------------------------------------------------------ ExplorationBody
    def start(self) -> None:
        """Let the rovers settle on the ground, then read their cells."""
        self.world.settle(1.0)
        self.cells = [self._cell(k) for k in range(self.n_robots)]

    def command(self, k: int, path: Sequence[int]) -> None:
        """Hand the rover the next cells of its brain path (only when the plan changed)."""
        if self._halted[k] or self._substep < self._stalled_until[k]:
            return
        ahead = tuple(itertools.islice(path, LOOKAHEAD_CELLS))
        rover = self.rovers[k]
        if ahead == self._sent[k] and rover.status not in (ARRIVED, IDLE):
            return
        self._sent[k] = ahead
        if not ahead:
            rover.stop()
            return
        rover.follow(self.world.cells_to_world([(c % self.width, c // self.width) for c in ahead]))

    def advance(self) -> list[BodyReport]:
        """One control period of physics; report cell entries, stuck and tipped rovers."""
        self.world.step()
        self._substep += 1
        reports = []
        for k, rover in enumerate(self.rovers):
            if self._halted[k]:
                continue
            if rover.status == TIPPED:
                reports.append(BodyReport(Report.LOST, k, self.cells[k]))
                continue
            cell = self._cell(k)
            if cell != self.cells[k]:
                self.cells[k] = cell
                reports.append(BodyReport(Report.ENTERED, k, cell))
            elif rover.status == STUCK:
                reports.append(BodyReport(Report.BLOCKED, k, cell))
                rover.stop()
                self._sent[k] = None  # re-issue whatever the brain plans next
        return reports

    def stall(self, k: int, ticks: int) -> None:
        """Fault injection: the wheels stop for ``ticks`` brain ticks (a stuck motor); then the
        rover takes up whatever the brain plans. Not reported as blocked: the terrain is fine."""
        self._stalled_until[k] = self._substep + ticks * self.substeps_per_tick
        self.rovers[k].stop()
        self._sent[k] = None

    def halt(self, k: int) -> None:
        """The rover is out of the mission: wheels stop for good."""
        self._halted[k] = True
        self.rovers[k].stop()

    def pose(self, k: int) -> tuple[float, float, float, float]:
        """(x, y, z, yaw) of rover k in world metres, for traces."""
        p = self.rovers[k].pose
        return (p.x, p.y, p.z, p.yaw)
