"""What each robot knows, and who holds which data.

* :class:`MapKnowledge` — one robot's map: which cells it has seen (itself or via exchanges) and the
  hazard it learnt there. Planning only ever uses known cells.

Seeing cells updates both at once, in the kernel ``observe`` (:mod:`marsbullet.brain.kernels`)
(it runs at every cell a robot enters).
* :class:`DataLedger` — per-cell holders as a bitmask (bit k = robot k, the top bit = base
  station), so "unique data" (held by exactly one robot and not by the base) is exact at every
  tick, and an exchange is one vectorised OR.
"""

from __future__ import annotations

import numpy as np

from marsbullet.brain.kernels import Backend, load


class MapKnowledge:
    """One robot's knowledge map over a W x H grid (flat arrays, index y * W + x)."""

    def __init__(self, n_cells: int) -> None:
        self.known = np.zeros(n_cells, dtype=bool)
        # passable AND known: the only cells a robot plans over (it travels on known safe cells)
        self.safe = np.zeros(n_cells, dtype=bool)

    def merge(self, other: MapKnowledge) -> None:
        """Take over everything ``other`` knows (map exchange)."""
        self.known |= other.known
        self.safe |= other.safe


class DataLedger:
    """Which robots (and the base) hold each cell's data.

    ``values[i]`` is the data a cell yields when first seen: ``1 + randint(0, 3)`` as in the
    paper, drawn once per cell from the run's data-gain stream, so two robots seeing the same cell
    hold the same data (and the count of unique data is well defined).
    """

    def __init__(self, values: np.ndarray, n_robots: int, kernels: Backend = "numba") -> None:
        if not 1 <= n_robots <= 15:
            raise ValueError("the ledger supports 1..15 robots")
        self._unique_data = load(kernels).unique_data
        self.values = values.astype(np.int64)
        self.n_robots = n_robots
        self.base_bit = np.uint16(1 << 15)
        self.holders = np.zeros(values.size, dtype=np.uint16)
        # made once: bit() is asked for at every cell a robot enters
        self._bits = [np.uint16(1 << k) for k in range(n_robots)]

    def bit(self, robot: int) -> np.uint16:
        return self._bits[robot]

    def exchange(self, a: int, b: int | None) -> None:
        """Two-way transfer of everything between robots ``a`` and ``b`` (``None`` = the base)."""
        mask = self.bit(a) | (self.base_bit if b is None else self.bit(b))
        touched = (self.holders & mask) != 0
        self.holders[touched] |= mask

    def held_by(self, robot: int | None) -> int:
        """Total data held by a robot (or the base, ``None``)."""
        bit = self.base_bit if robot is None else self.bit(robot)
        return int(self.values[(self.holders & bit) != 0].sum())

    def unique_per_robot(self) -> np.ndarray:
        """(n_robots,) data held by that robot alone (not by another robot or the base)."""
        return self._unique_data(self.holders, self.values, self.n_robots, self.base_bit)[0]

    def unique_and_base(self) -> tuple[np.ndarray, int]:
        """:meth:`unique_per_robot` and :meth:`held_by` (the base) in one pass."""
        unique, base = self._unique_data(self.holders, self.values, self.n_robots, self.base_bit)
        return unique, int(base)

    def drop(self, robot: int) -> np.ndarray:
        """Robot ``robot`` is gone with everything it held: clear its bit everywhere and return
        the cells whose data only it held (now held by nobody)."""
        bit = self.bit(robot)
        only = np.flatnonzero(self.holders == bit)
        self.holders &= ~bit
        return only
