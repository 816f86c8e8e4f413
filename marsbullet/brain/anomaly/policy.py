"""The paper's movement policy: 20 % random move, else up the gradient with a 45° deviation.

Decisions are neighbour offsets (dx, dy) in {-1, 0, 1}^2 minus (0, 0): the grid body steps one
cell, the physics body drives to the neighbouring cell's centre. Semantics (open in the paper):
the heading is the gradient's direction plus a deviation drawn uniformly in ±``deviation_deg``,
rounded to the nearest of the 8 neighbour directions; a random move is uniform over the allowed
neighbours. With no gradient estimate yet, the move is random. If the chosen neighbour is not
allowed (map edge), the allowed neighbour closest in angle to the heading is taken.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: The 8 neighbour offsets, counter-clockwise from +x (index k is at angle k·45°).
NEIGHBOURS: tuple[tuple[int, int], ...] = (
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
)


def allowed_moves(
    cell: tuple[int, int], width: int, height: int, passable: np.ndarray | None = None
) -> list[tuple[int, int]]:
    """Neighbour offsets from ``cell`` that stay on the map and, with a (H, W) ``passable``
    mask, avoid impassable cells; a robot walled in may take any on-map move. One rule for
    every body, so grid and physics runs of a seed are offered the same moves."""
    x, y = cell
    ok = [o for o in NEIGHBOURS if 0 <= x + o[0] < width and 0 <= y + o[1] < height]
    if passable is None:
        return ok
    return [o for o in ok if passable[y + o[1], x + o[0]]] or ok


def _angle_gap(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


@dataclass(frozen=True)
class GradientPolicy:
    p_random: float = 0.2
    deviation_deg: float = 45.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.p_random <= 1.0:
            raise ValueError(f"p_random must be in [0, 1], got {self.p_random}")
        if not 0.0 <= self.deviation_deg <= 180.0:
            raise ValueError(f"deviation_deg must be in [0, 180], got {self.deviation_deg}")

    def choose(
        self,
        gradient: np.ndarray | None,
        allowed: Sequence[tuple[int, int]],
        rng: np.random.Generator,
    ) -> tuple[int, int]:
        """Next neighbour offset given the local ascent ``gradient`` (2,) and allowed moves."""
        if not allowed:
            raise ValueError("no allowed move")
        has_dir = gradient is not None and bool(np.any(gradient != 0))
        if rng.random() < self.p_random or not has_dir:
            return tuple(allowed[int(rng.integers(len(allowed)))])
        dev = math.radians(self.deviation_deg) * rng.uniform(-1.0, 1.0)
        heading = math.atan2(gradient[1], gradient[0]) + dev
        want = NEIGHBOURS[round(heading / (math.pi / 4)) % 8]
        if want in allowed:
            return want
        return min(allowed, key=lambda o: _angle_gap(math.atan2(o[1], o[0]), heading))
