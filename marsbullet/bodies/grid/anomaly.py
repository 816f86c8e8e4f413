"""Grid body for the anomaly mission (implements ``AnomalyBody``): one cell per step.

Thin by design: the policy and estimators live in :mod:`marsbullet.brain.anomaly`. This body
holds robot cells, says which neighbour moves stay on the map, applies a move, and samples the
field through each robot's :class:`FieldMill` at the cell centre (``sensor_height`` above ground)
once per step, at ``t = step * step_seconds`` (the start cell at t = 0). With ``listen_rate``
[Hz], a robot that stayed on its cell for the step (the move ``(0, 0)``: parked) reads at that
rate through the whole step instead, ``t_prev + j / listen_rate`` for j = 1.. up to the step's
end: a standing mill's time series. Without it (the default) every step is one reading.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from marsbullet.brain.anomaly.body import FieldReading
from marsbullet.brain.anomaly.policy import allowed_moves
from marsbullet.fields.base import Field
from marsbullet.fields.mill import FieldMill


class GridAnomalyBody:
    def __init__(
        self,
        width: int,
        height: int,
        starts: Sequence[tuple[int, int]],
        field: Field,
        mills: Sequence[FieldMill],
        noise_rngs: Sequence[np.random.Generator],
        cell_size: float = 1.0,
        sensor_height: float = 0.0,
        step_seconds: float = 1.0,
        passable: np.ndarray | None = None,
        listen_rate: float | None = None,
    ) -> None:
        self.width, self.height, self.cell_size = width, height, cell_size
        self.n_robots = len(starts)
        self.step_seconds = step_seconds
        self.steps_done = 0
        self._moves: list[tuple[int, int] | None] = [None] * len(starts)
        self.cells = [tuple(c) for c in starts]
        for c in self.cells:
            if not self.inside(c):
                raise ValueError(f"start cell {c} outside the {width}x{height} map")
        self.field, self.mills, self.noise_rngs = field, list(mills), list(noise_rngs)
        self.sensor_height = sensor_height
        # (H, W) mask of a hazard map: impassable cells are not offered (as on the physics body)
        self.passable = None if passable is None else np.asarray(passable, dtype=bool)
        self.listen_rate = listen_rate
        self._listened: dict[int, list[FieldReading]] = {}

    def inside(self, cell: tuple[int, int]) -> bool:
        return 0 <= cell[0] < self.width and 0 <= cell[1] < self.height

    def centre(self, cell: tuple[int, int]) -> tuple[float, float]:
        """World position [m] of a cell's centre (cell (i, j) spans [i, i+1) x [j, j+1) cells)."""
        return ((cell[0] + 0.5) * self.cell_size, (cell[1] + 0.5) * self.cell_size)

    def allowed_moves(self, robot: int) -> list[tuple[int, int]]:
        return allowed_moves(self.cells[robot], self.width, self.height, self.passable)

    def move(self, robot: int, offset: tuple[int, int]) -> None:
        x, y = self.cells[robot]
        cell = (x + offset[0], y + offset[1])
        if not self.inside(cell):
            raise ValueError(f"move {offset} takes robot {robot} off the map")
        self.cells[robot] = cell

    def read(self, robot: int, t: float) -> tuple[float, float, float]:
        """(x, y, reading) for ``robot`` at its cell centre at time ``t``."""
        x, y = self.centre(self.cells[robot])
        true = self.field.value(np.array([x, y, self.sensor_height]), t)
        return x, y, self.mills[robot].measure_one(true, self.noise_rngs[robot])

    # ------------------------------------------------------------------ AnomalyBody
    def start(self) -> None:
        self.steps_done = 0

    def location(self, k: int) -> tuple[float, float]:
        return self.centre(self.cells[k])

    def cell(self, k: int) -> tuple[int, int]:
        return self.cells[k]

    def command(self, k: int, offset: tuple[int, int]) -> None:
        self._moves[k] = offset

    def advance(self) -> float:
        parked = []
        for k, offset in enumerate(self._moves):
            if offset is not None:
                if tuple(offset) == (0, 0):
                    parked.append(k)
                self.move(k, offset)
                self._moves[k] = None
        self.steps_done += 1
        self._listened = {}
        if self.listen_rate is not None and parked:
            self._listen(parked)
        return self.steps_done * self.step_seconds

    def _listen(self, parked: list[int]) -> None:
        """Parked robots' samples through the step just done, all mills at each instant."""
        t1 = self.steps_done * self.step_seconds
        t0 = t1 - self.step_seconds
        n = int(np.floor(self.step_seconds * self.listen_rate + 1e-9))
        times = t0 + np.arange(1, n + 1) / self.listen_rate
        pts = np.array([[*self.centre(self.cells[k]), self.sensor_height] for k in parked])
        true = np.array([self.field.value(pts, float(t)) for t in times])  # (n, robots)
        for j, k in enumerate(parked):
            values = self.mills[k].measure(true[:, j], self.noise_rngs[k])
            x, y = pts[j, 0], pts[j, 1]
            self._listened[k] = [
                FieldReading(x, y, float(t), float(v)) for t, v in zip(times, values, strict=True)
            ]

    def readings(self, k: int) -> list[FieldReading]:
        """One reading per step, at the cell centre and the end of the step (a parked robot
        with ``listen_rate``: every sample of the step)."""
        if k in self._listened:
            return self._listened.pop(k)
        t = self.steps_done * self.step_seconds
        x, y, v = self.read(k, t)
        return [FieldReading(x, y, t, v)]

    def pose(self, k: int) -> tuple[float, float, float, float]:
        x, y = self.centre(self.cells[k])
        return (x, y, self.sensor_height, 0.0)
