"""What happened during a run, as the brain reports it: typed events for hooks and records.

The brain appends events as its decisions play out (an exchange, a meeting agreed or aborted, a
cell found blocked, a robot lost, a prediction); the episode loop drains them once per tick and
hands them to every hook's ``on_event``. Appending a small tuple costs next to nothing, so the
brain records them whether or not anyone listens.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Any, NamedTuple

BASE = -1  # peer id of the base station (exchanges with the base, link queries)


class EventKind(StrEnum):
    """Kinds of events; the string value is what records and traces store."""

    EXCHANGE = "exchange"  # robot and partner (or BASE) exchanged all their data
    PARTIAL_EXCHANGE = "partial_exchange"  # a timed exchange cut short (value: units moved)
    REQUEST = "request"  # robot asked for a rendezvous over the long-range link
    MEETING_AGREED = "meeting_agreed"  # robot and partner agreed to meet at cell
    MEETING_ABORTED = "meeting_aborted"  # a meeting passed its deadline or lost its partner
    BLOCKED = "blocked"  # robot could not drive into cell (physics body)
    YIELDED = "yielded"  # robot waited for another rover in its way (physics body)
    LOST = "lost"  # robot is out of the mission; the data only it held is gone
    STRANDED = "stranded"  # robot cannot drive out of where it stands; it keeps its data
    PREDICTION = "prediction"  # anomaly mission: the team's predictions of a step


class Event(NamedTuple):
    """One event. ``partner`` is another robot, :data:`BASE`, or None; ``cell`` a flat index."""

    tick: int
    kind: EventKind
    robot: int
    partner: int | None = None
    cell: int | None = None
    value: float | None = None  # e.g. data units involved

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"tick": self.tick, "kind": self.kind.value, "robot": self.robot}
        if self.partner is not None:
            out["partner"] = self.partner
        if self.cell is not None:
            out["cell"] = self.cell
        if self.value is not None:
            out["value"] = self.value
        return out
