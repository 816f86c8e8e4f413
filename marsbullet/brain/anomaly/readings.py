"""What one robot knows: its field readings, and the gradient field it estimates from them.

Body-agnostic: positions are world metres (the grid body passes cell centres, the physics body
the field mill's measured position), times are seconds, values are field-mill readings in V/m.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


class ReadingLog:
    """Append-only log of (x, y, t, value, step) readings, exposed as numpy arrays."""

    def __init__(self) -> None:
        self._rows: list[tuple[float, float, float, float, int]] = []
        self._cache: np.ndarray | None = None

    def add(self, x: float, y: float, t: float, value: float, step: int) -> None:
        self._rows.append((float(x), float(y), float(t), float(value), int(step)))
        self._cache = None

    def __len__(self) -> int:
        return len(self._rows)

    def _array(self) -> np.ndarray:
        if self._cache is None:
            self._cache = np.array(self._rows, dtype=float).reshape(-1, 5)
        return self._cache

    def last(self, n: int) -> np.ndarray:
        """(<= n, 4) the last ``n`` readings as x, y, t, value (oldest first)."""
        return self._array()[-n:, :4] if self._rows else np.zeros((0, 4))

    @property
    def positions(self) -> np.ndarray:
        """(N, 2) reading positions [m]."""
        return self._array()[:, :2]

    @property
    def times(self) -> np.ndarray:
        """(N,) reading times [s]."""
        return self._array()[:, 2]

    @property
    def values(self) -> np.ndarray:
        """(N,) readings [V/m]."""
        return self._array()[:, 3]

    @property
    def steps(self) -> np.ndarray:
        """(N,) mission step of each reading (-1 for the reading at the start point)."""
        return self._array()[:, 4].astype(int)


@dataclass(frozen=True)
class Gradients:
    """Gradient estimates, one per visited cell: the paper's (x, y, dx, dy, magnitude) rows.

    Attributes (M rows):
        xy: (M, 2) anchor position [m] (mean position of the readings in the cell).
        vec: (M, 2) estimated ascent gradient of |E| [V/m per m]; points towards a source.
        field: (M,) mean |reading| in the cell [V/m].
        norm: (M,) |vec| [V/m per m].
    """

    xy: np.ndarray
    vec: np.ndarray
    field: np.ndarray
    norm: np.ndarray

    @staticmethod
    def empty() -> Gradients:
        z = np.zeros((0, 2))
        return Gradients(z, z.copy(), np.zeros(0), np.zeros(0))

    def __len__(self) -> int:
        return len(self.field)

    def take(self, index: np.ndarray) -> Gradients:
        return Gradients(self.xy[index], self.vec[index], self.field[index], self.norm[index])

    @staticmethod
    def concat(parts: list[Gradients]) -> Gradients:
        parts = [p for p in parts if len(p)]
        if not parts:
            return Gradients.empty()
        return Gradients(
            np.concatenate([p.xy for p in parts]),
            np.concatenate([p.vec for p in parts]),
            np.concatenate([p.field for p in parts]),
            np.concatenate([p.norm for p in parts]),
        )


def plane_gradient(xy: np.ndarray, values: np.ndarray, anchor: np.ndarray) -> np.ndarray | None:
    """Least-squares plane E ≈ a + g·(p - anchor) through scattered readings; returns g (2,).

    With collinear readings (a robot driving straight) the plane is under-determined and the
    minimum-norm solution keeps only the gradient component along the line — the honest part.
    Returns None with fewer than two distinct positions.
    """
    d = xy - anchor
    if len(xy) < 2 or np.ptp(d, axis=0).max() == 0.0:
        return None
    a = np.column_stack([np.ones(len(d)), d])
    coef, *_ = np.linalg.lstsq(a, values, rcond=None)
    return coef[1:]


@dataclass
class GradientMap:
    """Per-cell gradient estimates from one robot's readings (the paper's gradient field).

    Each visited cell (``cell_size`` squares of the world) gets a vector: the slope of a local
    least-squares plane through |readings| within ``radius`` metres of the cell's anchor. When a
    new reading arrives, only cells within ``radius`` of it are re-estimated. Readings are taken
    in absolute value so the estimator is indifferent to the devil's polarity.
    """

    cell_size: float = 1.0
    radius: float = 2.5
    _anchors: dict[tuple[int, int], list[float]] = field(default_factory=dict)
    _grads: dict[tuple[int, int], tuple[np.ndarray, float]] = field(default_factory=dict)
    _cache: Gradients | None = None

    def update(self, log: ReadingLog) -> None:
        """Take in the newest reading of ``log`` (call once per added reading)."""
        xy_all = log.positions
        mag_all = np.abs(log.values)
        x, y = xy_all[-1]
        key = (int(np.floor(x / self.cell_size)), int(np.floor(y / self.cell_size)))
        acc = self._anchors.setdefault(key, [0.0, 0.0, 0.0, 0.0])  # sum x, sum y, sum |E|, n
        acc[0] += x
        acc[1] += y
        acc[2] += mag_all[-1]
        acc[3] += 1
        self._cache = None
        keys = list(self._anchors)
        acc = np.array([self._anchors[k] for k in keys])
        anchors = acc[:, :2] / acc[:, 3:4]
        near_new = np.hypot(anchors[:, 0] - x, anchors[:, 1] - y) <= self.radius
        for idx in np.flatnonzero(near_new):
            anchor = anchors[idx]
            near = np.hypot(xy_all[:, 0] - anchor[0], xy_all[:, 1] - anchor[1]) <= self.radius
            g = plane_gradient(xy_all[near], mag_all[near], anchor)
            if g is not None:
                self._grads[keys[idx]] = (g, float(np.linalg.norm(g)))

    def gradient_at(self, x: float, y: float) -> np.ndarray | None:
        """The estimate for the cell containing (x, y), if any."""
        key = (int(np.floor(x / self.cell_size)), int(np.floor(y / self.cell_size)))
        got = self._grads.get(key)
        return None if got is None else got[0]

    def gradients(self) -> Gradients:
        """All current estimates, in the order the cells were first visited."""
        if self._cache is None:
            keys = [k for k in self._anchors if k in self._grads]
            if not keys:
                self._cache = Gradients.empty()
            else:
                acc = np.array([self._anchors[k] for k in keys])
                self._cache = Gradients(
                    xy=acc[:, :2] / acc[:, 3:4],
                    vec=np.array([self._grads[k][0] for k in keys]),
                    field=acc[:, 2] / acc[:, 3],
                    norm=np.array([self._grads[k][1] for k in keys]),
                )
        return self._cache


@dataclass
class RobotReadings:
    """Everything one robot holds: its reading log and its gradient map."""

    log: ReadingLog = field(default_factory=ReadingLog)
    grads: GradientMap = field(default_factory=GradientMap)

    def observe(self, x: float, y: float, t: float, value: float, step: int) -> None:
        self.log.add(x, y, t, value, step)
        self.grads.update(self.log)
