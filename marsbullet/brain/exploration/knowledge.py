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


def units(x: float) -> int | float:
    """A data figure for a record: an int while whole (always, with instantaneous exchanges),
    else the float (a timed exchange cut short moved part of a cell)."""
    x = float(x)
    return int(x) if x.is_integer() else round(x, 6)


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
        # Timed exchanges (a link with a throughput): the data units of a cell that reached a
        # receiver before the link dropped, by (cell, receiver mask). Always empty with the
        # paper's instantaneous exchanges, and then every figure below is what it was.
        self.partial: dict[tuple[int, int], float] = {}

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
        """(n_robots,) data held by that robot alone (not by another robot or the base); a
        partial copy elsewhere saves its share (float units then)."""
        unique, base = self._unique_data(self.holders, self.values, self.n_robots, self.base_bit)
        return unique if not self.partial else self._with_partial(unique, int(base))[0]

    def unique_and_base(self) -> tuple[np.ndarray, int]:
        """:meth:`unique_per_robot` and :meth:`held_by` (the base) in one pass."""
        unique, base = self._unique_data(self.holders, self.values, self.n_robots, self.base_bit)
        if self.partial:
            return self._with_partial(unique, int(base))
        return unique, int(base)

    # ------------------------------------------------------------------ timed exchanges
    def missing(self, a: int, b: int | None) -> list[tuple[int, int]]:
        """What a two-way exchange between ``a`` and ``b`` (None: the base) has to move, in the
        order it is sent: (cell, receiver mask), the two directions taking turns (each in cell
        order), so a transfer cut short has moved some of each side's data."""
        ma = int(self.bit(a))
        mb = int(self.base_bit if b is None else self.bit(b))
        h = self.holders.astype(np.int64)
        to_b = np.flatnonzero(((h & ma) != 0) & ((h & mb) == 0)).tolist()
        to_a = np.flatnonzero(((h & mb) != 0) & ((h & ma) == 0)).tolist()
        out = []
        for i in range(max(len(to_a), len(to_b))):
            if i < len(to_b):
                out.append((to_b[i], mb))
            if i < len(to_a):
                out.append((to_a[i], ma))
        return out

    def arrived(self, cell: int, mask: int) -> float:
        """Units of ``cell`` that have reached ``mask`` so far (all of it once it holds it)."""
        if int(self.holders[cell]) & mask:
            return float(self.values[cell])
        return self.partial.get((cell, mask), 0.0)

    def receive(self, cell: int, mask: int, units: float) -> bool:
        """``units`` more of ``cell`` reach ``mask``; True once the whole cell has."""
        got = self.partial.get((cell, mask), 0.0) + units
        if got >= self.values[cell] - 1e-9:
            self.partial.pop((cell, mask), None)
            self.holders[cell] |= np.uint16(mask)
            return True
        self.partial[(cell, mask)] = got
        return False

    def _with_partial(self, unique: np.ndarray, base: int) -> tuple[np.ndarray, float]:
        """Unique data less the best partial copy held elsewhere of each cell one robot
        holds alone; the base's data plus its partial copies."""
        unique = unique.astype(np.float64)
        best: dict[int, float] = {}
        base_part = 0.0
        top = int(self.base_bit)
        for (cell, mask), units in self.partial.items():
            if mask == top:
                base_part += units
            best[cell] = max(best.get(cell, 0.0), units)
        for cell, units in best.items():
            h = int(self.holders[cell])
            if h and h & (h - 1) == 0 and h != top:  # held by one robot alone
                unique[h.bit_length() - 1] -= units
        return unique, base + base_part

    def drop(self, robot: int) -> np.ndarray:
        """Robot ``robot`` is gone with everything it held: clear its bit everywhere and return
        the cells whose data only it held (now held by nobody)."""
        bit = self.bit(robot)
        only = np.flatnonzero(self.holders == bit)
        self.holders &= ~bit
        if self.partial:  # its partial copies are gone with it
            self.partial = {k: v for k, v in self.partial.items() if k[1] != int(bit)}
        return only
