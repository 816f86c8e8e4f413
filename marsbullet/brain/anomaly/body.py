"""What the anomaly brain needs from a body, declared beside the brain.

The call order lives in :class:`marsbullet.episode.anomaly.AnomalyEpisode`. Positions are world
metres; a move is a neighbour offset ``(dx, dy)`` in cells (the grid body: one cell per step;
a physics body: a drive to the neighbouring cell's centre).
"""

from __future__ import annotations

from typing import NamedTuple, Protocol


class FieldReading(NamedTuple):
    """One field-mill reading: where [m], when [s], what [V/m]."""

    x: float
    y: float
    t: float
    value: float


class AnomalyBody(Protocol):
    n_robots: int

    def start(self) -> None:
        """Put the robots on their start cells; their first readings follow."""
        ...

    def location(self, k: int) -> tuple[float, float]:
        """Where robot ``k`` stands [m] (its cell's centre), for the policy's gradient."""
        ...

    def cell(self, k: int) -> tuple[int, int]:
        """Robot ``k``'s cell (x, y)."""
        ...

    def allowed_moves(self, k: int) -> list[tuple[int, int]]:
        """Neighbour offsets robot ``k`` may take (stays on the map)."""
        ...

    def command(self, k: int, offset: tuple[int, int]) -> None:
        """Robot ``k`` should move by ``offset`` in the next step."""
        ...

    def advance(self) -> float:
        """Carry out the commanded moves; return the time [s] at the end of the step."""
        ...

    def readings(self, k: int) -> list[FieldReading]:
        """Readings robot ``k`` took since the last call (oldest first)."""
        ...
