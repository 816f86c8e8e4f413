"""What the exploration brain needs from a body, declared beside the brain.

Both bodies (the grid and the PyBullet rovers) and the tests' fake implement
:class:`ExplorationBody`; the call order between brain and body is written once, in
:class:`marsbullet.episode.exploration.ExplorationEpisode`, not here. Cells are flat indices
``y * width + x``; robot ids are 0..n-1 and :data:`BASE` is the base station.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import StrEnum
from typing import NamedTuple, Protocol

import numpy as np

from marsbullet.brain.events import BASE

__all__ = ["BASE", "BodyReport", "ExplorationBody", "LinkOracle", "Report"]


class Report(StrEnum):
    """What a body saw a robot do during one of its substeps."""

    ENTERED = "entered"  # the robot is now in ``cell`` (a new cell)
    BLOCKED = "blocked"  # the robot could not drive into ``cell`` (the next cell of its path)
    YIELDED = "yielded"  # another rover stood in the way of ``cell``: not a terrain fact
    LOST = "lost"  # the robot is out of the mission for good (tipped over, failed)


class BodyReport(NamedTuple):
    kind: Report
    robot: int
    cell: int


class LinkOracle(Protocol):
    """Geometry and radio links, as the brain queries them during ``communicate``."""

    def position(self, k: int) -> int:
        """Cell robot ``k`` occupies; for :data:`BASE`, the base station's cell."""
        ...

    def short_link(self, a: int, b: int) -> bool:
        """High-bandwidth link between ``a`` and ``b`` (``b`` may be :data:`BASE`) is up."""
        ...

    def long_link(self, a: int, b: int) -> bool:
        """Low-bandwidth (request) link between ``a`` and ``b`` is up."""
        ...

    def short_rate(self, a: int, b: int) -> float:
        """[bytes/s] the short link between ``a`` and ``b`` carries now (asked only by timed
        exchanges, with a radio that has a throughput; the paper's bodies need not have it)."""
        ...


class ExplorationBody(LinkOracle, Protocol):
    """A body the exploration episode can drive.

    ``substeps_per_tick`` is how many :meth:`advance` calls make one brain tick (the grid: 1;
    the physics body: the control periods a rover needs to cross one cell at cruise speed).
    """

    n_robots: int
    substeps_per_tick: int

    def start(self) -> None:
        """Put the robots at their start cells (the physics body lets them settle)."""
        ...

    def sensed(self, k: int) -> np.ndarray:
        """Flat indices of the cells robot ``k`` sees from where it is now."""
        ...

    def command(self, k: int, path: Sequence[int]) -> None:
        """The cells robot ``k`` should drive through next (empty: stay where it is)."""
        ...

    def advance(self) -> list[BodyReport]:
        """Act for one substep; report what each robot did (only robots that did something)."""
        ...

    def halt(self, k: int) -> None:
        """Robot ``k`` is out of the mission: stop it for good (a fault, or after LOST)."""
        ...

    def cost_map(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(planner cost per cell, keep-out mask per cell) from the body's own traversability
        (flat, ``inf`` cost on impassable cells), or None: the run's hazard-level costs (the
        grid, where a move is one tick whatever the level)."""
        ...

    def moves(self) -> list[float] | None:
        """Moves per robot as the body measured them, in cells (the physics body: distance
        driven / cell size, what a grid move is); None: the cells the brain saw each robot
        enter (the grid, where that is the same thing)."""
        ...
