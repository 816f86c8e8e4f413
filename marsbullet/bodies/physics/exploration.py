"""Physics body for the exploration mission: the same brain, driven on PyBullet rovers.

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

import numpy as np

from marsbullet.bodies.physics.control import ARRIVED, IDLE, STUCK, TIPPED
from marsbullet.bodies.physics.radio import LONG_RANGE, SHORT_RANGE, RadioSpec
from marsbullet.bodies.physics.world import PhysicsWorld
from marsbullet.brain.exploration.mission import BASE, ExplorationBrain, Mode
from marsbullet.brain.exploration.recorder import ExplorationRecorder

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
        long_range_cells: float,
        line_of_sight: bool = False,
    ) -> None:
        if n_robots > len(SPAWN_OFFSETS):
            raise ValueError(f"at most {len(SPAWN_OFFSETS)} rovers fit on the landing site")
        self.world = world
        self.width = world.frame.width
        s = world.frame.cell_size
        self.sensing_radius = sensing_radius
        self.line_of_sight = line_of_sight
        sx, sy = start_cell
        self.rovers = [world.add_rover((sx + dx, sy + dy)) for dx, dy in SPAWN_OFFSETS[:n_robots]]
        self.base = world.add_station(start_cell)
        self._pass_through_base()
        self.short = RadioSpec(
            "short", range=max(short_range_cells, 0.5) * s, bandwidth=SHORT_RANGE.bandwidth
        )
        long_m = long_range_cells * s if math.isfinite(long_range_cells) else 1e9
        self.long = RadioSpec("long", range=long_m, bandwidth=LONG_RANGE.bandwidth)
        speed = self.rovers[0].limits.max_speed
        # control periods per brain tick: the time to cross one cell at cruise speed
        self.periods_per_tick = max(1, round(s / speed / world.config.control_period))
        self.cells = [self._cell(k) for k in range(n_robots)]
        self._sent: list[tuple[int, ...] | None] = [None] * n_robots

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
        return self.cells[k]

    def _node(self, k: int):
        return self.base if k == BASE else self.rovers[k]

    def short_link(self, a: int, b: int) -> bool:
        return self.world.link_up(self._node(a), self._node(b), self.short)

    def long_link(self, a: int, b: int) -> bool:
        return self.world.link_up(self._node(a), self._node(b), self.long)

    def sensed(self, k: int) -> np.ndarray:
        cells = self.world.cells_in_view(self.rovers[k], self.sensing_radius, self.line_of_sight)
        return (cells[:, 1] * self.width + cells[:, 0]).astype(np.int64)

    # ------------------------------------------------------------------ supervisor
    def _drive(self, brain: ExplorationBrain, k: int) -> None:
        """Hand the rover the next cells of its brain path (only when the plan changed)."""
        if brain.robots[k].mode is Mode.LOST:
            return
        path = brain.path(k, self.cells[k])
        ahead = tuple(itertools.islice(path, LOOKAHEAD_CELLS))
        if ahead == self._sent[k] and self.rovers[k].status not in (ARRIVED, IDLE):
            return
        self._sent[k] = ahead
        rover = self.rovers[k]
        if not ahead:
            rover.stop()
            return
        rover.follow(self.world.cells_to_world([(c % self.width, c // self.width) for c in ahead]))

    def run(self, brain: ExplorationBrain, max_steps: int, recorder: ExplorationRecorder) -> int:
        """Drive until the brain is done or ``max_steps`` brain ticks of sim time have passed."""
        n = len(self.rovers)
        self.world.settle(1.0)
        self.cells = [self._cell(k) for k in range(n)]
        for k in range(n):
            brain.sense(k, self.sensed(k))
        tick = 0
        period = 0
        while not (brain.done or brain.stalled) and tick < max_steps:
            if period % self.periods_per_tick == 0:
                recorder.sample(tick, brain)
            for k in range(n):
                self._drive(brain, k)
            self.world.step()
            period += 1
            for k, rover in enumerate(self.rovers):
                r = brain.robots[k]
                if r.mode is Mode.LOST:
                    continue
                if rover.status == TIPPED:
                    brain.lost(k)
                    continue
                cell = self._cell(k)
                if cell != self.cells[k]:
                    self.cells[k] = cell
                    brain.entered(k, cell, self.sensed(k))
                elif rover.status == STUCK:
                    brain.blocked(k, cell)
                    rover.stop()
                    self._sent[k] = None  # re-issue whatever the brain plans next
            if period % self.periods_per_tick == 0:
                tick += 1
                brain.communicate(tick, self)
        recorder.sample(tick, brain, force=True)
        return tick
