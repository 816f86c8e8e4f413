"""Physics body for the anomaly mission (implements ``AnomalyBody``): PyBullet rovers.

The brain's neighbour move becomes a drive to the neighbouring cell's centre (pure pursuit);
:meth:`PhysicsAnomalyBody.advance` steps the world until every commanded rover has arrived,
got stuck or tipped, or the step's time budget ran out, and returns the real simulated time —
so a moving devil moves while the rovers drive. Each rover's mast-mounted field mill samples
the same :class:`~marsbullet.fields.base.Field` as the grid body, at its real 3-D position and
the real time, through the same instrument model and per-robot streams.

Readings handed to the brain:

* ``per_cell`` (default): one per step, the mill's sample at the end of the step, at the mast's
  real position — the grid body's one-reading-per-cell, with real positions and times;
* ``track``: every mill sample taken during the step (at the mill's rate, e.g. 20 Hz).

With ``listen_seconds`` (the array strategy's standing mills): a rover commanded the move
``(0, 0)`` is parked — it is not driven (so it stays frozen, out of the contact world) and
hands the brain every mill sample of the step, as the grid body's ``listen_rate`` does; and a
step in which no rover drives still lasts ``listen_seconds`` of simulated time (without it the
world's clock stands still when nobody drives, and parked mills would never sample).

Differences from the grid body (docs/anomaly.md): a robot's cell is the cell its real pose is
in (the target cell unless the drive failed); moves onto impassable (hazard 5) cells are not
offered; rovers do not collide with each other (the paper's robots may share a cell).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

from marsbullet.bodies.physics.control import (
    DRIVING,
    FELL,
    RECOVER_DISTANCE,
    RECOVER_SPEED,
    RECOVER_TIME,
    STUCK,
    TIPPED,
    DriveLimits,
)
from marsbullet.bodies.physics.sensors import MillSpec
from marsbullet.bodies.physics.world import PhysicsWorld
from marsbullet.brain.anomaly.body import FieldReading
from marsbullet.brain.anomaly.policy import allowed_moves

ReadingMode = Literal["per_cell", "track"]


class ShiftedClock:
    """A field seen on the world's clock, which runs ``t0`` s ahead of the mission's clock
    (the settling time before the first step): the mission's t = 0 is the world's ``t0``.
    While the rovers settle the field holds its t = 0 state, so the mill's lag has converged
    by the first reading."""

    def __init__(self, field, t0: float) -> None:
        self.field, self.t0 = field, t0

    def value(self, points: np.ndarray, t: float) -> np.ndarray:
        return self.field.value(points, max(t - self.t0, 0.0))


class PhysicsAnomalyBody:
    """``len(starts)`` rovers on ``world``, read through their field mills."""

    def __init__(
        self,
        world: PhysicsWorld,
        starts: Sequence[tuple[int, int]],
        passable: np.ndarray,
        mill: MillSpec,
        readings: ReadingMode = "per_cell",
        max_speed: float = 0.2,
        step_timeout: float = 30.0,
        settle: float = 1.0,
        listen_seconds: float | None = None,
    ) -> None:
        self.world = world
        self.passable = np.asarray(passable, dtype=bool)  # (H, W), [y, x]
        self.height, self.width = self.passable.shape
        self.mode = readings
        self.step_timeout = step_timeout
        self.settle = settle
        self.listen_seconds = listen_seconds
        self._parked: set[int] = set()
        limits = DriveLimits(max_speed=max_speed)
        self.rovers = [world.add_rover(c, mill=mill, limits=limits) for c in starts]
        self._no_rover_collisions()
        self.n_robots = len(self.rovers)
        self.cells = [tuple(map(int, c)) for c in starts]
        self.t0 = 0.0
        self._targets: list[tuple[int, int] | None] = [None] * self.n_robots
        self._pending: list[list[FieldReading]] = [[] for _ in range(self.n_robots)]
        self.failed_moves = {
            "stuck": 0,
            "timed_out": 0,
            "tipped": 0,
            "fell_through_terrain": 0,
            "missed_cell": 0,
            "recovered": 0,  # stuck moves after which the rover backed out along its track
        }

    def _no_rover_collisions(self) -> None:
        for i, a in enumerate(self.rovers):
            for b in self.rovers[i + 1 :]:
                self.world.disable_contacts(a.body, b.body)

    # ------------------------------------------------------------------ helpers
    def _centre(self, cell: tuple[int, int]) -> tuple[float, float]:
        s = self.world.frame.cell_size
        return ((cell[0] + 0.5) * s, (cell[1] + 0.5) * s)

    def _passable(self, cell: tuple[int, int]) -> bool:
        x, y = cell
        return 0 <= x < self.width and 0 <= y < self.height and bool(self.passable[y, x])

    def _collect(self, k: int) -> None:
        """Move the mill's new samples into the brain's queue (mission clock)."""
        mill = self.rovers[k].mill
        samples, mill.readings = mill.readings, []
        t0 = self.t0
        if self.mode == "track" or k in self._parked:
            self._pending[k].extend(FieldReading(r.x, r.y, r.t - t0, r.value) for r in samples)
        elif samples:  # the sample at the end of the step (the mill samples every 1/rate s)
            r = samples[-1]
            self._pending[k].append(FieldReading(r.x, r.y, r.t - t0, r.value))

    # ------------------------------------------------------------------ AnomalyBody
    def start(self) -> None:
        """Let the rovers settle; the mission clock starts here, with one reading each."""
        self.world.settle(self.settle)
        self.t0 = self.world.time
        for k, rover in enumerate(self.rovers):
            rover.mill.readings = rover.mill.readings[-1:]  # the settled sample only
            self._collect(k)

    def location(self, k: int) -> tuple[float, float]:
        return self._centre(self.cells[k])

    def cell(self, k: int) -> tuple[int, int]:
        return self.cells[k]

    def allowed_moves(self, k: int) -> list[tuple[int, int]]:
        return allowed_moves(self.cells[k], self.width, self.height, self.passable)

    def command(self, k: int, offset: tuple[int, int]) -> None:
        x, y = self.cells[k]
        self._targets[k] = (x + offset[0], y + offset[1])

    def advance(self) -> float:
        """Drive every commanded rover to its target cell's centre; bounded by
        ``step_timeout`` s of simulated time. Returns the mission time at the end."""
        world = self.world
        driving = []
        listen = self.listen_seconds is not None
        self._parked = set()
        for k, target in enumerate(self._targets):
            if target is None:
                continue
            if listen and target == self.cells[k]:  # parked: no drive, the mill listens
                self._parked.add(k)
                self._targets[k] = None
                continue
            rover = self.rovers[k]
            rover.follow([self._centre(target)])
            if rover.status == DRIVING:
                driving.append(k)
        rovers = [self.rovers[k] for k in driving]
        if listen and not rovers:  # nobody drives: the step still takes its time
            world.run(self.listen_seconds)
        deadline = world.time + self.step_timeout
        while any(r.status == DRIVING for r in rovers) and world.time < deadline - 1e-9:
            world.step()
        stuck = [r for r in rovers if r.status == STUCK]
        self._back_out(stuck)
        end = world.time
        for k in range(self.n_robots):
            target, self._targets[k] = self._targets[k], None
            rover = self.rovers[k]
            if target is not None:
                if rover in stuck:
                    self.failed_moves["stuck"] += 1
                elif rover.status == DRIVING:
                    self.failed_moves["timed_out"] += 1
                elif rover.status == TIPPED:
                    self.failed_moves["tipped"] += 1
                elif rover.status == FELL:
                    self.failed_moves["fell_through_terrain"] += 1
                if not rover.out:
                    rover.stop()
            cell = rover.cell
            if self._passable(cell) or not self._passable(self.cells[k]):
                if target is not None and cell != target:
                    self.failed_moves["missed_cell"] += 1
                self.cells[k] = cell
            self._collect(k)
        return end - self.t0

    def _back_out(self, stuck: list) -> None:
        """Rovers stuck on the terrain (or stopped by the tilt limit) reverse along their own
        track before the brain's next move, instead of re-driving from the same pose."""
        backing = [r for r in stuck if r.recover(RECOVER_DISTANCE, RECOVER_SPEED, RECOVER_TIME)]
        self.failed_moves["recovered"] += len(backing)
        deadline = self.world.time + RECOVER_TIME
        while any(r.status == DRIVING for r in backing) and self.world.time < deadline - 1e-9:
            self.world.step()

    def readings(self, k: int) -> list[FieldReading]:
        out, self._pending[k] = self._pending[k], []
        return out

    def pose(self, k: int) -> tuple[float, float, float, float]:
        p = self.rovers[k].pose
        return (p.x, p.y, p.z, p.yaw)

    @property
    def field(self):
        """The devils' field on the mission's clock (what a trace records)."""
        f = self.world.field
        return getattr(f, "field", f)

    @property
    def cell_size(self) -> float:
        return self.world.frame.cell_size

    #: A trace's sensor height: poses carry each rover's real height.
    sensor_height = 0.0

    @property
    def sim_time(self) -> float:
        """Mission time [s] so far (after settling)."""
        return self.world.time - self.t0

    def distance_driven(self) -> float:
        return float(sum(r.distance for r in self.rovers))
